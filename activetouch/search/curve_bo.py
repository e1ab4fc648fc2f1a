"""Bayesian optimisation with whole threshold curves: a GP per threshold, the threshold read off.

:class:`ThresholdCurveBO` searches a policy family whose threshold is
counterfactual (its moves do not depend on it, see
:mod:`activetouch.tasks.threshold_curves`). Every episode runs at one
threshold, the cap, and so yields its outcome at every threshold below
it. The search is Bayesian optimisation over the *other* parameters (for
ActiveFocal, the focal point): a BoTorch ``SingleTaskGP`` with one output per
threshold of a grid (one lengthscale shared, each output its own signal
and noise variance, see :meth:`ThresholdCurveBO.fit`) models the
expected taps and the error rate at each threshold as functions of those
parameters. Every other trial asks for the parameters maximising the
upper confidence bound of the best threshold's return ``-(c T + e)`` (the
challenger), the rest for the current recommendation's (the leader); the
recommendation for any ``c`` is the maximum over the parameters and the
threshold grid of a cautious posterior mean, from the same fit. An
episode's outcome where it decides at its first tap, which comes before
any move, is replaced by the mean over all episodes.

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

#: How the GPs' observation noise is set (see :class:`ThresholdCurveBO`).
NOISE_MODELS = ("known", "fitted", "per-output")
#: How trials after the initial design choose their parameters (see :class:`ThresholdCurveBO`).
DESIGNS = ("leader-challenger", "ucb")
#: What the recommendation's caution compares (see :class:`ThresholdCurveBO`).
CAUTION_OVER = ("points", "policies")

if TYPE_CHECKING:
    from botorch.models import SingleTaskGP
    from botorch.models.model import Model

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
    noise : {"per-output", "fitted", "known"}
        ``"per-output"`` (the default): one lengthscale for every output,
        and each output its own signal variance and noise, all chosen by the
        summed marginal likelihood of the outputs (see
        :func:`per_output_model`; docs/results.md 4.1.9 measures it against
        the others). ``"fitted"``: one GP fit to the return at the best threshold gives
        every output its lengthscale and noise (in standardised units).
        ``"known"``: the taps' outputs get theirs from a fit to the taps at
        that threshold, and the errors' outputs a noise fixed at each one's
        Bernoulli variance at the pooled error rate, with a fitted signal
        variance and lengthscale (docs/results.md 4.1.8 compares them).
    design : {"leader-challenger", "ucb"}
        After the initial design, every other trial goes to the current
        recommendation's parameters (``"leader-challenger"``, the default, as
        in best-arm identification), so that the recommended point has its
        own episodes, and the rest maximise the upper confidence bound; or
        every trial maximises it (``"ucb"``).
    pool_first_tap : bool
        Replace each episode's outcome where it decides at its first tap by
        the mean over all episodes: the first tap comes before any move, so
        its outcome does not depend on the parameters searched (unbiased,
        and less noisy at low thresholds). True (the default) of
        ActiveFocal, whose first tap is at the episode's random start; turn
        it off for a family whose other parameters place the first tap.
    caution_over : {"policies", "points"}
        ``"policies"``: the caution's lower bound is maximised over every
        (point, threshold) pair; ``"points"``: each point's threshold is
        its mean's maximiser, and only points are compared by the bound.
    min_lengthscale : float
        The shortest lengthscale (unit box) the ``"per-output"`` fit may
        choose. Without a floor the marginal likelihood often picks the
        shortest it is offered: the GPs then interpolate single episodes,
        whose taps are heavy-tailed, and a point two lucky episodes visited
        can outscore the ridge (docs/results.md 4.1.11). The default, 0.1
        of the box, is 4 mm for ActiveFocal's focal point, against a ridge
        about 10 mm wide.
    heteroscedastic : bool
        With ``noise="per-output"``, fit twice: the second fit gives each
        episode a noise variance in proportion to the squared residuals of
        the first, smoothed over the box (:func:`_episode_noise_weights`).
        Far from the ridge an episode's return is two to six times as noisy
        as on it, and one noise level for the whole box trusts the few
        episodes there too much (docs/results.md 4.1.12).
    step_guard : float
        The recommendation's threshold is lowered by this much (probability,
        to the grid) unless the data near the recommended point show the
        step above it (see ``step_window``); 0 turns the guard off. A few
        episodes in a hundred never reach some MAP probability and run to
        the step limit, so the return falls steeply at the threshold where
        they start, and the fifty or so episodes of a 100-episode run near
        its recommended point miss that step in about two runs of three;
        just below the step the return rises only slowly with the threshold
        (docs/results.md 4.1.13).
    step_window : float
        The step counts as seen when an episode near the recommended point
        ran to the step limit with its highest MAP probability above the
        recommended threshold and at most this much above it (probability).
        Near: a kernel weight above 1/2 with the taps' fitted lengthscale,
        within 1.18 lengthscales (4.7 mm of focal point at the floor, 0.1).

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
        noise: str = "per-output",
        design: str = "leader-challenger",
        pool_first_tap: bool = True,
        caution_over: str = "policies",
        min_lengthscale: float = 0.1,
        heteroscedastic: bool = True,
        step_guard: float = 0.02,
        step_window: float = 0.05,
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
        if noise not in NOISE_MODELS:
            raise ValueError(f"noise must be one of {NOISE_MODELS}, got {noise!r}")
        self.noise = noise
        if design not in DESIGNS:
            raise ValueError(f"design must be one of {DESIGNS}, got {design!r}")
        self.design = design
        self.pool_first_tap = bool(pool_first_tap)
        if caution_over not in CAUTION_OVER:
            raise ValueError(f"caution_over must be one of {CAUTION_OVER}, got {caution_over!r}")
        self.caution_over = caution_over
        self.min_lengthscale = check_positive(min_lengthscale, "min_lengthscale")
        if self.min_lengthscale >= PER_OUTPUT_MAX_LENGTHSCALE:
            raise ValueError(
                f"min_lengthscale must be below {PER_OUTPUT_MAX_LENGTHSCALE} (unit box), "
                f"got {min_lengthscale}"
            )
        self.heteroscedastic = bool(heteroscedastic)
        self.step_guard = _checked_guard(step_guard, self.resolution)
        self.step_window = check_positive(step_window, "step_window")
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
            "noise": self.noise,
            "design": self.design,
            "pool_first_tap": self.pool_first_tap,
            "caution_over": self.caution_over,
            "min_lengthscale": self.min_lengthscale,
            "heteroscedastic": self.heteroscedastic,
            "step_guard": self.step_guard,
            "step_window": self.step_window,
        }
        grid = np.arange(low, self.cap + 1e-9, self.resolution)
        self.thresholds = np.unique(np.round(np.minimum(grid, self.cap), 9))
        self.others = np.array([i for i in range(self.dim) if i != self.threshold_index])
        self.X = np.empty((0, self.dim))
        self.curve_data: dict[str, Any] | None = None
        self._curves: ThresholdCurves | None = None
        self._staged: ThresholdCurves | None = None
        # the last fit, keyed by (episodes, c): ask and recommend of one trial share it
        self._model: tuple[tuple[int, float | None], Model] | None = None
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
        model = self.fit()
        if self.design == "leader-challenger" and (n - self.n_init) % 2 == 0:
            return self._theta(self._candidates[self._leader(model)[0]], self.cap)[None, :]
        mean, sd = self.posterior(self.cost, model)
        ucb = (mean + self.beta * sd).max(axis=1)
        return self._theta(self._candidates[int(np.argmax(ucb))], self.cap)[None, :]

    # -- model --------------------------------------------------------------
    def _unit_others(self) -> np.ndarray:
        lo, hi = self.bounds.low[self.others], self.bounds.high[self.others]
        return (self.X[:, self.others] - lo) / (hi - lo)

    def fit(self, c: float | None = None) -> Model:
        """The GP of expected taps and error at every threshold (2 m outputs) on the data.

        With ``noise="per-output"`` it is :func:`per_output_model` of the
        outcomes, which does not depend on ``c``. With ``noise="fitted"``
        the outputs share one lengthscale and one noise level (in each
        output's standardised units), fitted by
        marginal likelihood to the return ``-(c T + e)`` at the threshold
        with the best mean: a single small fit per trial, and the 2 m
        posteriors then cost one batched Cholesky factorisation. With
        ``noise="known"`` it is a ``ModelListGP`` of two such models, the
        taps' (fitted to the taps at that threshold) and the errors' (noise
        fixed, see :class:`ThresholdCurveBO`).
        """
        import torch
        from botorch.exceptions import InputDataWarning
        from botorch.models import ModelListGP

        c = self.cost if c is None else c
        # the per-output fit is the same for every c: one fit serves every recommendation
        key = (self.n_observations, None if self.noise == "per-output" else float(c))
        if self._model is not None and self._model[0] == key:
            return self._model[1]
        curves = self.curves
        if curves is None or curves.n < 2:
            raise ValueError("the curve model needs at least two episodes")
        taps, correct, _ = curves.outcomes(self.thresholds)
        error = 1.0 - correct
        if self.pool_first_tap:
            taps, error = _pooled_first_tap(curves, self.thresholds, taps, error)
        returns = -(c * taps + error)
        best = int(np.argmax(returns.mean(axis=0)))
        x = torch.as_tensor(self._unit_others(), dtype=torch.float64)
        with warnings.catch_warnings(), limited_threads(1), torch.random.fork_rng():
            # outputs constant over the episodes (every episode one tap at a low threshold)
            warnings.simplefilter("ignore", InputDataWarning)
            torch.manual_seed(self.n_observations)
            if self.noise == "per-output":
                y = np.hstack([taps, error])
                model: Model = per_output_model(x, y, self.min_lengthscale)
                if self.heteroscedastic:
                    weights = _episode_noise_weights(model, x.numpy(), y)
                    model = per_output_model(x, y, self.min_lengthscale, weights)
            elif self.noise == "known":
                model = ModelListGP(
                    _shared_model(x, taps, taps[:, best], known_noise=False),
                    _shared_model(x, error, error[:, best], known_noise=True),
                )
            else:
                model = _shared_model(x, np.hstack([taps, error]), returns[:, best], False)
        model.eval()
        self._model = (key, model)
        return model

    def lengthscales(self, c: float | None = None) -> np.ndarray:
        """The fitted lengthscale (unit box) of the taps' GPs and of the errors', shape (2,).

        Equal when one fit serves both (``noise="fitted"``).
        """
        from botorch.models import ModelListGP

        model = self.fit(c)
        parts = model.models if isinstance(model, ModelListGP) else [model, model]
        out = []
        for part in parts:
            covar = getattr(part.covar_module, "base_kernel", part.covar_module)
            out.append(float(covar.lengthscale.detach().reshape(-1)[0]))
        return np.array(out)

    def posterior(self, c: float, model: Model | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Mean and sd of the return ``-(c T + e)`` at every candidate and threshold, (g, m)."""

        model = self.fit() if model is None else model
        mean, var = self._marginals(model)
        m = self.thresholds.size
        r_mean = -(c * mean[:, :m] + mean[:, m:])
        r_sd = np.sqrt(c**2 * var[:, :m] + var[:, m:])
        return r_mean, r_sd

    def _marginals(self, model: Model) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and variance of every output at every candidate, (g, 2 m) each.

        The outputs share one RBF lengthscale, one noise level and a zero
        mean (in standardised units, see :meth:`fit`), so they share one
        kernel matrix: one Cholesky factor and one set of predictive
        variances serve all 2 m outputs. BoTorch's ``posterior`` forms each
        output's joint covariance instead, 400 times slower here; the test
        suite holds the two equal.
        """
        import torch
        from botorch.models import ModelListGP

        if isinstance(model, ModelListGP):
            parts = [self._marginals(sub) for sub in model.models]
            return np.hstack([p[0] for p in parts]), np.hstack([p[1] for p in parts])
        if self.noise == "per-output":
            return _per_output_marginals(model, self._candidates)
        with torch.no_grad(), limited_threads(1):
            x = model.train_inputs[0][0]
            points = torch.as_tensor(self._candidates, dtype=torch.float64)
            covar = model.covar_module
            outputscale = 1.0
            if hasattr(covar, "base_kernel"):
                outputscale = covar.outputscale.reshape(-1)[0]
                covar = covar.base_kernel
            lengthscale = covar.lengthscale.reshape(-1)[0]
            noise = model.likelihood.noise.reshape(-1)[0]

            def rbf(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
                d = torch.cdist(a / lengthscale, b / lengthscale)
                return outputscale * torch.exp(-0.5 * d.pow(2))

            chol = torch.linalg.cholesky(rbf(x, x) + noise * torch.eye(x.shape[0], dtype=x.dtype))
            cross = rbf(points, x)
            mean = cross @ torch.cholesky_solve(model.train_targets.T, chol)
            root = torch.linalg.solve_triangular(chol, cross.T, upper=False)
            var = (outputscale - root.pow(2).sum(0)).clamp_min(0.0)
            transform = model.outcome_transform
            means, stdvs = transform.means.reshape(1, -1), transform.stdvs.reshape(1, -1)
            return (
                (mean * stdvs + means).numpy(),
                (var[:, None] * stdvs.pow(2)).numpy(),
            )

    def recommend(self, c: float | None = None, step_guard: float | None = None) -> np.ndarray:
        """The policy of best ``-(c T + e)`` (default ``c``: :attr:`cost`).

        The posterior mean's maximiser (averaged over ``margin``, less
        ``caution`` standard deviations), its threshold lowered by
        ``step_guard`` (default: the optimiser's; probability, rounded to
        the grid) where the data do not show the step above it.
        """
        c = self.cost if c is None else check_positive(c, "c")
        guard = (
            self.step_guard if step_guard is None else _checked_guard(step_guard, self.resolution)
        )
        if self.n_observations < 2:
            return self._theta(np.full(self.others.size, 0.5), self.cap)
        g, j = self._leader(self.fit(c), c)
        if guard and not self._step_seen(g, float(self.thresholds[j]), c):
            j = max(j - round(guard / self.resolution), 0)
        return self._theta(self._candidates[g], float(self.thresholds[j]))

    def _step_seen(self, g: int, threshold: float, c: float) -> bool:
        """Whether an episode near candidate ``g`` stalled above ``threshold``, within the window.

        Stalled: it ran to the step limit without reaching the cap. Near: its
        kernel weight at the candidate, with the fit's lengthscale, is above
        1/2.
        """
        curves = self.curves
        assert curves is not None
        peak = curves.highest
        lengthscale = float(self.lengthscales(c)[0])
        d2 = ((self._unit_others() - self._candidates[g]) ** 2).sum(axis=1)
        near = d2 < 2.0 * np.log(2.0) * lengthscale**2
        above = (peak > threshold) & (peak <= threshold + self.step_window)
        return bool((curves.forced & near & above).any())

    def _leader(self, model: Model, c: float | None = None) -> tuple[int, int]:
        """The best policy's candidate and threshold indices under ``model``, before the guard."""
        mean, sd = self.posterior(self.cost if c is None else c, model)
        width = round(self.margin / self.resolution)
        if width:
            # the mean over the window of thresholds, the window cut at the grid's ends
            kernel = np.ones(2 * width + 1)
            counts = np.convolve(np.ones(mean.shape[1]), kernel, mode="same")
            mean = np.apply_along_axis(np.convolve, 1, mean, kernel, mode="same") / counts
        if self.caution_over == "points":
            # thresholds at one point share its episodes: compare them by their means, and
            # points by the lower bound at each one's best threshold
            best = np.argmax(mean, axis=1)
            rows = np.arange(mean.shape[0])
            point = int(np.argmax(mean[rows, best] - self.caution * sd[rows, best]))
            return point, int(best[point])
        score = mean - self.caution * sd
        g, j = np.unravel_index(int(np.argmax(score)), score.shape)
        return int(g), int(j)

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
        posterior mean's best policy for any cost lies on it (the
        recommendation's ``margin``, ``caution`` and ``step_guard`` can move
        it off).
        """
        thetas, taps, error = self.tradeoff(c)
        order = np.lexsort((error, taps))
        best = np.minimum.accumulate(error[order])
        keep = np.r_[True, best[1:] < best[:-1]]
        front = order[keep]
        return thetas[front], taps[front], error[front]


def _checked_guard(step_guard: float, resolution: float) -> float:
    """``step_guard`` as a float, refused unless 0 or at least half a grid step (probability)."""
    guard = float(step_guard)
    if not (np.isfinite(guard) and (guard == 0 or guard >= resolution / 2)):
        raise ValueError(
            f"step_guard must be 0 or at least half the threshold grid's resolution "
            f"({resolution / 2:g}, probability), got {step_guard}"
        )
    return guard


def _unit_noise(y: Any) -> Any:
    """Observation noise equal to each output's variance over the episodes (1 if constant)."""
    var = y.var(dim=0, keepdim=True)
    return var.masked_fill(var < 1e-16, 1.0).expand_as(y).clone()


def _shared_model(x: Any, y: np.ndarray, target: np.ndarray, known_noise: bool) -> SingleTaskGP:
    """A GP of every column of ``y`` (n, k) with the hyperparameters fitted to ``target`` (n,).

    The columns share one lengthscale, one prior signal variance and one
    noise level in their standardised units, and a zero mean there, so one
    Cholesky factor serves them all. With ``known_noise`` each column's
    noise is its variance over the episodes (for a rate of errors, the
    Bernoulli variance at the pooled rate; 1 in standardised units) and the
    signal variance is fitted; otherwise the signal variance is 1 and the
    noise is fitted.
    """
    import torch
    from botorch.fit import fit_gpytorch_mll
    from botorch.models import SingleTaskGP
    from botorch.models.transforms import Standardize
    from botorch.models.utils.gpytorch_modules import get_covar_module_with_dim_scaled_prior
    from gpytorch.kernels import ScaleKernel
    from gpytorch.mlls import ExactMarginalLogLikelihood

    def kernel(batch: torch.Size) -> ScaleKernel:
        base = get_covar_module_with_dim_scaled_prior(ard_num_dims=1, batch_shape=batch)
        return ScaleKernel(base, batch_shape=batch)

    yt = torch.as_tensor(y, dtype=torch.float64)
    r = torch.as_tensor(target[:, None], dtype=torch.float64)
    k = yt.shape[1]
    if known_noise:
        single = SingleTaskGP(
            x, r, _unit_noise(r), covar_module=kernel(torch.Size()),
            outcome_transform=Standardize(m=1),
        )  # fmt: skip
    else:
        single = SingleTaskGP(x, r, outcome_transform=Standardize(m=1))
    fit_gpytorch_mll(ExactMarginalLogLikelihood(single.likelihood, single))
    if known_noise:
        model = SingleTaskGP(
            x, yt, _unit_noise(yt), covar_module=kernel(torch.Size([k])),
            outcome_transform=Standardize(m=k),
        )  # fmt: skip
    else:
        model = SingleTaskGP(x, yt, outcome_transform=Standardize(m=k))
    with torch.no_grad():
        if known_noise:
            model.covar_module.raw_outputscale[:] = single.covar_module.raw_outputscale
            model.covar_module.base_kernel.raw_lengthscale[:] = (
                single.covar_module.base_kernel.raw_lengthscale
            )
            _pin_constant_outputs(model, yt)
        else:
            model.covar_module.raw_lengthscale[:] = single.covar_module.raw_lengthscale
            model.likelihood.noise_covar.raw_noise[:] = single.likelihood.noise_covar.raw_noise
        model.mean_module.raw_constant.zero_()
    model.eval()
    return model


#: The longest lengthscale (unit box) :func:`per_output_model` tries, and how many it tries.
PER_OUTPUT_MAX_LENGTHSCALE = 2.0
PER_OUTPUT_N_LENGTHSCALES = 25
#: Noise-to-signal variance ratios :func:`per_output_model` tries.
PER_OUTPUT_RATIOS = np.geomspace(1e-3, 1e3, 61)
#: The smallest noise variance it sets (standardised units; BoTorch's inferred-noise floor is 1e-4).
_NOISE_FLOOR = 1.5e-4


def per_output_model(
    x: Any, y: np.ndarray, min_lengthscale: float = 0.02, weights: np.ndarray | None = None
) -> SingleTaskGP:
    """A GP of every column of ``y`` (n, k): one lengthscale, per-column signal and noise variance.

    Each column is standardised (BoTorch's ``Standardize``) and gets an RBF
    kernel of its own signal variance ``s2`` and a noise variance ``r * s2``;
    the lengthscale is shared. The hyperparameters maximise the sum over the
    columns of each one's exact log marginal likelihood: for every one of
    :data:`PER_OUTPUT_N_LENGTHSCALES` lengthscales, log-spaced from
    ``min_lengthscale`` to :data:`PER_OUTPUT_MAX_LENGTHSCALE`, one eigendecomposition
    ``R = U diag(lam) U'`` of the correlation matrix gives every column's
    likelihood at every ratio of :data:`PER_OUTPUT_RATIOS` in closed form,
    ``s2`` at its maximum ``mean((U' z)**2 / (lam + r))`` (no priors). A
    column of outcomes whose noise differs from the others' (a rate of rare
    errors beside a smooth expected number of taps) so gets its own noise,
    which one fit shared by every column cannot give, and the 2 m columns
    cost a few milliseconds instead of a batched fit of each. A constant
    column is known exactly (no posterior spread).

    With ``weights`` ``w`` the noise differs between episodes, in the same
    proportion for every column: episode ``i``'s noise variance is
    ``r * s2 * w[i]``. The same closed form holds with ``R`` replaced by
    ``W^-1/2 R W^-1/2`` and ``z`` by ``W^-1/2 z`` (``W = diag(w)``), and the
    model's likelihood is then a ``FixedNoiseGaussianLikelihood``.

    Parameters
    ----------
    x : torch.Tensor, shape (n, d)
        Inputs in the unit box (float64).
    y : ndarray, shape (n, k)
        Outcomes, one column per output.
    min_lengthscale : float
        The shortest lengthscale tried (unit box).
    weights : ndarray, shape (n,), optional
        Each episode's relative noise variance (positive); ``None``: equal.

    Returns
    -------
    botorch.models.SingleTaskGP
        ``k`` outputs with batched hyperparameters, in eval mode.

    Examples
    --------
    >>> import torch
    >>> x = torch.linspace(0, 1, 30, dtype=torch.float64)[:, None]
    >>> rng = np.random.default_rng(0)
    >>> smooth = np.sin(6 * x[:, 0].numpy())
    >>> y = np.stack([smooth + 0.01 * rng.standard_normal(30), rng.standard_normal(30)], 1)
    >>> noise = per_output_model(x, y).likelihood.noise.reshape(-1)
    >>> bool(noise[0] < 0.01 < 0.5 < noise[1])  # standardised units
    True
    """
    import torch
    from botorch.models import SingleTaskGP
    from botorch.models.transforms import Standardize
    from botorch.models.utils.gpytorch_modules import MIN_INFERRED_NOISE_LEVEL
    from gpytorch.constraints import GreaterThan
    from gpytorch.kernels import RBFKernel, ScaleKernel
    from gpytorch.likelihoods import FixedNoiseGaussianLikelihood, GaussianLikelihood

    yt = torch.as_tensor(y, dtype=torch.float64)
    n, k = yt.shape
    batch = torch.Size([k])
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (n,) or not np.all(np.isfinite(w) & (w > 0)):
        raise ValueError(f"weights must be {n} positive numbers, one per episode")
    # no priors: the hyperparameters maximise the marginal likelihood itself
    likelihood: GaussianLikelihood | FixedNoiseGaussianLikelihood
    if weights is None:
        likelihood = GaussianLikelihood(
            batch_shape=batch, noise_constraint=GreaterThan(MIN_INFERRED_NOISE_LEVEL)
        )
    else:
        likelihood = FixedNoiseGaussianLikelihood(torch.ones(k, n, dtype=torch.float64))
    model = SingleTaskGP(
        x, yt, likelihood=likelihood,
        covar_module=ScaleKernel(RBFKernel(batch_shape=batch), batch_shape=batch),
        outcome_transform=Standardize(m=k),
    )  # fmt: skip
    root = 1.0 / np.sqrt(w)
    # (n, k), standardised and divided by each episode's noise scale
    z = model.train_targets.detach().numpy().reshape(k, n).T * root[:, None]
    constant = _constant_outputs(yt).numpy()
    sq = torch.cdist(x, x).pow(2).numpy()
    scale = np.outer(root, root)  # W^-1/2 on both sides of every lengthscale's correlation
    ratios = PER_OUTPUT_RATIOS
    best: tuple[float, float, np.ndarray, np.ndarray] | None = None
    lengthscales = np.geomspace(
        min_lengthscale, PER_OUTPUT_MAX_LENGTHSCALE, PER_OUTPUT_N_LENGTHSCALES
    )
    for lengthscale in lengthscales:
        lam, u = np.linalg.eigh(np.exp(-0.5 * sq / lengthscale**2) * scale)
        denom = np.clip(lam, 0.0, None)[:, None] + ratios[None, :]  # (n, r)
        s2 = ((u.T @ z) ** 2).T @ (1.0 / denom) / n  # (k, r): each column's best signal variance
        with np.errstate(divide="ignore"):
            loglik = -0.5 * n * np.log(s2) - 0.5 * np.log(denom).sum(axis=0)[None, :]
        loglik[constant] = 0.0
        j = np.argmax(loglik, axis=1)
        total = float(loglik[np.arange(k), j].sum())
        if best is None or total > best[0]:
            best = (total, float(lengthscale), s2[np.arange(k), j], ratios[j])
    assert best is not None
    _, lengthscale, s2, ratio = best
    s2 = np.where(constant, 1.0, s2)
    noise = np.where(constant, 1.0, np.maximum(ratio * s2, _NOISE_FLOOR))
    with torch.no_grad():
        model.covar_module.base_kernel.lengthscale = torch.full((k, 1, 1), lengthscale)
        model.covar_module.outputscale = torch.as_tensor(s2)
        model.likelihood.noise = torch.as_tensor(
            noise[:, None] * (w[None, :] if weights is not None else 1.0)
        )
        model.mean_module.raw_constant.zero_()
        _pin_constant_outputs(model, yt)
    model.eval()
    return model


def _constant_outputs(y: Any) -> Any:
    """Which columns of ``y`` (a tensor, (n, k)) are constant over the episodes, (k,)."""
    return y.std(dim=0) < 1e-8


def _pin_constant_outputs(model: SingleTaskGP, y: Any) -> None:
    """A constant column of ``y`` is known exactly: its output gets no posterior spread."""
    transform = model.outcome_transform
    constant = _constant_outputs(y).reshape(transform.stdvs.shape)
    transform.stdvs[constant] = 0.0
    transform._stdvs_sq[constant] = 0.0


def _per_output_marginals(model: SingleTaskGP, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and variance of each output of :func:`per_output_model` at ``points``, (g, k).

    The outputs share the correlation matrix ``R = U diag(lam) U'``, so
    ``(s2 R + noise I)^-1 = U diag(1 / (s2 lam + noise)) U'`` for every
    output from one eigendecomposition. With per-episode noise ``b w[i]``
    (``weights``, the same for every output) ``R`` becomes ``W^-1/2 R W^-1/2``.
    """
    import torch

    with torch.no_grad(), limited_threads(1):
        x = model.train_inputs[0][0]
        covar = model.covar_module
        s2 = covar.outputscale.reshape(1, -1)
        lengthscale = covar.base_kernel.lengthscale.reshape(-1)[0]
        k = s2.shape[1]
        noise = model.likelihood.noise.reshape(k, -1)  # (k, 1), or (k, n) with weights
        base = noise[:, 0].reshape(1, -1)
        # W^-1/2, the same for every output (all ones without weights)
        root = (noise[0, 0] / noise[0]).sqrt().expand(x.shape[0])
        xs = x / lengthscale
        correlation = torch.exp(-0.5 * torch.cdist(xs, xs).pow(2))
        lam, u = torch.linalg.eigh(correlation * torch.outer(root, root))
        at = torch.as_tensor(points, dtype=torch.float64) / lengthscale
        a = (torch.exp(-0.5 * torch.cdist(at, xs).pow(2)) * root) @ u  # (g, n)
        denom = s2 * lam[:, None] + base  # (n, k)
        zt = u.T @ (model.train_targets.reshape(k, -1).T * root[:, None])  # (n, k)
        mean = s2 * (a @ (zt / denom))
        var = (s2 - s2.pow(2) * (a.pow(2) @ (1.0 / denom))).clamp_min(0.0)
        transform = model.outcome_transform
        means, stdvs = transform.means.reshape(1, -1), transform.stdvs.reshape(1, -1)
        return (mean * stdvs + means).numpy(), (var * stdvs.pow(2)).numpy()


#: The episode noise weights' range: from 1/this to this times their mean.
_WEIGHT_RANGE = 10.0


def _episode_noise_weights(model: SingleTaskGP, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Each episode's relative noise variance, (n,), from the residuals of ``model`` on ``y``.

    An episode's squared residual in each output, in units of that output's
    fitted noise, averaged over the outputs that are not constant, is
    smoothed over the box with the model's own RBF kernel (a kernel-weighted
    mean over the episodes) and scaled to a mean of 1; the weights are kept
    within a factor :data:`_WEIGHT_RANGE` of it, so that no episode is all
    but ignored or all but exact. ``x`` are the episodes' inputs in the
    unit box, (n, d); ``y`` their outcomes, (n, k).
    """
    mean, _ = _per_output_marginals(model, x)
    transform = model.outcome_transform
    stdvs = transform.stdvs.detach().numpy().reshape(-1)
    varying = stdvs > 0
    if not varying.any():
        return np.ones(x.shape[0])
    noise = model.likelihood.noise.detach().numpy().reshape(stdvs.size, -1)[:, 0] * stdvs**2
    residual = ((y - mean)[:, varying] ** 2 / noise[varying]).mean(axis=1)
    lengthscale = float(model.covar_module.base_kernel.lengthscale.detach().reshape(-1)[0])
    d2 = ((x[:, None, :] - x[None, :, :]) ** 2).sum(axis=-1)
    kernel = np.exp(-0.5 * d2 / lengthscale**2)
    smooth = kernel @ residual / kernel.sum(axis=1)
    if not smooth.mean() > 0:
        return np.ones(x.shape[0])
    return np.clip(smooth / smooth.mean(), 1.0 / _WEIGHT_RANGE, _WEIGHT_RANGE)


def _pooled_first_tap(
    curves: ThresholdCurves, thresholds: np.ndarray, taps: np.ndarray, error: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Outcomes whose first-tap decisions are replaced by their mean over all episodes, (n, m).

    The first tap comes before any move, so whether an episode decides there
    and whether that decision is right do not depend on the parameters being
    searched: ``E[T] = P(decide at tap 1) + E[T; later]`` with the first
    term estimated from every episode, not only the nearby ones (the same
    for the error). Each estimate stays unbiased; the first tap's
    Bernoulli noise, which dominates the low thresholds, averages out.
    """
    first = curves.probability[:, :1] >= thresholds[None, :]  # (n, m): decided at tap 1
    later = ~first
    wrong_first = ~curves.correct[:, :1] & first
    return (
        first.mean(axis=0) + later * taps,
        wrong_first.mean(axis=0) + later * error,
    )
