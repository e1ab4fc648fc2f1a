"""Bayesian optimisation on a BoTorch/GPyTorch Gaussian-process response surface (3.7.7).

:class:`BayesOpt` composes three parts, each passed in or named by the
string options the command line and the registry use: a
:class:`~activetouch.search.surrogate.Surrogate` (the BoTorch model and its
fit), an :class:`~activetouch.search.acquisition.Acquisition` (BoTorch's
acquisition function, with a closed form where one exists) and an
:class:`~activetouch.search.acquisition_optimiser.AcquisitionOptimiser`
(DIRECT or ``optimize_acqf``). A posterior evaluator
(:mod:`activetouch.search.gp_posterior`) gives DIRECT and the incumbent
search the posterior as NumPy callables.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import ClassVar

import numpy as np
import torch
from botorch.acquisition.analytic import PosteriorMean
from botorch.acquisition.objective import PosteriorTransform
from botorch.models.model import Model
from numpy.typing import ArrayLike

from activetouch.search.acquisition import (
    ACQUISITIONS,
    UCB,
    Acquisition,
    AcquisitionContext,
    Improvement,
    acquisition_from_name,
)
from activetouch.search.acquisition_optimiser import (
    AcquisitionOptimiser,
    Direct,
    OptimizeAcqf,
    Proposal,
)
from activetouch.search.bounds import Bounds
from activetouch.search.gp_posterior import (
    POLISHED_STARTS,
    BoTorchPosterior,
    ClosedFormPosterior,
    PosteriorEvaluator,
    log_expected_improvement,
)
from activetouch.search.optimiser import Optimiser, RNGLike, check_int, check_positive
from activetouch.search.surrogate import KERNELS, MEANS, GPSurrogate, Surrogate
from activetouch.threads import limited_threads

__all__ = [
    "ACQUISITIONS",
    "EVALUATORS",
    "BayesOpt",
    "GPPosterior",
    "log_expected_improvement",
    "stratified_design",
]

#: Posterior evaluators: the closed form where the model has one (``"auto"``), or always BoTorch's.
EVALUATORS = ("auto", "closed-form", "botorch")
#: The closed-form posterior under its earlier name.
GPPosterior = ClosedFormPosterior


def stratified_design(n: int, dim: int, rng: np.random.Generator) -> np.ndarray:
    """Stratified uniform sample of ``n`` points in the unit cube, shape (n, dim), random order.

    If ``n = m^dim`` the cube is cut into an ``m x ... x m`` grid and each
    cell gets one uniform point (36 points in 2-D: a 6 x 6 grid, as the
    dissertation bootstrapped its response surfaces). Otherwise each axis is
    cut into ``n`` strata and each stratum of each axis holds one point
    (Latin-hypercube sampling).

    Examples
    --------
    >>> u = stratified_design(36, 2, np.random.default_rng(0))
    >>> cells = np.floor(u * 6).astype(int)
    >>> len({tuple(c) for c in cells})
    36
    >>> v = stratified_design(5, 3, np.random.default_rng(0))
    >>> sorted(np.floor(v[:, 2] * 5).astype(int).tolist())
    [0, 1, 2, 3, 4]
    """
    if n < 1 or dim < 1:
        raise ValueError(f"a design needs n >= 1 points in dim >= 1 dimensions, got {n}, {dim}")
    m = round(n ** (1.0 / dim))
    if m**dim == n and m > 1:
        cells = np.array(np.unravel_index(rng.permutation(n), (m,) * dim)).T
        return (cells + rng.random((n, dim))) / m
    strata = np.array([rng.permutation(n) for _ in range(dim)]).T
    return (strata + rng.random((n, dim))) / n


@contextlib.contextmanager
def _torch_context(threads: int | None, seed: int) -> Iterator[None]:
    """Seeded torch randomness and thread limits (torch and BLAS), all restored afterwards."""
    with torch.random.fork_rng(devices=[]):
        # the CPU generator only (what fork_rng restores): torch.manual_seed would also queue
        # the seeding of CUDA, XPU and MTIA, recording a stack trace for each, every step
        torch.default_generator.manual_seed(seed)
        with limited_threads(threads) if threads is not None else contextlib.nullcontext():
            yield


class FittedSurrogate:
    """One step's fitted model, its posterior evaluator and (once found) its incumbent."""

    def __init__(self, model: Model, posterior: PosteriorEvaluator) -> None:
        self.model = model
        self.posterior = posterior
        self.incumbent: tuple[np.ndarray, float] | None = None


class BayesOpt(Optimiser):
    """Bayesian optimisation with a GP response surface (Table 3.7), maximising.

    Until ``n_init`` returns have been told, :meth:`ask` proposes the points
    of a stratified uniform design (:func:`stratified_design`) in turn. After
    that, each trial fits a BoTorch ``SingleTaskGP`` to all the data (inputs
    scaled to the unit cube,
    returns standardised, a learned Gaussian noise level, kernel
    hyperparameters refitted by maximising the marginal likelihood with
    ``fit_gpytorch_mll``) and proposes the maximiser of an acquisition
    function:

    - ``"pi"``: log probability of improvement, ``log Phi((mu - f* - xi) / s)``;
    - ``"ei"``: log expected improvement over ``f* + xi``;
    - ``"ucb"``: ``mu + kappa s``;
    - ``"gp-ucb"``: ``mu + sqrt(nu tau_t) s`` with
      ``tau_t = 2 log(t^(d/2 + 2) pi^2 / (3 delta))`` (Srinivas et al. 2010, section
      3.7.7), ``t`` = the number of evaluations including this one.

    For noisy returns the incumbent ``f*`` is the maximum of the posterior
    mean over the domain (section 3.7.7), not the best sample, and ``xi`` is
    in units of the standard deviation of the returns seen so far (Lizotte's
    ``xi = 0.01`` "scaled by the signal variance"). :meth:`recommend` is the
    argmax of the posterior mean (the best return seen so far while the
    initial design is still running).

    The acquisition is maximised either with DIRECT (``optimiser="direct"``,
    ``scipy.optimize.direct`` on the closed-form posterior of
    :class:`~activetouch.search.gp_posterior.ClosedFormPosterior`, then
    polished with L-BFGS-B; the closed forms of the acquisitions match
    BoTorch's ``LogProbabilityOfImprovement``, ``LogExpectedImprovement``
    and ``UpperConfidenceBound``), or with BoTorch's ``optimize_acqf`` on
    those acquisition objects (``optimiser="botorch"``, ``beta = kappa^2``).

    These string options name parts, which can be passed in instead: a
    ``surrogate`` (:class:`~activetouch.search.surrogate.Surrogate`; the
    default is :class:`~activetouch.search.surrogate.GPSurrogate` with
    ``kernel``, ``mean``, ``min_noise``, ``mll_ftol``), an ``acquisition``
    (:class:`~activetouch.search.acquisition.Acquisition`, for instance any
    BoTorch acquisition through
    :class:`~activetouch.search.acquisition.BoTorchAcquisition`) and an
    ``optimiser``
    (:class:`~activetouch.search.acquisition_optimiser.AcquisitionOptimiser`:
    :class:`~activetouch.search.acquisition_optimiser.Direct` or
    :class:`~activetouch.search.acquisition_optimiser.OptimizeAcqf`). A
    surrogate with several outputs (``n_outputs``) models several outcomes
    per trial (``tell(..., outcomes=...)``) and a BoTorch posterior transform
    (``objective``, e.g. ``ScalarizedPosteriorTransform``) makes them the
    return the acquisitions and the recommendation maximise.

    Parameters
    ----------
    bounds : Bounds
        The search box (any dimension).
    acquisition : {"ei", "pi", "ucb", "gp-ucb"} or Acquisition
        Acquisition function (a name builds it with ``xi``, ``kappa``, ``delta``, ``nu``).
    xi : float
        Exploration margin of PI and EI (>= 0), in standard deviations of the returns.
    kappa : float
        UCB exploration weight (> 0).
    delta, nu : float
        GP-UCB confidence ``delta`` in (0, 1) and scale ``nu`` (> 0).
    n_init : int
        Size of the initial design (>= 2; 36 = a 6 x 6 grid in 2-D).
    init : {"stratified", "uniform"}
        Initial design: stratified (grid or Latin hypercube) or plain uniform.
    optimiser : {"direct", "botorch"} or AcquisitionOptimiser
        How the acquisition (and the posterior mean) is maximised (a name
        builds it with ``maxfun``, ``mean_starts``, ``polish`` or
        ``num_restarts``, ``raw_samples``).
    kernel : {"se", "matern52", "nn"}
        Squared-exponential (RBF) or Matern-5/2 ARD kernel, with BoTorch's
        dimension-scaled lengthscale prior, or the dissertation's other
        choice, the neural-network covariance
        (:class:`~activetouch.search.neural_network_kernel.NeuralNetworkKernel`,
        ``d + 1`` lengthscales with a LogNormal(-1, 1.5) prior). The signal
        variance is 1 in standardised units.
    mean : {"zero", "constant"}
        GP prior mean: zero (the dissertation's choice; the mean of the returns
        after standardisation) or a learned constant.
    maxfun : int, optional
        DIRECT's evaluation budget per maximisation (default ``500 d``).
    num_restarts, raw_samples : int
        ``optimize_acqf`` settings for ``optimiser="botorch"``.
    min_noise : float
        Floor on the learned noise variance, in standardised units. BoTorch's
        default floor, 1e-4, is a noise sd of 1% of the spread of the
        returns, which limits the precision on noise-free objectives with a
        large range (Branin-Hoo); 1e-6 lifts that limit. The noise prior is
        BoTorch's LogNormal(-4, 1).
    mll_ftol : float
        Relative tolerance (L-BFGS-B's ``ftol``) of the marginal-likelihood
        fit, which starts from the previous trial's hyperparameters. SciPy's
        default, 2.2e-9, spends half of the fits' evaluations on the fourth
        significant digit of the hyperparameters; 1e-6 halves the time of a
        500-trial run's fits and moves no lengthscale by more than 0.3%
        (except along directions where the likelihood is flat).
    torch_threads : int or None
        Torch and BLAS threads while fitting and optimising (restored
        afterwards, see :func:`~activetouch.threads.limited_threads`); 1 is
        fastest for GPs of a few hundred points, and makes the proposals
        independent of the environment's thread settings. ``None`` leaves
        the threads as they are.
    refit_growth : float
        With the default surrogate: refit the hyperparameters only once the
        data have grown by this fraction since the last fit (0: every trial;
        see :class:`~activetouch.search.surrogate.GPSurrogate`).
    polish, mean_starts : bool, int
        With ``optimiser="direct"``: polish DIRECT's point by L-BFGS-B, and
        how many data points start the posterior-mean search (5).
    batched : bool
        With ``optimiser="direct"``: evaluate each DIRECT iteration's points
        in one call (:func:`~activetouch.search.batched_direct.batched_direct`)
        instead of SciPy's DIRECT, one call per point (other candidates).
    surrogate : Surrogate, optional
        The model and its fit, instead of the default ``GPSurrogate``.
    objective : botorch PosteriorTransform, optional
        The return as a function of the outputs (required for ``n_outputs > 1``).
    n_outputs : int
        Outcomes per trial that the surrogate models (1: the return itself).
    evaluator : {"auto", "closed-form", "botorch"}
        How DIRECT and the posterior-mean search evaluate the posterior:
        the closed form where the model has one (``"auto"``), or always the
        BoTorch model and acquisition objects.
    rng : Generator, int, SeedSequence or None
        Source of randomness (the design, and the seeds of torch's generator).

    Examples
    --------
    >>> bo = BayesOpt(Bounds([-2.0, -2.0], [2.0, 2.0]), acquisition="ei", n_init=9, rng=0)
    >>> for _ in range(25):
    ...     x = bo.ask()
    ...     bo.tell(x, 4.0 - np.sum((x - 0.5) ** 2, axis=1))
    >>> bool(np.linalg.norm(bo.recommend() - 0.5) < 0.1)
    True
    """

    requires_ask: ClassVar[bool] = False
    _state_attrs: ClassVar[tuple[str, ...]] = (
        "X",
        "y",
        "design",
        "_seed",
        "_hyper",
        "_hyper_n",
        "outcomes",
    )

    def __init__(
        self,
        bounds: Bounds,
        acquisition: str | Acquisition = "ei",
        xi: float = 0.01,
        kappa: float = 2.0,
        delta: float = 0.1,
        nu: float = 1.0,
        n_init: int = 36,
        init: str = "stratified",
        optimiser: str | AcquisitionOptimiser = "direct",
        kernel: str = "se",
        mean: str = "zero",
        maxfun: int | None = None,
        num_restarts: int = 4,
        raw_samples: int = 128,
        torch_threads: int | None = 1,
        min_noise: float = 1e-6,
        mll_ftol: float = 1e-6,
        refit_growth: float = 0.0,
        polish: bool = True,
        mean_starts: int = POLISHED_STARTS,
        batched: bool = False,
        surrogate: Surrogate | None = None,
        objective: PosteriorTransform | None = None,
        n_outputs: int = 1,
        evaluator: str = "auto",
        rng: RNGLike = None,
    ) -> None:
        super().__init__(bounds, rng)
        if isinstance(acquisition, str):
            _choose(acquisition, ACQUISITIONS, "acquisition")
        elif not isinstance(acquisition, Acquisition):
            raise TypeError(f"acquisition must be a name or an Acquisition, got {acquisition!r}")
        _choose(init, ("stratified", "uniform"), "init")
        if isinstance(optimiser, str):
            _choose(optimiser, ("direct", "botorch"), "optimiser")
        elif not isinstance(optimiser, AcquisitionOptimiser):
            raise TypeError(
                f"optimiser must be a name or an AcquisitionOptimiser, got {optimiser!r}"
            )
        _choose(kernel, KERNELS, "kernel")
        _choose(mean, MEANS, "mean")
        _choose(evaluator, EVALUATORS, "evaluator")
        xi = float(xi)
        if not (np.isfinite(xi) and xi >= 0):
            raise ValueError(f"xi must be a non-negative number, got {xi}")
        delta = float(delta)
        if not 0.0 < delta < 1.0:
            raise ValueError(f"delta must be in (0, 1), got {delta}")
        n_init = check_int(n_init, "n_init", 2)
        num_restarts = check_int(num_restarts, "num_restarts", 1)
        raw_samples = check_int(raw_samples, "raw_samples", 1)
        maxfun = check_int(500 * self.dim if maxfun is None else maxfun, "maxfun", 10)
        if torch_threads is not None:
            torch_threads = check_int(torch_threads, "torch_threads", 1)
        self.n_outputs = check_int(n_outputs, "n_outputs", 1)
        if self.n_outputs > 1 and objective is None:
            raise ValueError(
                f"n_outputs={self.n_outputs} needs an objective (a BoTorch PosteriorTransform, "
                "e.g. ScalarizedPosteriorTransform) that makes the outputs one return"
            )
        if objective is not None and not isinstance(objective, PosteriorTransform):
            raise TypeError(f"objective must be a BoTorch PosteriorTransform, got {objective!r}")
        self.xi = xi
        self.kappa = check_positive(kappa, "kappa")
        self.delta = delta
        self.nu = check_positive(nu, "nu")
        self.n_init = n_init
        self.init = init
        self.kernel = kernel
        self.mean = mean
        self.maxfun = maxfun
        self.num_restarts = num_restarts
        self.raw_samples = raw_samples
        self.torch_threads = torch_threads
        self.min_noise = check_positive(min_noise, "min_noise")
        self.mll_ftol = check_positive(mll_ftol, "mll_ftol")
        self.objective = objective
        self.evaluator = evaluator
        self.acquisition = acquisition if isinstance(acquisition, str) else "custom"
        self.acquisition_part: Acquisition = (
            acquisition_from_name(acquisition, xi=xi, kappa=self.kappa, delta=delta, nu=self.nu)
            if isinstance(acquisition, str)
            else acquisition
        )
        self.optimiser = optimiser if isinstance(optimiser, str) else "custom"
        self.acquisition_optimiser: AcquisitionOptimiser = (
            (
                Direct(maxfun, mean_starts=mean_starts, polish=polish, batched=batched)
                if optimiser == "direct"
                else OptimizeAcqf(num_restarts, raw_samples)
            )
            if isinstance(optimiser, str)
            else optimiser
        )
        self.surrogate: Surrogate = (
            GPSurrogate(
                kernel,
                mean,
                min_noise=self.min_noise,
                mll_ftol=self.mll_ftol,
                refit_growth=refit_growth,
            )
            if surrogate is None
            else surrogate
        )
        self.options.update(
            acquisition=acquisition
            if isinstance(acquisition, str)
            else self.acquisition_part.options,
            xi=xi,
            kappa=self.kappa,
            delta=delta,
            nu=self.nu,
            n_init=self.n_init,
            init=init,
            optimiser=optimiser
            if isinstance(optimiser, str)
            else self.acquisition_optimiser.options,
            kernel=kernel,
            mean=mean,
            maxfun=self.maxfun,
            num_restarts=self.num_restarts,
            raw_samples=self.raw_samples,
            min_noise=self.min_noise,
            mll_ftol=self.mll_ftol,
        )
        # the parts beyond the string options are recorded only when used, so that the
        # configuration (and the trial logs written with it) of a plain BayesOpt stays as it was
        lighter = {"refit_growth": float(refit_growth), "polish": bool(polish)}
        lighter["mean_starts"] = check_int(mean_starts, "mean_starts", 1)
        lighter["batched"] = bool(batched)
        defaults = {
            "refit_growth": 0.0,
            "polish": True,
            "mean_starts": POLISHED_STARTS,
            "batched": False,
        }
        self.options.update({k: v for k, v in lighter.items() if v != defaults[k]})
        if surrogate is not None:
            self.options["surrogate"] = surrogate.options
        if objective is not None:
            self.options.update(objective=repr(objective), n_outputs=self.n_outputs)
        if evaluator != "auto":
            self.options["evaluator"] = evaluator
        unit = (
            stratified_design(self.n_init, self.dim, self.rng)
            if init == "stratified"
            else self.rng.random((self.n_init, self.dim))
        )
        self.design = bounds.from_unit(unit)
        self.X = np.empty((0, self.dim))
        self.y = np.empty(0)
        self.outcomes: np.ndarray | None = (
            np.empty((0, self.n_outputs)) if self.n_outputs > 1 else None
        )
        self._seed = int(self.rng.integers(2**62))
        # the last fit's hyperparameters (lengthscales, noise, mean): the next fit starts
        # there, so a step's marginal-likelihood fit takes a few L-BFGS iterations, not dozens
        self._hyper: list[float] | None = None
        # how many observations _hyper was fitted to: a resumed run that refitted the same
        # data from its own optimum would move it (the fit's tolerance is loose) and diverge
        self._hyper_n = 0
        self._surrogate: FittedSurrogate | None = None
        # the closed-form GP of the first _hyper_n points, which later steps extend
        self._base: tuple[tuple[int, tuple[float, ...]], ClosedFormPosterior] | None = None

    @property
    def n_observations(self) -> int:
        """Number of (theta, return) pairs told so far."""
        return int(self.y.size)

    @property
    def hyperparameters(self) -> list[float] | None:
        """The last fit's hyperparameters, as the surrogate lists them (None before a fit)."""
        return None if self._hyper is None else list(self._hyper)

    def beta(self) -> float:
        """The ``beta = kappa^2`` of BoTorch's UCB for the next proposal (GP-UCB schedule)."""
        acq = self.acquisition_part
        if isinstance(acq, UCB):
            return acq.beta(self.n_observations, self.dim)
        return self.kappa**2

    def tell(
        self, thetas: ArrayLike, returns: ArrayLike, outcomes: ArrayLike | None = None
    ) -> None:
        """Report returns (n,) and, for a multi-output surrogate, the outcomes (n, m) behind them.

        The return is what :meth:`recommend` maximises before the model
        exists; the surrogate is fitted to the outcomes, and the
        ``objective`` maps its outputs to the return.
        """
        if self.n_outputs > 1:
            if outcomes is None:
                raise ValueError(f"this BayesOpt models {self.n_outputs} outcomes: pass outcomes=")
            out = np.asarray(outcomes, dtype=float)
            n = np.asarray(thetas).shape[0] if np.ndim(thetas) == 2 else -1
            if out.shape != (n, self.n_outputs) or not np.all(np.isfinite(out)):
                raise ValueError(
                    f"outcomes must be finite with shape ({n}, {self.n_outputs}), got {out.shape}"
                )
            super().tell(thetas, returns)
            assert self.outcomes is not None
            self.outcomes = np.vstack([self.outcomes, out])
            return
        if outcomes is not None:
            raise ValueError("outcomes are for a multi-output surrogate (n_outputs > 1)")
        super().tell(thetas, returns)

    def _ask(self) -> np.ndarray:
        if self.n_observations < self.n_init:
            # Indexed by the data, so asking again before telling repeats the point.
            return self.design[self.n_observations][None, :]
        surrogate = self._fit()
        acquisition = self.acquisition_part.for_step(self.n_observations, self.n_init)
        if acquisition.exploit:
            return self.bounds.from_unit(self._incumbent(surrogate)[0])[None, :]
        with self._torch():
            u = self.acquisition_optimiser.maximise(self._proposal(surrogate, acquisition))
        return self.bounds.from_unit(u)[None, :]

    def _tell(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        self.X = np.vstack([self.X, thetas])
        self.y = np.concatenate([self.y, returns])
        self._surrogate = None

    def _restored(self) -> None:
        self._surrogate = None
        self._base = None

    def recommend(self) -> np.ndarray:
        if self.n_observations == 0:
            return self.bounds.centre
        if self.n_observations < max(self.n_init, 2):
            return self.X[int(np.argmax(self.y))].copy()
        u, _ = self._incumbent(self._fit())
        return self.bounds.from_unit(u)

    def posterior(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and standard deviation of the return at points (m, d)."""
        if self.n_observations < 2:
            raise ValueError("the response surface needs at least 2 observations")
        u = self.bounds.to_unit(np.atleast_2d(np.asarray(thetas, dtype=float)))
        return self._fit().posterior(u)

    def _torch(self) -> contextlib.AbstractContextManager[None]:
        key = np.random.SeedSequence(self._seed, spawn_key=(self.n_observations,))
        return _torch_context(self.torch_threads, int(key.generate_state(1)[0]))

    def _fit(self) -> FittedSurrogate:
        if self._surrogate is not None:
            return self._surrogate
        train_x = torch.tensor(self.bounds.to_unit(self.X), dtype=torch.float64)
        y = self.y[:, None] if self.outcomes is None else self.outcomes
        train_y = torch.tensor(y, dtype=torch.float64)
        n = self.n_observations
        refit = self._hyper is None or self.surrogate.needs_fit(n, self._hyper_n)
        with self._torch():
            model = self.surrogate.fit(train_x, train_y, self._hyper, refit)
        self._hyper = self.surrogate.hyperparameters(model)
        if refit:
            self._hyper_n = n
        self._surrogate = FittedSurrogate(model, self._evaluator(model, train_x, train_y))
        return self._surrogate

    def _evaluator(
        self, model: Model, train_x: torch.Tensor, train_y: torch.Tensor
    ) -> PosteriorEvaluator:
        closed = self.objective is None and ClosedFormPosterior.supports(model)
        if self.evaluator == "closed-form" and not closed:
            raise ValueError(
                f"evaluator='closed-form' has no closed form for {type(model).__name__} "
                f"({type(getattr(model, 'covar_module', None)).__name__}, "
                f"{model.num_outputs} output(s)); use evaluator='auto' or 'botorch'"
            )
        if not closed or self.evaluator == "botorch":
            return BoTorchPosterior(model, self.objective, y_std=float(np.std(self.y, ddof=1)))
        if self._hyper_n >= self.n_observations:
            return ClosedFormPosterior(model)
        # hyperparameters not refitted since _hyper_n points: extend that GP's factor by the
        # newer points instead of factorising again. The base is rebuilt the same way after a
        # resume, so a resumed run computes what an uninterrupted one does.
        key = (self._hyper_n, tuple(self._hyper or ()))
        if self._base is None or self._base[0] != key:
            with self._torch():
                head = self.surrogate.fit(
                    train_x[: self._hyper_n], train_y[: self._hyper_n], self._hyper, False
                )
            self._base = (key, ClosedFormPosterior(head))
        return ClosedFormPosterior(model, base=self._base[1])

    def _incumbent(self, s: FittedSurrogate) -> tuple[np.ndarray, float]:
        """Argmax of the posterior mean over the domain (unit cube), and its value.

        This is the incumbent of PI and EI and the recommendation, computed
        after every trial, so it must be cheap: see
        :meth:`AcquisitionOptimiser.maximise_mean
        <activetouch.search.acquisition_optimiser.AcquisitionOptimiser.maximise_mean>`.
        """
        if s.incumbent is None:
            s.incumbent = self.acquisition_optimiser.maximise_mean(
                s.posterior,
                lambda: PosteriorMean(s.model, posterior_transform=self.objective),
                self._torch,
            )
        return s.incumbent

    def _context(self, s: FittedSurrogate) -> AcquisitionContext:
        return AcquisitionContext(
            n_observations=self.n_observations,
            dim=self.dim,
            incumbent=lambda: self._incumbent(s)[1],
            y_std=s.posterior.y_std,
            posterior_transform=self.objective,
        )

    def _proposal(self, s: FittedSurrogate, acquisition: Acquisition) -> Proposal:
        context = self._context(s)
        closed = (
            acquisition.closed_form(s.posterior, context)
            if isinstance(s.posterior, ClosedFormPosterior)
            else None
        )
        return Proposal(lambda: acquisition.build(s.model, context), closed, self.dim)

    def acquisition_function(self, thetas: np.ndarray) -> np.ndarray:
        """The acquisition function of the next proposal at points (m, d).

        Log PI or log EI (natural log), or UCB in return units: the values
        the acquisition optimiser maximises (the closed form where there is
        one, equal to BoTorch's acquisition objects').
        """
        if self.n_observations < 2:
            raise ValueError("the response surface needs at least 2 observations")
        u = self.bounds.to_unit(np.atleast_2d(np.asarray(thetas, dtype=float)))
        s = self._fit()
        acquisition = self.acquisition_part.for_step(self.n_observations, self.n_init)
        return self._proposal(s, acquisition).values(u)

    def _best_f(self, s: FittedSurrogate) -> float:
        """The improvement threshold of PI and EI: the incumbent plus ``xi`` sd of the returns."""
        acq = self.acquisition_part
        if isinstance(acq, Improvement):
            return acq.best_f(self._context(s))
        return self._incumbent(s)[1] + self.xi * s.posterior.y_std


def _choose(value: str, choices: tuple[str, ...], name: str) -> None:
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}; got {value!r}")
