"""Acquisitions of Bayesian optimisation: BoTorch acquisition functions, and their closed forms.

An :class:`Acquisition` is the criterion one step of
:class:`~activetouch.search.bayesopt.BayesOpt` maximises. It builds the
BoTorch acquisition function for a fitted model (:meth:`Acquisition.build`,
what ``optimize_acqf`` maximises, with a ``posterior_transform`` for
objectives over several outputs) and, where one exists, the same function
in closed form on a :class:`~activetouch.search.gp_posterior.ClosedFormPosterior`
(:meth:`Acquisition.closed_form`, what DIRECT evaluates by default; equal to
BoTorch's within 1e-6, checked by the tests).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from botorch.acquisition import AcquisitionFunction
from botorch.acquisition.analytic import (
    LogExpectedImprovement,
    LogProbabilityOfImprovement,
    UpperConfidenceBound,
)
from botorch.acquisition.objective import PosteriorTransform
from botorch.models.model import Model

from activetouch.search.gp_posterior import (
    ClosedFormPosterior,
    log_expected_improvement,
    log_probability_of_improvement,
)
from activetouch.search.optimiser import check_positive

ClosedForm = Callable[[np.ndarray], np.ndarray]
"""Acquisition values at unit-cube points (m, d) -> (m,), in NumPy."""


@dataclass
class AcquisitionContext:
    """What an acquisition may use besides the model, for one step.

    Attributes
    ----------
    n_observations : int
        Observations the model was fitted to (the proposal is evaluation ``n + 1``).
    dim : int
        Number of parameters ``d``.
    incumbent : callable
        ``incumbent() -> float``: the maximum of the posterior mean of the
        return over the domain (computed on first call).
    y_std : float
        Spread of the returns seen so far (the unit of ``xi``).
    posterior_transform : PosteriorTransform or None
        The objective over several outputs, for multi-output models.
    """

    n_observations: int
    dim: int
    incumbent: Callable[[], float]
    y_std: float
    posterior_transform: PosteriorTransform | None = None


class Acquisition(ABC):
    """One step's criterion: a BoTorch acquisition function, with an optional closed form."""

    #: Propose the incumbent (posterior-mean maximiser) instead of maximising an acquisition.
    exploit: bool = False

    @abstractmethod
    def build(self, model: Model, context: AcquisitionContext) -> AcquisitionFunction:
        """The BoTorch acquisition function of ``model`` for this step."""

    def closed_form(
        self, posterior: ClosedFormPosterior, context: AcquisitionContext
    ) -> ClosedForm | None:
        """The same function in closed form on ``posterior``, or None if there is none."""
        return None

    def for_step(self, n_observations: int, n_init: int) -> Acquisition:
        """The acquisition of the step after ``n_observations`` (a schedule overrides this)."""
        return self

    @property
    def options(self) -> dict[str, Any]:
        """A JSON description of the configuration (part of the optimiser's identity)."""
        return {"acquisition": type(self).__name__}


class UCB(Acquisition):
    """Upper confidence bound ``mu + kappa s`` (BoTorch ``UpperConfidenceBound``).

    Examples
    --------
    >>> UCB(kappa=2.0).beta(10, 2)
    4.0
    """

    def __init__(self, kappa: float = 2.0) -> None:
        self.kappa = check_positive(kappa, "kappa")

    def beta(self, n_observations: int, dim: int) -> float:
        """BoTorch's ``beta`` (the square of the sd's weight) for the next proposal."""
        return self.kappa**2

    def build(self, model: Model, context: AcquisitionContext) -> AcquisitionFunction:
        return UpperConfidenceBound(
            model,
            beta=self.beta(context.n_observations, context.dim),
            posterior_transform=context.posterior_transform,
        )

    def closed_form(
        self, posterior: ClosedFormPosterior, context: AcquisitionContext
    ) -> ClosedForm:
        root = math.sqrt(self.beta(context.n_observations, context.dim))

        def ucb(u: np.ndarray) -> np.ndarray:
            mean, sd = posterior(u)
            return mean + root * sd

        return ucb

    @property
    def options(self) -> dict[str, Any]:
        return {"acquisition": "UCB", "kappa": self.kappa}


class GPUCB(UCB):
    """GP-UCB: ``mu + sqrt(nu tau_t) s``, ``tau_t = 2 log(t^(d/2 + 2) pi^2 / (3 delta))``.

    Srinivas et al. (2010), the dissertation's section 3.7.7; ``t`` is the
    number of evaluations including the proposal.

    Examples
    --------
    >>> round(GPUCB(delta=0.1, nu=1.0).beta(9, 2), 4)  # t = 10
    20.8024
    """

    def __init__(self, delta: float = 0.1, nu: float = 1.0) -> None:
        delta = float(delta)
        if not 0.0 < delta < 1.0:
            raise ValueError(f"delta must be in (0, 1), got {delta}")
        self.delta = delta
        self.nu = check_positive(nu, "nu")

    def beta(self, n_observations: int, dim: int) -> float:
        t = n_observations + 1
        tau = 2.0 * math.log(t ** (dim / 2.0 + 2.0) * math.pi**2 / (3.0 * self.delta))
        return self.nu * tau

    @property
    def options(self) -> dict[str, Any]:
        return {"acquisition": "GPUCB", "delta": self.delta, "nu": self.nu}


class Improvement(Acquisition):
    """An improvement criterion over ``best_f`` = the incumbent plus ``xi`` sd of the returns.

    Parameters
    ----------
    xi : float
        Exploration margin (>= 0), in standard deviations of the returns.
    """

    def __init__(self, xi: float = 0.01) -> None:
        xi = float(xi)
        if not (np.isfinite(xi) and xi >= 0):
            raise ValueError(f"xi must be a non-negative number, got {xi}")
        self.xi = xi

    def best_f(self, context: AcquisitionContext) -> float:
        """The improvement threshold: the incumbent plus ``xi`` sd of the returns."""
        return context.incumbent() + self.xi * context.y_std

    @property
    def options(self) -> dict[str, Any]:
        return {"acquisition": type(self).__name__, "xi": self.xi}


class LogEI(Improvement):
    """Log expected improvement over ``best_f`` (BoTorch ``LogExpectedImprovement``).

    Examples
    --------
    >>> LogEI(xi=0.01).options
    {'acquisition': 'LogEI', 'xi': 0.01}
    """

    def build(self, model: Model, context: AcquisitionContext) -> AcquisitionFunction:
        return LogExpectedImprovement(
            model, best_f=self.best_f(context), posterior_transform=context.posterior_transform
        )

    def closed_form(
        self, posterior: ClosedFormPosterior, context: AcquisitionContext
    ) -> ClosedForm:
        best_f = self.best_f(context)

        def log_ei(u: np.ndarray) -> np.ndarray:
            mean, sd = posterior(u)
            return log_expected_improvement((mean - best_f) / sd) + np.log(sd)

        return log_ei


class LogPI(Improvement):
    """Log probability of improvement ``log Phi((mu - best_f) / s)``.

    BoTorch's ``LogProbabilityOfImprovement``.

    Examples
    --------
    >>> LogPI(xi=0.1).xi
    0.1
    """

    def build(self, model: Model, context: AcquisitionContext) -> AcquisitionFunction:
        return LogProbabilityOfImprovement(
            model, best_f=self.best_f(context), posterior_transform=context.posterior_transform
        )

    def closed_form(
        self, posterior: ClosedFormPosterior, context: AcquisitionContext
    ) -> ClosedForm:
        best_f = self.best_f(context)

        def log_pi(u: np.ndarray) -> np.ndarray:
            mean, sd = posterior(u)
            return log_probability_of_improvement((mean - best_f) / sd)

        return log_pi


class Exploit(Acquisition):
    """Pure exploitation: propose the incumbent, the maximiser of the posterior mean.

    Examples
    --------
    >>> Exploit().exploit
    True
    """

    exploit = True

    def build(self, model: Model, context: AcquisitionContext) -> AcquisitionFunction:
        from botorch.acquisition.analytic import PosteriorMean

        return PosteriorMean(model, posterior_transform=context.posterior_transform)


AcquisitionFactory = Callable[[Model, AcquisitionContext], AcquisitionFunction]
"""``factory(model, context) -> AcquisitionFunction``: any BoTorch acquisition."""


class BoTorchAcquisition(Acquisition):
    """Any BoTorch acquisition function, from a factory (DIRECT evaluates it in torch).

    Parameters
    ----------
    factory : callable
        ``factory(model, context) -> AcquisitionFunction``.
    name : str
        How :attr:`options` names it (the factory's name by default).

    Examples
    --------
    >>> from botorch.acquisition import qLogNoisyExpectedImprovement
    >>> acq = BoTorchAcquisition(
    ...     lambda model, context: qLogNoisyExpectedImprovement(
    ...         model, X_baseline=model.train_inputs[0]), name="qLogNEI")
    >>> acq.options
    {'acquisition': 'qLogNEI'}
    """

    def __init__(self, factory: AcquisitionFactory, name: str | None = None) -> None:
        if not callable(factory):
            raise TypeError(f"factory must be callable, got {type(factory).__name__}")
        self.factory = factory
        self.name = name or getattr(factory, "__name__", type(factory).__name__)

    def build(self, model: Model, context: AcquisitionContext) -> AcquisitionFunction:
        return self.factory(model, context)

    @property
    def options(self) -> dict[str, Any]:
        return {"acquisition": self.name}


#: The acquisitions' names, as ``BayesOpt(acquisition=...)`` accepts them.
ACQUISITIONS = ("ucb", "ei", "pi", "gp-ucb")


def acquisition_from_name(
    name: str, xi: float = 0.01, kappa: float = 2.0, delta: float = 0.1, nu: float = 1.0
) -> Acquisition:
    """The acquisition behind one of :data:`ACQUISITIONS`, with its settings.

    Examples
    --------
    >>> acquisition_from_name("gp-ucb", delta=0.2).options
    {'acquisition': 'GPUCB', 'delta': 0.2, 'nu': 1.0}
    """
    if name not in ACQUISITIONS:
        raise ValueError(
            f"acquisition must be one of {', '.join(map(repr, ACQUISITIONS))}; got {name!r}"
        )
    if name == "ucb":
        return UCB(kappa)
    if name == "gp-ucb":
        return GPUCB(delta, nu)
    return LogEI(xi) if name == "ei" else LogPI(xi)
