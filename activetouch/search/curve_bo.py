"""Bayesian optimisation with whole threshold curves: a GP per threshold, the threshold read off.

:class:`ThresholdCurveBO` searches a policy family whose threshold is
counterfactual (its moves do not depend on it, see
:mod:`activetouch.tasks.threshold_curves`). Every episode runs at one
threshold, the cap, and so yields its outcome at every threshold below
it. The search is Bayesian optimisation over the *other* parameters (for
ActiveFocal, the focal point): a BoTorch ``SingleTaskGP`` with one output per
threshold of a grid (a batch of independent GPs, each with its own noise
and lengthscale, fitted together by ``fit_gpytorch_mll``) models the
expected taps and the error rate at each threshold as functions of those
parameters. A trial asks for the parameters maximising the upper
confidence bound of the best threshold's return ``-(c T + e)``; the
recommendation for any ``c`` is the posterior mean's maximum over the
parameters and the threshold grid, from the same fit.

The optimiser needs each episode's curve, not only its return: a search
loop hands them over with :meth:`ThresholdCurveBO.observe` before
:meth:`~activetouch.search.Optimiser.tell`
(:func:`~activetouch.search.optimise` does it for objectives with a
``curves`` method, such as the perception tasks).
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from activetouch.search.bounds import Bounds
from activetouch.search.optimiser import (
    Optimiser,
    RNGLike,
    check_fraction,
    check_int,
    check_positive,
)
from activetouch.threads import limited_threads

if TYPE_CHECKING:
    from botorch.models import SingleTaskGP

    from activetouch.tasks.threshold_curves import ThresholdCurves


class ThresholdCurveBO(Optimiser):
    """BO over the non-threshold parameters; the threshold chosen from counterfactual curves.

    Parameters
    ----------
    bounds : Bounds
        The family's box; one coordinate is the threshold.
    rng : numpy.random.Generator, int, SeedSequence or None
        Draws the initial design.
    threshold_index : int
        Which coordinate is the threshold (the family's ``threshold_index``).
    cost : float
        The cost per tap ``c`` the trials are chosen for (the task's).
    n_init : int
        Trials of the initial design: stratified over the other parameters.
    cap : float
        The threshold every episode runs to; outcomes are known for every
        threshold up to it (probability).
    resolution : float
        Spacing of the threshold grid the GPs model, from the lower bound
        to ``cap`` (probability).
    beta : float
        Weight of the posterior standard deviation in the upper confidence
        bound.
    candidates : int
        Points of the other parameters the acquisition and the
        recommendation are maximised over (a grid in one dimension, a
        scrambled Sobol set otherwise).
    caution : float
        The recommendation maximises the posterior mean minus this many
        posterior standard deviations (0: the mean), so that it avoids
        parameters few episodes have tried.
    margin : float
        The recommendation scores a threshold by the posterior mean averaged
        over the thresholds within this distance (probability): the return
        falls steeply where a threshold passes the MAP probability most
        episodes reach after a given tap, and the data place that step
        only to within a few hundredths.

    Examples
    --------
    >>> bounds = Bounds([0.01, -40.0], [0.999, 0.0])
    >>> opt = ThresholdCurveBO(bounds, rng=0, n_init=4)
    >>> float(opt.ask()[0, 0]), len(opt.thresholds)
    (0.6, 60)
    """

    #: A search loop must hand over each episode's curve (see :meth:`observe`).
    needs_curves: ClassVar[bool] = True
    _state_attrs = ("X", "curve_data", "_design", "_candidates")

    def __init__(
        self,
        bounds: Bounds,
        rng: RNGLike = None,
        threshold_index: int = 0,
        cost: float = 0.1,
        n_init: int = 8,
        cap: float = 0.6,
        resolution: float = 0.01,
        beta: float = 2.0,
        candidates: int = 201,
        caution: float = 1.0,
        margin: float = 0.02,
    ) -> None:
        super().__init__(bounds, rng)
        self.threshold_index = check_int(threshold_index, "threshold_index", 0)
        if self.threshold_index >= self.dim:
            raise ValueError(
                f"threshold_index {threshold_index} is not one of {self.dim} parameters"
            )
        if self.dim < 2:
            raise ValueError("ThresholdCurveBO needs at least one parameter besides the threshold")
        low = float(bounds.low[self.threshold_index])
        high = float(bounds.high[self.threshold_index])
        self.cost = check_positive(cost, "cost")
        self.n_init = check_int(n_init, "n_init", 2)
        self.cap = check_fraction(cap, "cap")
        if not low < self.cap <= high:
            raise ValueError(f"cap {cap} must lie inside the threshold's bounds ({low}, {high}]")
        self.resolution = check_positive(resolution, "resolution")
        self.beta = check_positive(beta, "beta")
        self.n_candidates = check_int(candidates, "candidates", 2)
        self.caution = float(caution)
        if not (np.isfinite(self.caution) and self.caution >= 0):
            raise ValueError(f"caution must be a number >= 0, got {caution}")
        self.margin = float(margin)
        if not (np.isfinite(self.margin) and self.margin >= 0):
            raise ValueError(f"margin must be a number >= 0 (probability), got {margin}")
        self.options = {
            "threshold_index": self.threshold_index,
            "cost": self.cost,
            "n_init": self.n_init,
            "cap": self.cap,
            "resolution": self.resolution,
            "beta": self.beta,
            "candidates": self.n_candidates,
            "caution": self.caution,
            "margin": self.margin,
        }
        grid = np.arange(low, self.cap + 1e-9, self.resolution)
        self.thresholds = np.unique(np.round(np.minimum(grid, self.cap), 9))
        self.others = np.array([i for i in range(self.dim) if i != self.threshold_index])
        self.X = np.empty((0, self.dim))
        self.curve_data: dict[str, Any] | None = None
        self._curves: ThresholdCurves | None = None
        self._staged: ThresholdCurves | None = None
        # the last fit, keyed by (episodes, c): ask and recommend of one trial share it
        self._model: tuple[tuple[int, float], SingleTaskGP] | None = None
        self._design = self._initial_design()
        self._candidates = self._candidate_set()

    # -- data ---------------------------------------------------------------
    def observe(self, curves: ThresholdCurves) -> None:
        """Hand over the curves of the pending candidates' episodes (one per candidate).

        Call it after :meth:`ask` and before :meth:`tell`; ``tell``'s
        returns are then only checked, the curves are what is learnt from.
        """
        self._staged = curves

    @property
    def curves(self) -> ThresholdCurves | None:
        """Every episode's curve so far (``None`` before the first trial)."""
        if self._curves is None and self.curve_data is not None:
            from activetouch.tasks.threshold_curves import ThresholdCurves

            self._curves = ThresholdCurves.from_json(self.curve_data)
        return self._curves

    @property
    def n_observations(self) -> int:
        """Episodes seen."""
        return int(self.X.shape[0])

    def _tell(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        staged, self._staged = self._staged, None
        if staged is None or staged.n != thetas.shape[0]:
            raise ValueError(
                "ThresholdCurveBO learns from each episode's threshold curve: call "
                "observe(curves) with one curve per candidate before tell() (optimise() does "
                "this for a task with a curves() method)"
            )
        from activetouch.tasks.threshold_curves import ThresholdCurves

        previous = self.curves
        self._curves = (
            staged if previous is None else ThresholdCurves.concatenate([previous, staged])
        )
        self.curve_data = self._curves.to_json()
        self.X = np.vstack([self.X, thetas])

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self._curves, self._staged, self._model = None, None, None

    # -- design -------------------------------------------------------------
    def _initial_design(self) -> np.ndarray:
        """``n_init`` points of the other parameters, one per stratum of the first (unit cube)."""
        k = self.others.size
        u = self.rng.random((self.n_init, k))
        u[:, 0] = (self.rng.permutation(self.n_init) + u[:, 0]) / self.n_init
        return u

    def _candidate_set(self) -> np.ndarray:
        k = self.others.size
        if k == 1:
            return np.linspace(0.0, 1.0, self.n_candidates)[:, None]
        from scipy.stats import qmc

        sobol = qmc.Sobol(k, scramble=True, seed=np.random.default_rng(self.rng.integers(2**32)))
        return sobol.random(self.n_candidates)

    def _theta(self, unit_others: np.ndarray, threshold: float) -> np.ndarray:
        theta = np.empty(self.dim)
        lo, hi = self.bounds.low[self.others], self.bounds.high[self.others]
        theta[self.others] = lo + unit_others * (hi - lo)
        theta[self.threshold_index] = threshold
        return np.clip(theta, self.bounds.low, self.bounds.high)

    def _ask(self) -> np.ndarray:
        n = self.n_observations
        if n < self.n_init:
            return self._theta(self._design[n], self.cap)[None, :]
        mean, sd = self.posterior(self.cost, self.fit())
        ucb = (mean + self.beta * sd).max(axis=1)
        return self._theta(self._candidates[int(np.argmax(ucb))], self.cap)[None, :]

    # -- model --------------------------------------------------------------
    def _unit_others(self) -> np.ndarray:
        lo, hi = self.bounds.low[self.others], self.bounds.high[self.others]
        return (self.X[:, self.others] - lo) / (hi - lo)

    def fit(self, c: float | None = None) -> SingleTaskGP:
        """The GP of expected taps and error at every threshold (2 m outputs) on the data.

        The outputs share one lengthscale and one noise level (in each
        output's standardised units), fitted by marginal likelihood to the
        return ``-(c T + e)`` at the threshold with the best mean: a single
        small fit per trial, and the 2 m posteriors then cost one batched
        Cholesky factorisation.
        """
        import torch
        from botorch.exceptions import InputDataWarning
        from botorch.fit import fit_gpytorch_mll
        from botorch.models import SingleTaskGP
        from botorch.models.transforms import Standardize
        from gpytorch.mlls import ExactMarginalLogLikelihood

        c = self.cost if c is None else c
        key = (self.n_observations, float(c))
        if self._model is not None and self._model[0] == key:
            return self._model[1]
        curves = self.curves
        if curves is None or curves.n < 2:
            raise ValueError("the curve model needs at least two episodes")
        taps, correct, _ = curves.outcomes(self.thresholds)
        error = 1.0 - correct
        returns = -(c * taps + error)
        best = int(np.argmax(returns.mean(axis=0)))
        x = torch.as_tensor(self._unit_others(), dtype=torch.float64)
        y = torch.as_tensor(np.hstack([taps, error]), dtype=torch.float64)
        with warnings.catch_warnings(), limited_threads(1), torch.random.fork_rng():
            # outputs constant over the episodes (every episode one tap at a low threshold)
            warnings.simplefilter("ignore", InputDataWarning)
            torch.manual_seed(self.n_observations)
            single = SingleTaskGP(
                x,
                torch.as_tensor(returns[:, [best]], dtype=torch.float64),
                outcome_transform=Standardize(m=1),
            )
            fit_gpytorch_mll(ExactMarginalLogLikelihood(single.likelihood, single))
            model = SingleTaskGP(x, y, outcome_transform=Standardize(m=y.shape[1]))
        with torch.no_grad():
            model.covar_module.raw_lengthscale[:] = single.covar_module.raw_lengthscale
            model.likelihood.noise_covar.raw_noise[:] = single.likelihood.noise_covar.raw_noise
            model.mean_module.raw_constant.zero_()
        model.eval()
        self._model = (key, model)
        return model

    def posterior(
        self, c: float, model: SingleTaskGP | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Mean and sd of the return ``-(c T + e)`` at every candidate and threshold, (g, m)."""

        model = self.fit() if model is None else model
        mean, var = self._marginals(model)
        m = self.thresholds.size
        r_mean = -(c * mean[:, :m] + mean[:, m:])
        r_sd = np.sqrt(c**2 * var[:, :m] + var[:, m:])
        return r_mean, r_sd

    def _marginals(self, model: SingleTaskGP) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and variance of every output at every candidate, (g, 2 m) each.

        The outputs share one RBF lengthscale, one noise level and a zero
        mean (in standardised units, see :meth:`fit`), so they share one
        kernel matrix: one Cholesky factor and one set of predictive
        variances serve all 2 m outputs. BoTorch's ``posterior`` forms each
        output's joint covariance instead, 400 times slower here; the test
        suite holds the two equal.
        """
        import torch

        with torch.no_grad(), limited_threads(1):
            x = model.train_inputs[0][0]
            points = torch.as_tensor(self._candidates, dtype=torch.float64)
            lengthscale = model.covar_module.lengthscale.reshape(-1)[0]
            noise = model.likelihood.noise.reshape(-1)[0]

            def rbf(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
                return torch.exp(-0.5 * torch.cdist(a / lengthscale, b / lengthscale).pow(2))

            chol = torch.linalg.cholesky(rbf(x, x) + noise * torch.eye(x.shape[0], dtype=x.dtype))
            cross = rbf(points, x)
            mean = cross @ torch.cholesky_solve(model.train_targets.T, chol)
            root = torch.linalg.solve_triangular(chol, cross.T, upper=False)
            var = (1.0 - root.pow(2).sum(0)).clamp_min(0.0)
            transform = model.outcome_transform
            means, stdvs = transform.means.reshape(1, -1), transform.stdvs.reshape(1, -1)
            return (
                (mean * stdvs + means).numpy(),
                (var[:, None] * stdvs.pow(2)).numpy(),
            )

    def recommend(self, c: float | None = None) -> np.ndarray:
        """The posterior mean's maximiser of ``-(c T + e)`` (default ``c``: :attr:`cost`)."""
        c = self.cost if c is None else check_positive(c, "c")
        if self.n_observations < 2:
            return self._theta(np.full(self.others.size, 0.5), self.cap)
        mean, sd = self.posterior(c, self.fit(c))
        width = round(self.margin / self.resolution)
        if width:
            # the mean over the window of thresholds, the window cut at the grid's ends
            kernel = np.ones(2 * width + 1)
            counts = np.convolve(np.ones(mean.shape[1]), kernel, mode="same")
            mean = np.apply_along_axis(np.convolve, 1, mean, kernel, mode="same") / counts
        score = mean - self.caution * sd
        g, j = np.unravel_index(int(np.argmax(score)), score.shape)
        return self._theta(self._candidates[g], float(self.thresholds[j]))

    def tradeoff(self, c: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Posterior mean taps and error rate of every (candidate, threshold) policy.

        The model is fitted for cost ``c`` (its hyperparameters come from
        the return at that cost; default :attr:`cost`).

        Returns
        -------
        thetas : ndarray, shape (g * m, d)
            The policies.
        taps : ndarray, shape (g * m,)
            Expected decision time, taps (at least 1).
        error : ndarray, shape (g * m,)
            Expected error rate (probability, clipped to [0, 1]).
        """

        mean, _ = self._marginals(self.fit(c))
        m = self.thresholds.size
        g = self._candidates.shape[0]
        thetas = np.array(
            [self._theta(self._candidates[i], float(t)) for i in range(g) for t in self.thresholds]
        )
        # a GP's mean can leave the outcome's range (below one tap, a negative error rate)
        # far from the data; the trade-off reports it inside
        taps = np.clip(mean[:, :m].reshape(-1), 1.0, None)
        error = np.clip(mean[:, m:].reshape(-1), 0.0, 1.0)
        return thetas, taps, error

    def pareto_front(self, c: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The policies of :meth:`tradeoff` that no other beats on both taps and error.

        Sorted by expected taps (increasing, so error decreasing); the
        recommendation for any cost lies on it.
        """
        thetas, taps, error = self.tradeoff(c)
        order = np.lexsort((error, taps))
        best = np.minimum.accumulate(error[order])
        keep = np.r_[True, best[1:] < best[:-1]]
        front = order[keep]
        return thetas[front], taps[front], error[front]
