"""One reset contract for every estimator: reset(rng) with the episode's Generator."""

import numpy as np
import pytest

from activetouch.beliefs import ContinuousVariable, StateSpace
from activetouch.estimators import (
    FunctionGaussianLikelihood,
    HistogramFilter,
    KalmanFilter,
    ParticleFilter,
    Translation,
)
from activetouch.tasks import ToyWorld

LINE = StateSpace([ContinuousVariable("position", -20.0, 20.0, resolution=1.0)])
MODEL = FunctionGaussianLikelihood(lambda s: s["position"][:, None], 1.0)
WORLD = ToyWorld()
BUILD = {
    "histogram": lambda: HistogramFilter(WORLD.axes, WORLD.exact_likelihood()),
    "particle": lambda: ParticleFilter(LINE, MODEL, Translation("position", 0.1)),
    "kalman": lambda: KalmanFilter(LINE, MODEL, Translation("position", 0.1, 0.5)),
}


@pytest.mark.parametrize("name", sorted(BUILD))
@pytest.mark.parametrize("bad", [None, 0, "seed"])
def test_reset_needs_a_generator(name, bad):
    f = BUILD[name]()
    with pytest.raises(
        TypeError, match=rf"{type(f).__name__}\.reset needs .*numpy\.random\.Generator"
    ):
        f.reset(bad)


@pytest.mark.parametrize("name", sorted(BUILD))
def test_reset_starts_an_episode(name):
    f = BUILD[name]()
    f.reset(np.random.default_rng(0))
    assert f.summary().step == 0
