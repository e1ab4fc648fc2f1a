"""Bayesian optimisation on a BoTorch/GPyTorch Gaussian-process response surface (3.7.7)."""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Callable, Iterator
from typing import Any, ClassVar

import numpy as np
import torch
from botorch.acquisition.analytic import (
    LogExpectedImprovement,
    LogProbabilityOfImprovement,
    PosteriorMean,
    UpperConfidenceBound,
)
from botorch.exceptions.warnings import OptimizationWarning
from botorch.fit import fit_gpytorch_mll
from botorch.models import SingleTaskGP
from botorch.models.transforms.outcome import Standardize
from botorch.models.utils.gpytorch_modules import get_covar_module_with_dim_scaled_prior
from botorch.optim import optimize_acqf
from gpytorch.constraints import GreaterThan
from gpytorch.kernels import Kernel
from gpytorch.likelihoods import GaussianLikelihood
from gpytorch.means import ConstantMean, ZeroMean
from gpytorch.mlls import ExactMarginalLogLikelihood
from gpytorch.priors import LogNormalPrior
from scipy.linalg import solve_triangular
from scipy.optimize import direct, minimize
from scipy.special import erfcx, log_ndtr, ndtr

from activetouch.search.bounds import Bounds
from activetouch.search.neural_network_kernel import NeuralNetworkKernel, neural_network_features
from activetouch.search.optimiser import Optimiser, RNGLike, check_int, check_positive
from activetouch.threads import limited_threads

ACQUISITIONS = ("ucb", "ei", "pi", "gp-ucb")
_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
_HALF_LOG_PI_2 = 0.5 * math.log(math.pi / 2.0)
# BoTorch's floor on the posterior variance in its analytic acquisitions.
_MIN_VAR = 1e-12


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


def log_expected_improvement(z: np.ndarray) -> np.ndarray:
    """``log(phi(z) + z Phi(z))``, accurate for very negative ``z`` (as BoTorch's LogEI).

    Examples
    --------
    >>> log_expected_improvement(np.array([0.0, -40.0])).round(4).tolist()
    [-0.9189, -808.2986]
    """
    z = np.asarray(z, dtype=float)
    upper = np.maximum(z, -1.0)
    log_upper = np.log(np.exp(-0.5 * upper**2 - _HALF_LOG_2PI) + upper * ndtr(upper))
    lower = np.minimum(z, -1.0)
    w = np.log(np.abs(lower) * erfcx(-lower / math.sqrt(2.0))) + _HALF_LOG_PI_2
    log1mexp = np.where(w > -math.log(2.0), np.log(-np.expm1(w)), np.log1p(-np.exp(w)))
    log_lower = -0.5 * lower**2 - _HALF_LOG_2PI + log1mexp
    return np.where(z > -1.0, log_upper, log_lower)


class GPPosterior:
    """The fitted GP's posterior in closed form (NumPy), for cheap pointwise evaluation.

    Built from a fitted BoTorch ``SingleTaskGP`` (unit-cube inputs,
    ``Standardize`` outcome transform, RBF, Matern-5/2 or
    :class:`~activetouch.search.neural_network_kernel.NeuralNetworkKernel`
    without an output scale, zero or constant mean), it reproduces the model's latent
    posterior mean and standard deviation in the original units of the
    returns, so DIRECT can evaluate the acquisition thousands of times per
    step without the overhead of a torch call each time.
    """

    def __init__(self, model: SingleTaskGP, kernel: str) -> None:
        with torch.no_grad():
            x = model.train_inputs[0].detach().numpy().astype(float)
            targets = model.train_targets.detach().numpy().astype(float)
            ls = model.covar_module.lengthscale.detach().numpy().reshape(-1).astype(float)
            noise = float(model.likelihood.noise.detach().reshape(-1)[0])
            mean = model.mean_module
            self.constant = (
                float(mean.constant.detach().reshape(-1)[0])
                if isinstance(mean, ConstantMean)
                else 0.0
            )
            tf = model.outcome_transform
            self.y_mean = float(tf.means.reshape(-1)[0])
            self.y_std = float(tf.stdvs.reshape(-1)[0])
        self.kernel = kernel
        if kernel == "nn":
            self._ls = ls
            self._a = neural_network_features(x, ls)
            self._n = 1.0 + np.einsum("nd,nd->n", self._a, self._a)
            _, _, dot, q = self._nn_terms(x)
            k = np.arcsin(dot / q)
        else:
            self._xs = x / ls
            self._inv_ls = 1.0 / ls
            diff = self._xs[:, None, :] - self._xs[None, :, :]
            k = self._kernel(np.sum(diff * diff, axis=-1))[0]
        k[np.diag_indices_from(k)] += noise
        chol = _cholesky_with_jitter(k)
        linv = solve_triangular(chol, np.eye(len(k)), lower=True)
        self._linv_t = np.ascontiguousarray(linv.T)
        self._alpha = self._linv_t @ (linv @ (targets - self.constant))
        self.train_x = x

    def _kernel(self, r2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The kernel ``k`` of squared scaled distances ``r2``, and its slope ``s``.

        ``d k(x, u) / d u = s (x - u) / ls^2``; for Matern-5/2
        ``s = (5/3)(1 + r) e^-r``, finite at ``r = 0``.
        """
        if self.kernel == "se":
            k = np.exp(-0.5 * r2)
            return k, k
        r = np.sqrt(5.0 * r2)
        e = np.exp(-r)
        return (1.0 + r + r * r / 3.0) * e, (5.0 / 3.0) * (1.0 + r) * e

    def _cross(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray | float]:
        """The kernel between points ``u`` (m, d) and the training inputs (m, n), and k(u, u)."""
        if self.kernel == "nn":
            _, n_u, dot, q = self._nn_terms(u)
            return np.arcsin(dot / q), np.arcsin(1.0 - 1.0 / n_u)
        diff = self._xs[None, :, :] - (u * self._inv_ls)[:, None, :]
        return self._kernel(np.einsum("mnd,mnd->mn", diff, diff))[0], 1.0

    def mean(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean at unit-cube points ``u`` (m, d) and its gradient (m, d), in return units.

        The mean alone costs O(n) per point (the sd costs O(n^2)), and its
        gradient is analytic, so maximising it (the incumbent) is cheap.
        """
        if self.kernel == "nn":
            return self._nn_mean(u)
        diff = self._xs[None, :, :] - (u * self._inv_ls)[:, None, :]
        k, slope = self._kernel(np.sum(diff * diff, axis=-1))
        mean = self.y_mean + self.y_std * (self.constant + k @ self._alpha)
        grad = self.y_std * np.einsum("mn,mnd->md", slope * self._alpha, diff) * self._inv_ls
        return mean, grad

    def _nn_terms(self, u: np.ndarray) -> tuple[np.ndarray, ...]:
        """The terms of the NN kernel between points ``u`` (m, d) and the training inputs.

        Features ``a(u)`` (m, d + 1), ``n(u) = 1 + |a(u)|^2`` (m,), and the
        (m, n) dot products ``s = a(u) . a_i`` and norms ``q = sqrt(n(u) n_i)``:
        ``k = asin(s / q)``.
        """
        a = neural_network_features(u, self._ls)
        n_u = 1.0 + np.einsum("md,md->m", a, a)
        return a, n_u, a @ self._a.T, np.sqrt(np.outer(n_u, self._n))

    def _nn_mean(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # k = asin(z), z = s / q, s = a(u).a_i, q = sqrt(n(u) n_i), n(u) = 1 + |a(u)|^2;
        # dz/du_j = (2 / ell_j) (a_ij - z a(u)_j sqrt(n_i / n(u))) / sqrt(n(u) n_i)
        a, n_u, s, q = self._nn_terms(u)
        z = s / q
        mean = self.y_mean + self.y_std * (self.constant + np.arcsin(z) @ self._alpha)
        w = self._alpha / (q * np.sqrt(1.0 - z * z))
        inner = w @ self._a[:, 1:] - (np.sum(w * s, axis=1) / n_u)[:, None] * a[:, 1:]
        return mean, self.y_std * inner * (2.0 / self._ls[1:])

    def __call__(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and sd at unit-cube points ``u`` (m, d), in return units."""
        # DIRECT calls this a thousand times per step with one point: few numpy calls each
        ks, prior = self._cross(u)
        mean = self.constant + ks @ self._alpha
        v = ks @ self._linv_t
        var = np.maximum(prior - np.einsum("mn,mn->m", v, v), 0.0) * self.y_std**2
        return self.y_mean + self.y_std * mean, np.sqrt(np.maximum(var, _MIN_VAR))


def _hyperparameters(model: SingleTaskGP) -> list[float]:
    """Lengthscales, noise variance and (for a constant mean) the constant of a fitted GP."""
    with torch.no_grad():
        values = model.covar_module.lengthscale.reshape(-1).tolist()
        values.append(float(model.likelihood.noise.reshape(-1)[0]))
        if isinstance(model.mean_module, ConstantMean):
            values.append(float(model.mean_module.constant.reshape(-1)[0]))
    return values


def _set_hyperparameters(model: SingleTaskGP, values: list[float], start: bool) -> None:
    """Set a previous fit's hyperparameters: exactly, or (``start``) as a fit's starting point.

    A starting point keeps the noise off its lower bound, where L-BFGS-B can stall.
    """
    dim = model.covar_module.lengthscale.numel()
    with torch.no_grad():
        model.covar_module.lengthscale = torch.tensor(values[:dim], dtype=torch.float64)
        noise = values[dim]
        if start:
            lower = model.likelihood.noise_covar.raw_noise_constraint.lower_bound.item()
            noise = max(noise, 2.0 * lower)
        model.likelihood.noise = torch.tensor([noise], dtype=torch.float64)
        if isinstance(model.mean_module, ConstantMean) and len(values) > dim + 1:
            model.mean_module.constant.fill_(values[dim + 1])


_POLISHED_STARTS = 5


def _polish_mean(posterior: GPPosterior, start: np.ndarray) -> tuple[np.ndarray, float]:
    """Local maximum of the posterior mean from ``start`` (unit cube), by L-BFGS-B."""

    def neg(v: np.ndarray) -> tuple[float, np.ndarray]:
        mean, grad = posterior.mean(v[None, :])
        return -float(mean[0]), -grad[0]

    box = [(0.0, 1.0)] * start.size
    res = minimize(neg, start, jac=True, method="L-BFGS-B", bounds=box)
    x = np.clip(res.x, 0.0, 1.0)
    return x, float(posterior.mean(x[None, :])[0][0])


def _cholesky_with_jitter(k: np.ndarray) -> np.ndarray:
    jitter = 0.0
    for _ in range(6):
        try:
            return np.linalg.cholesky(k + jitter * np.eye(len(k)))
        except np.linalg.LinAlgError:
            jitter = 1e-8 if jitter == 0.0 else jitter * 10.0
    raise np.linalg.LinAlgError("GP covariance matrix is not positive definite")


@contextlib.contextmanager
def _torch_context(threads: int | None, seed: int) -> Iterator[None]:
    """Seeded torch randomness and thread limits (torch and BLAS), all restored afterwards."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        with limited_threads(threads) if threads is not None else contextlib.nullcontext():
            yield


class _Surrogate:
    """A GP fitted to the data of one step, with its incumbent (posterior-mean argmax)."""

    def __init__(self, model: SingleTaskGP, kernel: str) -> None:
        self.model = model
        self.posterior = GPPosterior(model, kernel)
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
    :class:`GPPosterior`, then polished with L-BFGS-B; the closed forms of the
    acquisitions match BoTorch's ``LogProbabilityOfImprovement``,
    ``LogExpectedImprovement`` and ``UpperConfidenceBound``), or with
    BoTorch's ``optimize_acqf`` on those acquisition objects
    (``optimiser="botorch"``, ``beta = kappa^2``).

    Parameters
    ----------
    bounds : Bounds
        The search box (any dimension).
    acquisition : {"ei", "pi", "ucb", "gp-ucb"}
        Acquisition function.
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
    optimiser : {"direct", "botorch"}
        How the acquisition (and the posterior mean) is maximised.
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
    _state_attrs: ClassVar[tuple[str, ...]] = ("X", "y", "design", "_seed", "_hyper", "_hyper_n")

    def __init__(
        self,
        bounds: Bounds,
        acquisition: str = "ei",
        xi: float = 0.01,
        kappa: float = 2.0,
        delta: float = 0.1,
        nu: float = 1.0,
        n_init: int = 36,
        init: str = "stratified",
        optimiser: str = "direct",
        kernel: str = "se",
        mean: str = "zero",
        maxfun: int | None = None,
        num_restarts: int = 4,
        raw_samples: int = 128,
        torch_threads: int | None = 1,
        min_noise: float = 1e-6,
        mll_ftol: float = 1e-6,
        rng: RNGLike = None,
    ) -> None:
        super().__init__(bounds, rng)
        _choose(acquisition, ACQUISITIONS, "acquisition")
        _choose(init, ("stratified", "uniform"), "init")
        _choose(optimiser, ("direct", "botorch"), "optimiser")
        _choose(kernel, ("se", "matern52", "nn"), "kernel")
        _choose(mean, ("zero", "constant"), "mean")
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
        self.acquisition = acquisition
        self.xi = xi
        self.kappa = check_positive(kappa, "kappa")
        self.delta = delta
        self.nu = check_positive(nu, "nu")
        self.n_init = n_init
        self.init = init
        self.optimiser = optimiser
        self.kernel = kernel
        self.mean = mean
        self.maxfun = maxfun
        self.num_restarts = num_restarts
        self.raw_samples = raw_samples
        self.torch_threads = torch_threads
        self.min_noise = check_positive(min_noise, "min_noise")
        self.mll_ftol = check_positive(mll_ftol, "mll_ftol")
        self.options.update(
            acquisition=acquisition,
            xi=xi,
            kappa=self.kappa,
            delta=delta,
            nu=self.nu,
            n_init=self.n_init,
            init=init,
            optimiser=optimiser,
            kernel=kernel,
            mean=mean,
            maxfun=self.maxfun,
            num_restarts=self.num_restarts,
            raw_samples=self.raw_samples,
            min_noise=self.min_noise,
            mll_ftol=self.mll_ftol,
        )
        unit = (
            stratified_design(self.n_init, self.dim, self.rng)
            if init == "stratified"
            else self.rng.random((self.n_init, self.dim))
        )
        self.design = bounds.from_unit(unit)
        self.X = np.empty((0, self.dim))
        self.y = np.empty(0)
        self._seed = int(self.rng.integers(2**62))
        # the last fit's hyperparameters (lengthscales, noise, mean): the next fit starts
        # there, so a step's marginal-likelihood fit takes a few L-BFGS iterations, not dozens
        self._hyper: list[float] | None = None
        # how many observations _hyper was fitted to: a resumed run that refitted the same
        # data from its own optimum would move it (the fit's tolerance is loose) and diverge
        self._hyper_n = 0
        self._surrogate: _Surrogate | None = None

    @property
    def n_observations(self) -> int:
        """Number of (theta, return) pairs told so far."""
        return int(self.y.size)

    def beta(self) -> float:
        """The ``beta = kappa^2`` of BoTorch's UCB for the next proposal (GP-UCB schedule)."""
        if self.acquisition == "gp-ucb":
            t = self.n_observations + 1
            tau = 2.0 * math.log(t ** (self.dim / 2.0 + 2.0) * math.pi**2 / (3.0 * self.delta))
            return self.nu * tau
        return self.kappa**2

    def _ask(self) -> np.ndarray:
        if self.n_observations < self.n_init:
            # Indexed by the data, so asking again before telling repeats the point.
            return self.design[self.n_observations][None, :]
        surrogate = self._fit()
        with self._torch():
            u = self._maximise_acquisition(surrogate)
        return self.bounds.from_unit(u)[None, :]

    def _tell(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        self.X = np.vstack([self.X, thetas])
        self.y = np.concatenate([self.y, returns])
        self._surrogate = None

    def _restored(self) -> None:
        self._surrogate = None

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

    def _fit(self) -> _Surrogate:
        if self._surrogate is not None:
            return self._surrogate
        train_x = torch.tensor(self.bounds.to_unit(self.X), dtype=torch.float64)
        train_y = torch.tensor(self.y, dtype=torch.float64)[:, None]
        with self._torch():
            model = SingleTaskGP(
                train_x,
                train_y,
                covar_module=self._covariance(),
                mean_module=ZeroMean() if self.mean == "zero" else ConstantMean(),
                likelihood=GaussianLikelihood(
                    noise_prior=LogNormalPrior(loc=-4.0, scale=1.0),
                    noise_constraint=GreaterThan(
                        self.min_noise, transform=None, initial_value=math.exp(-5.0)
                    ),
                ),
                outcome_transform=Standardize(m=1),
            )
            refit = self._hyper is None or self._hyper_n != self.n_observations
            if self._hyper is not None:
                _set_hyperparameters(model, self._hyper, start=refit)
            if refit:
                mll = ExactMarginalLogLikelihood(model.likelihood, model)
                with warnings.catch_warnings():
                    # A failed fit is retried from the priors by BoTorch; its warning is noise.
                    warnings.simplefilter("ignore", OptimizationWarning)
                    fit_gpytorch_mll(mll, optimizer_kwargs={"options": {"ftol": self.mll_ftol}})
                # The surrogate is the model of the hyperparameters the state records, as a
                # resumed run rebuilds it: the nn kernel's softplus lengthscale does not
                # round-trip exactly through its value (1 ulp), which would move the proposals.
                _set_hyperparameters(model, _hyperparameters(model), start=False)
            model.eval()
        self._hyper = _hyperparameters(model)
        self._hyper_n = self.n_observations
        self._surrogate = _Surrogate(model, self.kernel)
        return self._surrogate

    def _covariance(self) -> Kernel:
        if self.kernel == "nn":
            return NeuralNetworkKernel(self.dim, lengthscale_prior=LogNormalPrior(-1.0, 1.5))
        return get_covar_module_with_dim_scaled_prior(self.dim, use_rbf_kernel=self.kernel == "se")

    def _incumbent(self, s: _Surrogate) -> tuple[np.ndarray, float]:
        """Argmax of the posterior mean over the domain (unit cube), and its value.

        The posterior mean is a weighted sum of kernels centred on the data,
        so its maximum lies near the data: L-BFGS-B, on the mean alone and
        its analytic gradient (:meth:`GPPosterior.mean`), polishes the best
        few data points (with ``optimiser="botorch"``, ``optimize_acqf`` on
        BoTorch's ``PosteriorMean``). This is the incumbent of PI and EI and
        the recommendation, computed after every trial, so it must be cheap.
        """
        if s.incumbent is None:
            train_x = s.posterior.train_x
            train_mean = s.posterior.mean(train_x)[0]
            best = int(np.argmax(train_mean))
            u, value = train_x[best].copy(), float(train_mean[best])
            if self.optimiser == "direct":
                starts = train_x[np.argsort(train_mean)[::-1][:_POLISHED_STARTS]]
                for start in starts:
                    x, v = _polish_mean(s.posterior, start)
                    if v > value:
                        u, value = x, v
            else:
                with self._torch():
                    x = self._optimize_acqf(PosteriorMean(s.model))
                v = float(s.posterior.mean(x[None, :])[0][0])
                if v > value:
                    u, value = x, v
            s.incumbent = (u, value)
        return s.incumbent

    def acquisition_function(self, thetas: np.ndarray) -> np.ndarray:
        """The acquisition function of the next proposal at points (m, d), in closed form.

        Log PI or log EI (natural log), or UCB in return units: the values
        DIRECT maximises, equal to BoTorch's acquisition objects'.
        """
        if self.n_observations < 2:
            raise ValueError("the response surface needs at least 2 observations")
        u = self.bounds.to_unit(np.atleast_2d(np.asarray(thetas, dtype=float)))
        return self._acquisition(self._fit())(u)

    def _best_f(self, s: _Surrogate) -> float:
        """The improvement threshold of PI and EI: the incumbent plus ``xi`` sd of the returns."""
        return self._incumbent(s)[1] + self.xi * s.posterior.y_std

    def _acquisition(self, s: _Surrogate) -> Callable[[np.ndarray], np.ndarray]:
        if self.acquisition in ("ucb", "gp-ucb"):
            root = math.sqrt(self.beta())

            def ucb(u: np.ndarray) -> np.ndarray:
                mean, sd = s.posterior(u)
                return mean + root * sd

            return ucb
        best_f = self._best_f(s)
        if self.acquisition == "ei":

            def log_ei(u: np.ndarray) -> np.ndarray:
                mean, sd = s.posterior(u)
                return log_expected_improvement((mean - best_f) / sd) + np.log(sd)

            return log_ei

        def log_pi(u: np.ndarray) -> np.ndarray:
            mean, sd = s.posterior(u)
            return log_ndtr((mean - best_f) / sd)

        return log_pi

    def _botorch_acquisition(self, s: _Surrogate) -> Any:
        if self.acquisition in ("ucb", "gp-ucb"):
            return UpperConfidenceBound(s.model, beta=self.beta())
        cls = LogExpectedImprovement if self.acquisition == "ei" else LogProbabilityOfImprovement
        return cls(s.model, best_f=self._best_f(s))

    def _maximise_acquisition(self, s: _Surrogate) -> np.ndarray:
        if self.optimiser == "botorch":
            return self._optimize_acqf(self._botorch_acquisition(s))
        return self._direct(self._acquisition(s))

    def _direct(self, f: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """Maximise ``f`` (vectorised over unit-cube points) by DIRECT, then L-BFGS-B."""

        def neg(v: np.ndarray) -> float:
            return -float(f(v[None, :])[0])

        box = [(0.0, 1.0)] * self.dim
        res = direct(neg, box, maxfun=self.maxfun, locally_biased=False, len_tol=1e-8)
        best_u, best_v = np.clip(res.x, 0.0, 1.0), neg(np.clip(res.x, 0.0, 1.0))
        polished = minimize(neg, best_u, method="L-BFGS-B", bounds=box)
        if polished.fun < best_v:
            best_u = np.clip(polished.x, 0.0, 1.0)
        return best_u

    def _optimize_acqf(self, acq: Any) -> np.ndarray:
        box = torch.tensor([[0.0] * self.dim, [1.0] * self.dim], dtype=torch.float64)
        seed = int(torch.randint(0, 2**31 - 1, (1,)).item())
        with warnings.catch_warnings():
            # BoTorch warns, then retries from new starting points, when L-BFGS-B stops
            # abnormally (flat log-acquisitions far from the data do that); the retry is the fix.
            warnings.filterwarnings("ignore", "Optimization failed", RuntimeWarning)
            candidate, _ = optimize_acqf(
                acq,
                bounds=box,
                q=1,
                num_restarts=self.num_restarts,
                raw_samples=self.raw_samples,
                options={"seed": seed},
            )
        return np.clip(candidate.detach().numpy().reshape(-1).astype(float), 0.0, 1.0)


def _choose(value: str, choices: tuple[str, ...], name: str) -> None:
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}; got {value!r}")
