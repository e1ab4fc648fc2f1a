"""DIRECT with batched evaluations: the same method as SciPy's, one call per iteration."""

import numpy as np
import pytest
from scipy.optimize import direct

from activetouch.search import benchmark
from activetouch.search.batched_direct import batched_direct


def vectorised(name):
    f = benchmark(name)

    def values(u):
        return -np.array([f(t, None) for t in f.bounds.from_unit(u)])

    return values


@pytest.mark.parametrize("name", ["branin", "ackley", "paraboloid"])
@pytest.mark.parametrize("maxfun", [300, 1000])
def test_it_finds_what_scipys_direct_finds(name, maxfun):
    f = vectorised(name)
    x, value, n = batched_direct(f, 2, maxfun)
    ref = direct(lambda u: f(u[None])[0], [(0.0, 1.0)] * 2, maxfun=maxfun, locally_biased=False)
    assert value == pytest.approx(ref.fun, rel=1e-9, abs=1e-12)
    assert value == f(x[None])[0] and np.all((x > 0) & (x < 1))
    assert maxfun <= n < maxfun + 100


def test_one_call_per_iteration_and_the_budget():
    calls = []

    def f(u):
        calls.append(len(u))
        return np.sum((u - [0.2, 0.6, 0.9]) ** 2, axis=1)

    x, _, n = batched_direct(f, 3, maxfun=600)
    assert sum(calls) == n and calls[0] == 1 and max(calls) > 6  # several rectangles per call
    assert sum(calls[:-1]) < 600 <= n
    np.testing.assert_allclose(x, [0.2, 0.6, 0.9], atol=0.02)


def test_a_flat_function_ends_at_the_budget():
    x, value, n = batched_direct(lambda u: np.zeros(len(u)), 2, maxfun=50)
    assert value == 0.0 and 50 <= n < 150 and x.shape == (2,)
