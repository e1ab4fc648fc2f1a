import numpy as np
import pytest
from scipy.stats import chi2

from activetouch.actions import Move
from activetouch.beliefs import ContinuousVariable, DiscreteVariable, StateSpace
from activetouch.estimators import (
    FunctionGaussianLikelihood,
    KLDSampling,
    ParticleFilter,
    Translation,
)

SPACE = StateSpace(
    [DiscreteVariable("object", [1, 2]), ContinuousVariable("position", 0.0, 10.0, 0.5)]
)


@pytest.mark.parametrize("k", [2, 5, 20, 200])
def test_the_bound_is_fox_chi_square_quantile_over_two_epsilon(k):
    kld = KLDSampling(epsilon=0.05, delta=0.01)
    exact = chi2.ppf(0.99, k - 1) / (2 * 0.05)
    assert kld.bound(k) == pytest.approx(exact, rel=0.02)  # Wilson-Hilferty


def test_count_is_the_shortest_prefix_meeting_the_bound():
    kld = KLDSampling(epsilon=0.05, delta=0.01, n_min=10)
    # 1000 particles in one bin: n_min; spread over all 40 bins: the bound for 40 bins
    one = {"object": np.ones(1000), "position": np.full(1000, 3.2)}
    assert kld.count(SPACE, one) == 10
    rng = np.random.default_rng(0)
    spread = SPACE.sample(5000, rng)
    n = kld.count(SPACE, spread)
    assert kld.bound(40) <= n < kld.bound(40) + 50
    assert kld.count(SPACE, {k: v[:100] for k, v in spread.items()}) == 100  # all, if short


def test_a_filter_with_kld_keeps_fewer_particles_once_the_belief_gathers():
    model = FunctionGaussianLikelihood(
        lambda s: np.stack([s["position"], 3.0 * s["object"]], axis=1), [0.01, 0.01]
    )
    f = ParticleFilter(SPACE, model, Translation("position", 0.01), 2000, kld=KLDSampling(n_min=60))
    f.reset(np.random.default_rng(1))
    f.predict(Move({"position": 0.0}))
    # the uniform prior fills all 40 bins: Fox's bound for 40, plus the 10% respawned
    kld = KLDSampling(n_min=60)
    assert kld.bound(40) * 1.1 <= len(f.belief) < (kld.bound(40) + 50) * 1.1 + 1
    sizes = []
    for _ in range(3):
        f.update([4.1, 6.0])
        f.predict(Move({"position": 0.0}))
        sizes.append(len(f.belief))
    # gathered in two bins: bound(2) = 65.8 > n_min, so 66 kept, plus the 10% respawned (7)
    assert sizes == [73, 73, 73]
    assert f.respawned.sum() == 7 and f.respawned.size == 73
    f.update([4.1, 6.0])
    assert f.summary().estimate["object"] == 2.0
    with pytest.raises(TypeError, match="KLDSampling"):
        ParticleFilter(SPACE, model, Translation("position"), kld=0.05)
    with pytest.raises(ValueError, match="epsilon > 0"):
        KLDSampling(epsilon=0)
