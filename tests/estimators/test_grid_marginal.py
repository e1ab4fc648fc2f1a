"""A continuous model seen by a grid: each cell's mean likelihood over points inside it."""

import numpy as np
from scipy.stats import norm

from activetouch.beliefs import GridAxis
from activetouch.estimators.gaussian_mean import FunctionGaussianLikelihood
from activetouch.estimators.grid_marginal import MarginalGridLikelihood


def test_cell_likelihood_is_the_mean_over_its_points():
    model = FunctionGaussianLikelihood(
        lambda s: np.stack([s["x"], np.sin(np.radians(s["a"]))], 1), np.array([0.04, 0.01])
    )
    axes = [GridAxis("x", [0.0, 1.0, 2.0]), GridAxis("a", [5.0, 15.0])]
    offsets = {"a": [-4.0, 0.0, 4.0], "x": [-0.25, 0.25]}
    m = MarginalGridLikelihood(model, axes, offsets)
    z = np.array([1.1, 0.2])
    got = m.log_likelihood(z)
    assert got.shape == (6,) and m.n_states == 6 and m.samples == 6
    for i, x in enumerate([0.0, 1.0, 2.0]):
        for j, a in enumerate([5.0, 15.0]):
            dens = [
                norm.pdf(z[0], x + dx, 0.2) * norm.pdf(z[1], np.sin(np.radians(a + da)), 0.1)
                for dx in offsets["x"]
                for da in offsets["a"]
            ]
            assert np.isclose(got[i * 2 + j], np.log(np.mean(dens)))
    table = m.log_likelihood_table(np.stack([z, z + 0.1]))
    np.testing.assert_allclose(table[0], got)
    np.testing.assert_allclose(m.log_likelihood(z, states=[1, 4]), got[[1, 4]])
