"""Acquisition optimisers of Bayesian optimisation: DIRECT or BoTorch's ``optimize_acqf``.

An :class:`AcquisitionOptimiser` maximises one step's acquisition over the
unit cube (:meth:`~AcquisitionOptimiser.maximise`) and finds the incumbent,
the maximiser of the posterior mean (:meth:`~AcquisitionOptimiser.maximise_mean`).
"""

from __future__ import annotations

import contextlib
import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from botorch.acquisition import AcquisitionFunction
from botorch.optim import optimize_acqf
from scipy.optimize import direct, minimize

from activetouch.search.batched_direct import batched_direct
from activetouch.search.gp_posterior import (
    POLISHED_STARTS,
    ClosedFormPosterior,
    PosteriorEvaluator,
    polish_mean,
)
from activetouch.search.optimiser import check_int


class Proposal:
    """One step's acquisition, as the optimisers may use it.

    Parameters
    ----------
    build : callable
        ``build() -> AcquisitionFunction``: BoTorch's object, built on first use.
    closed_form : callable or None
        The same function in NumPy on unit-cube points (m, d) -> (m,), if there is one.
    dim : int
        Number of parameters ``d``.
    """

    def __init__(
        self,
        build: Callable[[], AcquisitionFunction],
        closed_form: Callable[[np.ndarray], np.ndarray] | None,
        dim: int,
    ) -> None:
        self._build = build
        self._acqf: AcquisitionFunction | None = None
        self.closed_form = closed_form
        self.dim = dim

    @property
    def acqf(self) -> AcquisitionFunction:
        """BoTorch's acquisition function."""
        if self._acqf is None:
            self._acqf = self._build()
        return self._acqf

    def values(self, u: np.ndarray) -> np.ndarray:
        """Acquisition values at unit-cube points ``u`` (m, d): the closed form, else BoTorch's."""
        if self.closed_form is not None:
            return self.closed_form(u)
        acqf = self.acqf
        with torch.no_grad():
            x = torch.as_tensor(np.asarray(u, dtype=float))[:, None, :]
            return acqf(x).reshape(-1).numpy().astype(float)


class AcquisitionOptimiser(ABC):
    """Maximises acquisitions and the posterior mean over the unit cube."""

    @abstractmethod
    def maximise(self, proposal: Proposal) -> np.ndarray:
        """The maximiser (d,) of the step's acquisition, inside the unit cube."""

    @abstractmethod
    def maximise_mean(
        self,
        posterior: PosteriorEvaluator,
        mean_acqf: Callable[[], AcquisitionFunction],
        seeded: Callable[[], contextlib.AbstractContextManager[None]] = contextlib.nullcontext,
    ) -> tuple[np.ndarray, float]:
        """The maximiser (d,) of the posterior mean and its value (return units).

        ``mean_acqf()`` builds BoTorch's ``PosteriorMean`` of the return;
        ``seeded()`` is the step's seeded torch context, for a search that draws from torch.
        """

    @property
    def options(self) -> dict[str, Any]:
        """A JSON description of the configuration (part of the optimiser's identity)."""
        return {"optimiser": type(self).__name__}


def _best_training_point(
    posterior: PosteriorEvaluator, identity: bool = False
) -> tuple[np.ndarray, np.ndarray, float]:
    """The training inputs' order by posterior mean (best first), the best one and its mean.

    With ``identity``, a closed-form posterior's means at the data come from
    :meth:`~activetouch.search.gp_posterior.ClosedFormPosterior.train_mean` (O(n), equal
    to rounding) instead of the kernel between the data (O(n^2)).
    """
    train_mean = (
        posterior.train_mean()
        if identity and isinstance(posterior, ClosedFormPosterior)
        else posterior.mean_values(posterior.train_x)
    )
    best = int(np.argmax(train_mean))
    order = np.argsort(train_mean)[::-1]
    return order, posterior.train_x[best].copy(), float(train_mean[best])


class Direct(AcquisitionOptimiser):
    """DIRECT (``scipy.optimize.direct``) on the acquisition, then an L-BFGS-B polish.

    DIRECT evaluates the closed form where the acquisition has one (a few
    NumPy calls per point), else BoTorch's function one point at a time.
    The posterior mean's maximum lies near the data (the mean is a sum of
    kernels centred on them), so :meth:`maximise_mean` polishes the best
    ``mean_starts`` data points by L-BFGS-B on the mean and its gradient.

    Parameters
    ----------
    maxfun : int or None
        DIRECT's evaluation budget per maximisation (None: ``500 d``).
    mean_starts : int
        Data points polished in the search for the posterior-mean maximum (>= 1).
    polish : bool
        Polish DIRECT's best point by L-BFGS-B (finite differences) on the acquisition.
    batched : bool
        Run :func:`~activetouch.search.batched_direct.batched_direct`, which
        evaluates each DIRECT iteration's points in one call (one matrix
        product of the closed-form posterior), instead of SciPy's DIRECT, one
        call per point, and ranks the data by their posterior means from
        ``K alpha = y - noise alpha`` (O(n)) instead of the kernel between
        them (O(n^2)). The same method, other candidates: off by default.

    Examples
    --------
    >>> Direct(maxfun=300).options
    {'optimiser': 'Direct', 'maxfun': 300, 'mean_starts': 5, 'polish': True}
    >>> Direct(batched=True).options["batched"]
    True
    """

    def __init__(
        self,
        maxfun: int | None = None,
        mean_starts: int = POLISHED_STARTS,
        polish: bool = True,
        batched: bool = False,
    ) -> None:
        self.maxfun = None if maxfun is None else check_int(maxfun, "maxfun", 10)
        self.mean_starts = check_int(mean_starts, "mean_starts", 1)
        self.polish = bool(polish)
        self.batched = bool(batched)

    def budget(self, dim: int) -> int:
        """DIRECT's evaluations for ``dim`` parameters."""
        return 500 * dim if self.maxfun is None else self.maxfun

    def maximise(self, proposal: Proposal) -> np.ndarray:
        f = proposal.values

        def neg(v: np.ndarray) -> float:
            return -float(f(v[None, :])[0])

        box = [(0.0, 1.0)] * proposal.dim
        if self.batched:
            x, value, _ = batched_direct(lambda u: -f(u), proposal.dim, self.budget(proposal.dim))
            best_u, best_v = x, value
        else:
            res = direct(
                neg, box, maxfun=self.budget(proposal.dim), locally_biased=False, len_tol=1e-8
            )
            best_u, best_v = np.clip(res.x, 0.0, 1.0), neg(np.clip(res.x, 0.0, 1.0))
        if not self.polish:
            return best_u
        polished = minimize(neg, best_u, method="L-BFGS-B", bounds=box)
        if polished.fun < best_v:
            best_u = np.clip(polished.x, 0.0, 1.0)
        return best_u

    def maximise_mean(
        self,
        posterior: PosteriorEvaluator,
        mean_acqf: Callable[[], AcquisitionFunction],
        seeded: Callable[[], contextlib.AbstractContextManager[None]] = contextlib.nullcontext,
    ) -> tuple[np.ndarray, float]:
        order, u, value = _best_training_point(posterior, identity=self.batched)
        for start in posterior.train_x[order[: self.mean_starts]]:
            x, v = polish_mean(posterior, start)
            if v > value:
                u, value = x, v
        return u, value

    @property
    def options(self) -> dict[str, Any]:
        options: dict[str, Any] = {
            "optimiser": "Direct",
            "maxfun": self.maxfun,
            "mean_starts": self.mean_starts,
            "polish": self.polish,
        }
        # recorded only when on, so the configurations of earlier trial logs stay as they were
        if self.batched:
            options["batched"] = True
        return options


class OptimizeAcqf(AcquisitionOptimiser):
    """BoTorch's ``optimize_acqf``: multi-start L-BFGS-B from the best of ``raw_samples`` points.

    Examples
    --------
    >>> OptimizeAcqf(num_restarts=2).options
    {'optimiser': 'OptimizeAcqf', 'num_restarts': 2, 'raw_samples': 128}
    """

    def __init__(self, num_restarts: int = 4, raw_samples: int = 128) -> None:
        self.num_restarts = check_int(num_restarts, "num_restarts", 1)
        self.raw_samples = check_int(raw_samples, "raw_samples", 1)

    def optimise(self, acqf: AcquisitionFunction, dim: int) -> np.ndarray:
        """``optimize_acqf`` on ``acqf`` over the unit cube, seeded from torch's generator."""
        box = torch.tensor([[0.0] * dim, [1.0] * dim], dtype=torch.float64)
        seed = int(torch.randint(0, 2**31 - 1, (1,)).item())
        with warnings.catch_warnings():
            # BoTorch warns, then retries from new starting points, when L-BFGS-B stops
            # abnormally (flat log-acquisitions far from the data do that); the retry is the fix.
            warnings.filterwarnings("ignore", "Optimization failed", RuntimeWarning)
            candidate, _ = optimize_acqf(
                acqf,
                bounds=box,
                q=1,
                num_restarts=self.num_restarts,
                raw_samples=self.raw_samples,
                options={"seed": seed},
            )
        return np.clip(candidate.detach().numpy().reshape(-1).astype(float), 0.0, 1.0)

    def maximise(self, proposal: Proposal) -> np.ndarray:
        return self.optimise(proposal.acqf, proposal.dim)

    def maximise_mean(
        self,
        posterior: PosteriorEvaluator,
        mean_acqf: Callable[[], AcquisitionFunction],
        seeded: Callable[[], contextlib.AbstractContextManager[None]] = contextlib.nullcontext,
    ) -> tuple[np.ndarray, float]:
        _, u, value = _best_training_point(posterior)
        with seeded():
            x = self.optimise(mean_acqf(), u.size)
        v = float(posterior.mean(x[None, :])[0][0])
        if v > value:
            u, value = x, v
        return u, value

    @property
    def options(self) -> dict[str, Any]:
        return {
            "optimiser": "OptimizeAcqf",
            "num_restarts": self.num_restarts,
            "raw_samples": self.raw_samples,
        }
