import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import erf

from activetouch.search import BayesOpt, Bounds
from activetouch.search.neural_network_kernel import NeuralNetworkKernel, neural_network_features


def kernel(lengthscale):
    k = NeuralNetworkKernel(input_dims=len(lengthscale) - 1)
    k.lengthscale = torch.tensor([lengthscale], dtype=torch.float64)
    return k


def test_value_by_hand():
    k = kernel([1.0, 0.5, 2.0])
    x = torch.tensor([[0.25, 0.75]], dtype=torch.float64)
    z = torch.tensor([[1.0, 0.0]], dtype=torch.float64)
    # a(x) = (1, -1, 0.25), a(z) = (1, 2, -0.5): dot -1.125, 1 + |a|^2 = 3.0625 and 6.25
    expected = math.asin(-1.125 / math.sqrt(3.0625 * 6.25))
    assert k(x, z).to_dense().item() == pytest.approx(expected, rel=1e-14)
    np.testing.assert_allclose(
        neural_network_features(x.numpy(), np.array([1.0, 0.5, 2.0])), [[1.0, -1.0, 0.25]]
    )


def test_is_the_covariance_of_an_infinite_erf_network():
    # Williams (1998): E[erf(w.x~) erf(w.z~)] = (2/pi) asin(...) for w ~ N(0, diag(1 / (2 ell^2)))
    # (with w ~ N(0, diag(1 / ell^2)) instead, the Monte Carlo value would be 1.09, not 0.92)
    ell = np.array([2.0, 0.5, 0.5])
    x, z = np.array([0.9, 0.1]), np.array([0.8, 0.2])
    w = np.random.default_rng(0).normal(size=(400_000, 3)) / (np.sqrt(2.0) * ell)
    xt, zt = np.r_[1.0, 2 * x - 1], np.r_[1.0, 2 * z - 1]
    mc = 0.5 * math.pi * np.mean(erf(w @ xt) * erf(w @ zt))
    ours = kernel(ell.tolist())(torch.tensor(x[None]), torch.tensor(z[None])).to_dense().item()
    assert ours == pytest.approx(0.92298, abs=1e-5)
    assert ours == pytest.approx(mc, abs=0.005)  # Monte Carlo sd 0.0009


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(0.05, 5.0), min_size=3, max_size=3),
    st.integers(0, 2**31 - 1),
)
def test_gram_matrix_is_symmetric_positive_semidefinite_and_bounded(ell, seed):
    x = torch.tensor(np.random.default_rng(seed).random((12, 2)))
    k = kernel(ell)
    gram = k(x, x).to_dense().detach().numpy()
    np.testing.assert_allclose(gram, gram.T, atol=1e-14)
    assert np.linalg.eigvalsh(gram).min() > -1e-10
    assert np.all(np.abs(gram) < math.pi / 2)
    np.testing.assert_allclose(
        k(x, x, diag=True).detach().numpy(), np.diag(gram), rtol=1e-12, atol=1e-14
    )


def test_bad_dimensions_are_named():
    with pytest.raises(ValueError, match="input_dims"):
        NeuralNetworkKernel(input_dims=0)
    with pytest.raises(ValueError, match="ard_num_dims"):
        NeuralNetworkKernel(input_dims=2, ard_num_dims=3)
    with pytest.raises(ValueError, match="expects 2"):
        kernel([1.0, 1.0, 1.0])(torch.zeros(4, 3, dtype=torch.float64)).to_dense()


def test_bayesopt_with_the_neural_network_kernel_finds_a_step_top():
    # a plateau, a step up at x0 = 0.3 and a gentle slope: the kernel's favourite shape
    def f(x):
        return np.tanh(12.0 * (x[:, 0] - 0.3)) - 0.5 * (x[:, 1] - 0.6) ** 2 - 0.3 * x[:, 0]

    box = Bounds([0.0, 0.0], [1.0, 1.0])
    bo = BayesOpt(box, acquisition="ei", kernel="nn", n_init=12, maxfun=300, rng=0)
    for _ in range(30):
        x = bo.ask()
        bo.tell(x, f(x))
    grid = np.stack(np.meshgrid(np.linspace(0, 1, 201), np.linspace(0, 1, 201)), -1).reshape(-1, 2)
    best = f(grid).max()
    assert f(bo.recommend()[None, :])[0] > best - 0.02
    assert len(bo._hyper) == 4  # three lengthscales (bias first) and the noise
