"""Toy objectives for the loop tests (importable by worker processes), and a comparison."""

import numpy as np


class NoisyBowl:
    """``-(|theta - c|^2) + noise``, with a batch path consistent with the scalar one."""

    def __init__(self, centre=(0.3, -0.2), noise=0.1):
        self.centre = np.asarray(centre, dtype=float)
        self.noise = noise
        self.batch_calls = 0

    def __repr__(self):  # a trial log resumes only on the objective that wrote it
        return f"NoisyBowl(centre={self.centre.tolist()}, noise={self.noise})"

    def __call__(self, theta, rng):
        d = theta - self.centre
        return -(d[0] * d[0] + d[1] * d[1]) + self.noise * rng.standard_normal()

    def batch(self, thetas, rngs):
        self.batch_calls += 1
        d = thetas - self.centre
        values = -(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
        noise = np.array([[g.standard_normal() for g in row] for row in rngs])
        return values[:, None] + self.noise * noise


class ScalarBowl:
    """The same objective without a batch path."""

    def __init__(self, centre=(0.3, -0.2), noise=0.1):
        self._f = NoisyBowl(centre, noise)

    def __repr__(self):
        return repr(self._f)

    def __call__(self, theta, rng):
        return self._f(theta, rng)


class FailAfter:
    """Raises after ``calls`` evaluations: a crash in the middle of a run."""

    def __init__(self, objective, calls):
        self.objective, self.calls = objective, calls

    def __repr__(self):  # the same objective, as far as a trial log is concerned
        return repr(self.objective)

    def __call__(self, theta, rng):
        if self.calls <= 0:
            raise RuntimeError("simulated crash")
        self.calls -= 1
        return self.objective(theta, rng)


class NaNAt:
    """Returns NaN for the ``k``-th evaluation."""

    def __init__(self, k):
        self.k, self.count = k, 0

    def __call__(self, theta, rng):
        self.count += 1
        return float("nan") if self.count == self.k else 0.0


class TorchThreads:
    """Returns torch's thread count where it is evaluated."""

    def __call__(self, theta, rng):
        import torch

        return float(torch.get_num_threads())


class SlowBowl(NoisyBowl):
    """:class:`NoisyBowl` that takes ``delay`` seconds per evaluation (scalar path only)."""

    def __init__(self, delay):
        super().__init__()
        self.delay = delay

    def __call__(self, theta, rng):
        import time

        time.sleep(self.delay)
        return super().__call__(theta, rng)

    batch = None


def assert_same_result(a, b):
    """Two SearchResults are bit-identical: history, recommendations, optimiser state."""
    np.testing.assert_array_equal(a.thetas, b.thetas)
    np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(a.trial, b.trial)
    np.testing.assert_array_equal(a.recommendations, b.recommendations)
    np.testing.assert_array_equal(a.recommendation, b.recommendation)
    assert a.optimiser.state_dict() == b.optimiser.state_dict()
