"""Surrogates of Bayesian optimisation: BoTorch models built and fitted to one step's data."""

from __future__ import annotations

import math
import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from botorch.exceptions.warnings import OptimizationWarning
from botorch.fit import fit_gpytorch_mll
from botorch.models import SingleTaskGP
from botorch.models.model import Model
from botorch.models.transforms.outcome import Standardize
from botorch.models.utils.gpytorch_modules import get_covar_module_with_dim_scaled_prior
from gpytorch.constraints import GreaterThan
from gpytorch.kernels import Kernel
from gpytorch.likelihoods import GaussianLikelihood
from gpytorch.means import ConstantMean, ZeroMean
from gpytorch.mlls import ExactMarginalLogLikelihood
from gpytorch.priors import LogNormalPrior

from activetouch.search.neural_network_kernel import NeuralNetworkKernel
from activetouch.search.optimiser import check_int, check_positive

KERNELS = ("se", "matern52", "nn")
MEANS = ("zero", "constant")

KernelFactory = Callable[[int, torch.Size], Kernel]
"""``factory(d, batch_shape) -> Kernel``: a covariance on unit-cube inputs of dimension ``d``."""


class Surrogate(ABC):
    """Builds and fits a BoTorch model to the data of one Bayesian-optimisation step.

    :class:`~activetouch.search.bayesopt.BayesOpt` calls :meth:`fit` once
    per step with all the data, and keeps the list of :meth:`hyperparameters`
    in its state, so that the next fit starts there (a warm start) and a
    resumed run rebuilds the same model without refitting. A surrogate
    whose model has several outputs serves objectives over several
    outcomes (``BayesOpt(objective=...)``).

    Subclass it, or wrap one (compose), to change the model or its data.
    """

    @abstractmethod
    def fit(
        self,
        train_x: torch.Tensor,
        train_y: torch.Tensor,
        hyperparameters: list[float] | None,
        refit: bool,
    ) -> Model:
        """A model of inputs ``train_x`` (n, d, unit cube) and outcomes ``train_y`` (n, m).

        ``hyperparameters`` are a previous step's (or None): with ``refit``
        the fit starts from them, without it they are set exactly and not
        fitted. Returns the model in eval mode.
        """

    @abstractmethod
    def hyperparameters(self, model: Model) -> list[float]:
        """The fitted hyperparameters of ``model``, as :meth:`fit` takes them."""

    def needs_fit(self, n_observations: int, n_fitted: int) -> bool:
        """Whether a step with ``n_observations`` refits, the last fit having seen ``n_fitted``."""
        return n_observations != n_fitted

    @property
    def options(self) -> dict[str, Any]:
        """A JSON description of the configuration (part of the optimiser's identity)."""
        return {"surrogate": type(self).__name__}


class GPSurrogate(Surrogate):
    """BoTorch ``SingleTaskGP`` with a learned Gaussian noise, fitted by maximum likelihood.

    Inputs are in the unit cube, outcomes standardised (``Standardize``);
    several outcome columns give a multi-output (batched) GP, one
    independent GP per outcome. The signal variance is 1 in standardised
    units (no output scale), the noise has BoTorch's LogNormal(-4, 1) prior
    and a floor ``min_noise``, and ``fit_gpytorch_mll`` maximises the
    marginal likelihood from the previous step's hyperparameters.

    Parameters
    ----------
    kernel : {"se", "matern52", "nn"} or callable
        Squared-exponential (RBF) or Matern-5/2 ARD kernel with BoTorch's
        dimension-scaled lengthscale prior, the neural-network covariance
        (:class:`~activetouch.search.neural_network_kernel.NeuralNetworkKernel`,
        ``d + 1`` lengthscales with a LogNormal(-1, 1.5) prior), or a
        :data:`KernelFactory`.
    mean : {"zero", "constant"}
        GP prior mean: zero (the mean of the returns after standardisation) or a learned constant.
    min_noise : float
        Floor on the noise variance, in standardised units (> 0).
    mll_ftol : float
        Relative tolerance (L-BFGS-B's ``ftol``) of the marginal-likelihood fit.
    warm_start : bool
        Start each fit from the previous step's hyperparameters (else from the priors).
    refit_every, refit_growth : int, float
        Refit the hyperparameters once the data have grown by ``refit_every``
        observations and by the fraction ``refit_growth`` since the last fit,
        and reuse the last fit's in between (1 and 0: every step). The model
        always conditions on all the data; late in a run, when one more point
        barely moves the hyperparameters, ``refit_growth=0.05`` saves most fits.

    Examples
    --------
    >>> x = torch.rand(12, 2, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    >>> y = torch.stack([x.sum(-1), x[:, 0] - x[:, 1]], dim=-1)
    >>> model = GPSurrogate(kernel="matern52").fit(x, y, None, True)
    >>> model.num_outputs, len(GPSurrogate().hyperparameters(model))  # 2 x (2 lengthscales + noise)
    (2, 6)
    """

    def __init__(
        self,
        kernel: str | KernelFactory = "se",
        mean: str = "zero",
        min_noise: float = 1e-6,
        mll_ftol: float = 1e-6,
        warm_start: bool = True,
        refit_every: int = 1,
        refit_growth: float = 0.0,
    ) -> None:
        if isinstance(kernel, str) and kernel not in KERNELS:
            raise ValueError(
                f"kernel must be one of {', '.join(map(repr, KERNELS))}; got {kernel!r}"
            )
        if not (isinstance(kernel, str) or callable(kernel)):
            raise TypeError(f"kernel must be a name or a factory, got {type(kernel).__name__}")
        if mean not in MEANS:
            raise ValueError(f"mean must be one of {', '.join(map(repr, MEANS))}; got {mean!r}")
        self.kernel = kernel
        self.mean = mean
        self.min_noise = check_positive(min_noise, "min_noise")
        self.mll_ftol = check_positive(mll_ftol, "mll_ftol")
        self.warm_start = bool(warm_start)
        self.refit_every = check_int(refit_every, "refit_every", 1)
        self.refit_growth = float(refit_growth)
        if not (np.isfinite(self.refit_growth) and self.refit_growth >= 0.0):
            raise ValueError(f"refit_growth must be a non-negative number, got {refit_growth}")

    @property
    def options(self) -> dict[str, Any]:
        kernel = self.kernel if isinstance(self.kernel, str) else repr(self.kernel)
        return {
            "surrogate": "GPSurrogate",
            "kernel": kernel,
            "mean": self.mean,
            "min_noise": self.min_noise,
            "mll_ftol": self.mll_ftol,
            "warm_start": self.warm_start,
            "refit_every": self.refit_every,
            "refit_growth": self.refit_growth,
        }

    def needs_fit(self, n_observations: int, n_fitted: int) -> bool:
        gap = n_observations - n_fitted
        if gap <= 0:
            return gap != 0
        return gap >= max(self.refit_every, self.refit_growth * n_fitted)

    def covariance(self, dim: int, batch_shape: torch.Size | None = None) -> Kernel:
        """The kernel for inputs of dimension ``dim`` (one per output in ``batch_shape``)."""
        batch_shape = torch.Size() if batch_shape is None else batch_shape
        if callable(self.kernel):
            return self.kernel(dim, batch_shape)
        if self.kernel == "nn":
            return NeuralNetworkKernel(
                dim, lengthscale_prior=LogNormalPrior(-1.0, 1.5), batch_shape=batch_shape
            )
        return get_covar_module_with_dim_scaled_prior(
            dim, batch_shape=batch_shape, use_rbf_kernel=self.kernel == "se"
        )

    def build(self, train_x: torch.Tensor, train_y: torch.Tensor) -> SingleTaskGP:
        """The unfitted model of the data (``train_y`` of shape (n, m))."""
        m = train_y.shape[-1]
        batch = torch.Size([m]) if m > 1 else torch.Size()
        return SingleTaskGP(
            train_x,
            train_y,
            covar_module=self.covariance(train_x.shape[-1], batch),
            mean_module=ZeroMean(batch_shape=batch)
            if self.mean == "zero"
            else ConstantMean(batch_shape=batch),
            likelihood=GaussianLikelihood(
                noise_prior=LogNormalPrior(loc=-4.0, scale=1.0),
                noise_constraint=GreaterThan(
                    self.min_noise, transform=None, initial_value=math.exp(-5.0)
                ),
                batch_shape=batch,
            ),
            outcome_transform=Standardize(m=m),
        )

    def fit(
        self,
        train_x: torch.Tensor,
        train_y: torch.Tensor,
        hyperparameters: list[float] | None,
        refit: bool,
    ) -> Model:
        if train_y.dim() != 2 or train_y.shape[0] != train_x.shape[0]:
            raise ValueError(
                f"train_y must have shape ({train_x.shape[0]}, m), got {tuple(train_y.shape)}"
            )
        model = self.build(train_x, train_y)
        if hyperparameters is not None and (self.warm_start or not refit):
            _set_hyperparameters(model, hyperparameters, start=refit)
        if refit:
            mll = ExactMarginalLogLikelihood(model.likelihood, model)
            with warnings.catch_warnings():
                # A failed fit is retried from the priors by BoTorch; its warning is noise.
                warnings.simplefilter("ignore", OptimizationWarning)
                options: dict[str, Any] = {"ftol": self.mll_ftol}
                if train_y.shape[-1] > 1:
                    # BoTorch fits a batched model's outputs with its batched L-BFGS-B,
                    # which takes ftol only without its default factr
                    options["factr"] = None
                fit_gpytorch_mll(mll, optimizer_kwargs={"options": options})
            # The model is the one of the hyperparameters the state records, as a resumed
            # run rebuilds it: the nn kernel's softplus lengthscale does not round-trip
            # exactly through its value (1 ulp), which would move the proposals.
            _set_hyperparameters(model, self.hyperparameters(model), start=False)
        model.eval()
        return model

    def hyperparameters(self, model: Model) -> list[float]:
        """Lengthscales, noise variances and (for a constant mean) the constants, flattened."""
        with torch.no_grad():
            values = model.covar_module.lengthscale.reshape(-1).tolist()
            values += model.likelihood.noise.reshape(-1).tolist()
            if isinstance(model.mean_module, ConstantMean):
                values += model.mean_module.constant.reshape(-1).tolist()
        return values


def _set_hyperparameters(model: Model, values: list[float], start: bool) -> None:
    """Set a previous fit's hyperparameters: exactly, or (``start``) as a fit's starting point.

    A starting point keeps the noise off its lower bound, where L-BFGS-B can stall.
    """
    ls = model.covar_module.lengthscale
    noise = model.likelihood.noise
    n_ls, n_noise = ls.numel(), noise.numel()
    with torch.no_grad():
        model.covar_module.lengthscale = torch.tensor(values[:n_ls], dtype=torch.float64).reshape(
            ls.shape
        )
        noises = values[n_ls : n_ls + n_noise]
        if start:
            lower = model.likelihood.noise_covar.raw_noise_constraint.lower_bound.item()
            noises = [max(v, 2.0 * lower) for v in noises]
        model.likelihood.noise = torch.tensor(noises, dtype=torch.float64).reshape(noise.shape)
        constants = values[n_ls + n_noise :]
        if isinstance(model.mean_module, ConstantMean) and constants:
            model.mean_module.constant.copy_(
                torch.tensor(constants, dtype=torch.float64).reshape(
                    model.mean_module.constant.shape
                )
            )
