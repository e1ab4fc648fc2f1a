"""Posterior evaluators for Bayesian optimisation: a fitted GP's mean and sd at many points.

An evaluator turns a fitted BoTorch model into NumPy callables on
unit-cube points: the posterior mean and standard deviation of the
return, and the mean with its gradient. :class:`ClosedFormPosterior`
re-derives them in closed form for the single-output GPs of
:class:`~activetouch.search.surrogate.GPSurrogate` (one NumPy call per
DIRECT evaluation instead of a torch graph, which makes DIRECT's thousand
evaluations per step cheap); :class:`BoTorchPosterior` asks the model
itself and so serves any BoTorch model, multi-output ones with a
posterior transform included. The tests hold the two equal.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from botorch.acquisition.objective import PosteriorTransform
from botorch.models.model import Model
from botorch.posteriors import Posterior
from gpytorch.kernels import MaternKernel, RBFKernel
from gpytorch.means import ConstantMean, ZeroMean
from linear_operator.utils.cholesky import psd_safe_cholesky
from scipy.linalg import solve_triangular
from scipy.optimize import minimize
from scipy.special import erfcx, log_ndtr, ndtr

from activetouch.search.neural_network_kernel import NeuralNetworkKernel, neural_network_features

_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
_HALF_LOG_PI_2 = 0.5 * math.log(math.pi / 2.0)
# BoTorch's floor on the posterior variance in its analytic acquisitions.
MIN_VARIANCE = 1e-12


def log_expected_improvement(z: np.ndarray) -> np.ndarray:
    """``log(phi(z) + z Phi(z))``, accurate for very negative ``z``, in NumPy.

    The closed-form twin of BoTorch's ``_log_ei_helper`` (equal to 1e-10
    relative, not bit for bit), which :class:`ClosedFormPosterior`'s
    acquisitions use so that one DIRECT evaluation is a few NumPy calls.
    Only the branch each point needs is computed.

    Examples
    --------
    >>> log_expected_improvement(np.array([0.0, -40.0])).round(4).tolist()
    [-0.9189, -808.2986]
    """
    z = np.asarray(z, dtype=float)
    upper = z > -1.0
    # DIRECT evaluates one point at a time: a whole array in one branch needs no masks
    if upper.all():
        return _log_ei_upper(z)
    if not upper.any():
        return _log_ei_lower(z)
    out = np.empty_like(z)
    out[upper] = _log_ei_upper(z[upper])
    out[~upper] = _log_ei_lower(z[~upper])
    return out


def _log_ei_upper(z: np.ndarray) -> np.ndarray:
    """``log(phi(z) + z Phi(z))`` directly, for ``z > -1``."""
    return np.log(np.exp(-0.5 * z**2 - _HALF_LOG_2PI) + z * ndtr(z))


def _log_ei_lower(z: np.ndarray) -> np.ndarray:
    """``log(phi(z) + z Phi(z))`` through the scaled erfc, for ``z <= -1``."""
    w = np.log(np.abs(z) * erfcx(-z / math.sqrt(2.0))) + _HALF_LOG_PI_2
    log1mexp = np.where(w > -math.log(2.0), np.log(-np.expm1(w)), np.log1p(-np.exp(w)))
    return -0.5 * z**2 - _HALF_LOG_2PI + log1mexp


def log_probability_of_improvement(z: np.ndarray) -> np.ndarray:
    """``log Phi(z)`` (BoTorch's ``LogProbabilityOfImprovement`` in closed form)."""
    return log_ndtr(z)


def _cholesky(k: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor; linear_operator's jittered factorisation if LAPACK's fails."""
    try:
        return np.linalg.cholesky(k)
    except np.linalg.LinAlgError:
        return psd_safe_cholesky(torch.from_numpy(k), max_tries=6).numpy()


class ClosedFormPosterior:
    """A fitted single-output GP's posterior in closed form (NumPy), for cheap pointwise use.

    Built from a fitted BoTorch ``SingleTaskGP`` (unit-cube inputs,
    ``Standardize`` outcome transform, RBF, Matern-5/2 or
    :class:`~activetouch.search.neural_network_kernel.NeuralNetworkKernel`
    without an output scale, zero or constant mean), it reproduces the
    model's latent posterior mean and standard deviation in the original
    units of the returns. :meth:`supports` says whether a model is of that
    kind.

    Parameters
    ----------
    model : SingleTaskGP
        A fitted model in eval mode, one output.

    Examples
    --------
    >>> from activetouch.search.surrogate import GPSurrogate
    >>> x = torch.rand(10, 2, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    >>> model = GPSurrogate().fit(x, x.sum(-1, keepdim=True), None, True)
    >>> post = ClosedFormPosterior(model)
    >>> mean, sd = post(x.numpy()[:2])
    >>> bool(np.allclose(mean, model.posterior(x[:2]).mean.detach().numpy().ravel()))
    True
    """

    def __init__(self, model: Model, base: ClosedFormPosterior | None = None) -> None:
        kernel = self.kernel_name(model)
        if kernel is None:
            raise ValueError(
                f"no closed form for {type(model).__name__} with "
                f"{type(getattr(model, 'covar_module', None)).__name__}; "
                "use BoTorchPosterior (BayesOpt(evaluator='botorch'))"
            )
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
        self.lengthscale, self.noise = ls, noise
        self.train_x = x
        if kernel == "nn":
            self._ls = ls
            self._a = neural_network_features(x, ls)
            self._n = 1.0 + np.einsum("nd,nd->n", self._a, self._a)
        else:
            self._xs = x / ls
            self._inv_ls = 1.0 / ls
        if base is not None and self.extends(base):
            linv = self._extended_inverse_factor(base)
        else:
            if kernel == "nn":
                _, _, dot, q = self._nn_terms(x)
                k = np.arcsin(dot / q)
            else:
                diff = self._xs[:, None, :] - self._xs[None, :, :]
                k = self._kernel(np.sum(diff * diff, axis=-1))[0]
            k[np.diag_indices_from(k)] += noise
            chol = _cholesky(k)
            linv = solve_triangular(chol, np.eye(len(k)), lower=True)
        self._linv = linv
        self._linv_t = np.ascontiguousarray(linv.T)
        self._alpha = self._linv_t @ (linv @ (targets - self.constant))
        self._targets = targets

    def train_mean(self) -> np.ndarray:
        """Posterior mean at the training inputs (n,), in return units, in O(n).

        ``K alpha = (y - c) - noise alpha`` for ``alpha = (K + noise I)^-1 (y - c)``,
        so the mean at the data needs no kernel matrix; it equals
        ``mean_values(train_x)`` to rounding (not bit for bit).
        """
        return self.y_mean + self.y_std * (self._targets - self.noise * self._alpha)

    def extends(self, base: ClosedFormPosterior) -> bool:
        """Whether ``base`` is this GP on the first of its training points, same hyperparameters."""
        n0 = len(base.train_x)
        return (
            base.kernel == self.kernel
            and base.noise == self.noise
            and np.array_equal(base.lengthscale, self.lengthscale)
            and n0 < len(self.train_x)
            and np.array_equal(base.train_x, self.train_x[:n0])
        )

    def _train_kernel(self, rows: slice, cols: slice) -> np.ndarray:
        """The noise-free kernel between two blocks of the training inputs."""
        if self.kernel == "nn":
            dot = self._a[rows] @ self._a[cols].T
            return np.arcsin(dot / np.sqrt(np.outer(self._n[rows], self._n[cols])))
        diff = self._xs[rows][:, None, :] - self._xs[cols][None, :, :]
        return self._kernel(np.sum(diff * diff, axis=-1))[0]

    def _extended_inverse_factor(self, base: ClosedFormPosterior) -> np.ndarray:
        """``L^-1`` of the training covariance, from ``base``'s for its first ``n0`` points.

        With ``K = [[K00, K01], [K10, K11]]`` and ``K00 = L0 L0^T`` known,
        ``L10 = (L0^-1 K01)^T`` and ``L11 = chol(K11 - L10 L10^T)``: O(n0^2 m)
        for ``m`` new points instead of O(n^3), the step of a run whose
        hyperparameters were not refitted.
        """
        n0, n = len(base.train_x), len(self.train_x)
        old, new = slice(0, n0), slice(n0, n)
        k11 = self._train_kernel(new, new)
        k11[np.diag_indices_from(k11)] += self.noise
        l10 = (base._linv @ self._train_kernel(old, new)).T
        l11 = _cholesky(k11 - l10 @ l10.T)
        l11_inv = solve_triangular(l11, np.eye(n - n0), lower=True)
        linv = np.zeros((n, n))
        linv[old, old] = base._linv
        linv[new, new] = l11_inv
        linv[new, old] = -l11_inv @ (l10 @ base._linv)
        return linv

    @staticmethod
    def kernel_name(model: Model) -> str | None:
        """``"se"``, ``"matern52"`` or ``"nn"`` if the closed form covers ``model``, else None."""
        if getattr(model, "num_outputs", None) != 1 or not hasattr(model, "outcome_transform"):
            return None
        if not isinstance(getattr(model, "mean_module", None), ZeroMean | ConstantMean):
            return None
        covar = getattr(model, "covar_module", None)
        if covar is None or covar.active_dims is not None:
            return None
        if isinstance(covar, NeuralNetworkKernel):
            return "nn"
        if isinstance(covar, MaternKernel) and covar.nu == 2.5:
            return "matern52"
        if isinstance(covar, RBFKernel):
            return "se"
        return None

    @classmethod
    def supports(cls, model: Model) -> bool:
        """Whether ``model`` is a GP this closed form reproduces."""
        return cls.kernel_name(model) is not None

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

    def mean_values(self, u: np.ndarray) -> np.ndarray:
        """Posterior mean at unit-cube points ``u`` (m, d), as :meth:`mean`, without gradient."""
        if self.kernel == "nn":
            return self._nn_mean(u)[0]
        diff = self._xs[None, :, :] - (u * self._inv_ls)[:, None, :]
        k = self._kernel(np.sum(diff * diff, axis=-1))[0]
        return self.y_mean + self.y_std * (self.constant + k @ self._alpha)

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
        return self.y_mean + self.y_std * mean, np.sqrt(np.maximum(var, MIN_VARIANCE))


class BoTorchPosterior:
    """Any fitted BoTorch model's posterior of the return, as NumPy callables.

    The return is the model's single output, or a ``posterior_transform``
    (for instance ``ScalarizedPosteriorTransform``) of several outputs. The
    same interface as :class:`ClosedFormPosterior`; each call runs the
    model, so it costs a torch graph per call.

    Parameters
    ----------
    model : botorch Model
        A fitted model in eval mode on unit-cube inputs.
    posterior_transform : PosteriorTransform, optional
        Maps several outputs to the one return (required for more than one output).
    y_std : float
        The spread of the returns, the unit of the acquisitions' ``xi``.

    Examples
    --------
    >>> from activetouch.search.surrogate import GPSurrogate
    >>> x = torch.rand(10, 2, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    >>> model = GPSurrogate().fit(x, x.sum(-1, keepdim=True), None, True)
    >>> mean, sd = BoTorchPosterior(model, y_std=1.0)(x.numpy()[:2])
    >>> mean.shape, bool(np.all(sd > 0))
    ((2,), True)
    """

    def __init__(
        self,
        model: Model,
        posterior_transform: PosteriorTransform | None = None,
        y_std: float = 1.0,
    ) -> None:
        if model.num_outputs > 1 and posterior_transform is None:
            raise ValueError(
                f"the model has {model.num_outputs} outputs: give a posterior_transform "
                "(BayesOpt(objective=...)) that makes them one return"
            )
        self.model = model
        self.posterior_transform = posterior_transform
        self.y_std = float(y_std)
        self.train_x = _train_inputs(model)

    def _posterior(self, x: torch.Tensor) -> Posterior:
        return self.model.posterior(x[:, None, :], posterior_transform=self.posterior_transform)

    def __call__(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and sd at unit-cube points ``u`` (m, d), in return units."""
        with torch.no_grad():
            post = self._posterior(torch.as_tensor(np.asarray(u, dtype=float)))
            mean = post.mean.reshape(-1).numpy().astype(float)
            sd = post.variance.clamp_min(MIN_VARIANCE).sqrt().reshape(-1).numpy().astype(float)
        return mean, sd

    def mean_values(self, u: np.ndarray) -> np.ndarray:
        """Posterior mean at unit-cube points ``u`` (m, d)."""
        return self(u)[0]

    def mean(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean at unit-cube points ``u`` (m, d) and its gradient (m, d), by autograd."""
        with torch.enable_grad():
            x = torch.tensor(np.asarray(u, dtype=float), requires_grad=True)
            mean = self._posterior(x).mean.reshape(-1)
            (grad,) = torch.autograd.grad(mean.sum(), x)
        return mean.detach().numpy().astype(float), grad.numpy().astype(float)


def _train_inputs(model: Model) -> np.ndarray:
    """The (n, d) training inputs of a BoTorch model (the first model's, for a model list)."""
    models = getattr(model, "models", None)
    inputs = (models[0] if models else model).train_inputs[0]
    # a batched multi-output GP holds one copy of the inputs per output, (m, n, d)
    inputs = inputs.reshape(-1, *inputs.shape[-2:])[0]
    return inputs.detach().numpy().astype(float)


PosteriorEvaluator = ClosedFormPosterior | BoTorchPosterior
"""What the acquisition optimisers evaluate: a ``(mean, sd)`` callable with ``mean(u)``."""

POLISHED_STARTS = 5


def polish_mean(posterior: PosteriorEvaluator, start: np.ndarray) -> tuple[np.ndarray, float]:
    """Local maximum of the posterior mean from ``start`` (unit cube), by L-BFGS-B."""

    def neg(v: np.ndarray) -> tuple[float, np.ndarray]:
        mean, grad = posterior.mean(v[None, :])
        return -float(mean[0]), -grad[0]

    box = [(0.0, 1.0)] * start.size
    res = minimize(neg, start, jac=True, method="L-BFGS-B", bounds=box)
    x = np.clip(res.x, 0.0, 1.0)
    return x, float(posterior.mean(x[None, :])[0][0])
