"""Optimisers by name, for the command line and configuration files."""

from __future__ import annotations

import importlib
from typing import Any

from activetouch.errors import ConfigurationError
from activetouch.search.bounds import Bounds
from activetouch.search.optimiser import Optimiser, RNGLike

# name -> (module, class, fixed options); modules are imported on use, so that
# asking for "xnes" never imports torch (BayesOpt) or pycma.
_REGISTRY: dict[str, tuple[str, str, dict[str, Any]]] = {
    "bayes-ucb": ("bayesopt", "BayesOpt", {"acquisition": "ucb"}),
    "bayes-ei": ("bayesopt", "BayesOpt", {"acquisition": "ei"}),
    "bayes-pi": ("bayesopt", "BayesOpt", {"acquisition": "pi"}),
    "bayes-gp-ucb": ("bayesopt", "BayesOpt", {"acquisition": "gp-ucb"}),
    "xnes": ("xnes", "XNES", {}),
    "snes": ("snes", "SNES", {}),
    "ce": ("cross_entropy", "CrossEntropy", {}),
    "reinforce": ("reinforce", "Reinforce", {}),
    "sges": ("sges", "SGES", {}),
    "xges2": ("xges2", "XGES2", {}),
    "sges2": ("sges2", "SGES2", {}),
    "cmaes": ("cmaes", "CMAES", {}),
}

#: Every registered name, in a stable order.
OPTIMISERS: tuple[str, ...] = tuple(_REGISTRY)


def optimiser_class(name: str) -> type[Optimiser]:
    """The class behind a registered name."""
    if name not in _REGISTRY:
        raise ConfigurationError(f"unknown optimiser {name!r}; choose from {', '.join(OPTIMISERS)}")
    module, cls, _ = _REGISTRY[name]
    return getattr(importlib.import_module(f"activetouch.search.{module}"), cls)


def make_optimiser(name: str, bounds: Bounds, rng: RNGLike = None, **options: Any) -> Optimiser:
    """Build the optimiser registered as ``name`` (see :data:`OPTIMISERS`).

    ``options`` are passed to the class (e.g. ``popsize``, ``x0``, ``xi``);
    the ``bayes-*`` names fix the acquisition function.

    Examples
    --------
    >>> opt = make_optimiser("snes", Bounds([0.0, 0.0], [1.0, 1.0]), rng=0, popsize=8)
    >>> type(opt).__name__, opt.ask().shape
    ('SNES', (8, 2))
    """
    cls = optimiser_class(name)
    fixed = _REGISTRY[name][2]
    clash = set(fixed) & set(options)
    if clash:
        raise ConfigurationError(
            f"optimiser {name!r} fixes {', '.join(sorted(clash))}; do not pass it"
        )
    try:
        return cls(bounds, rng=rng, **fixed, **options)
    except TypeError as exc:
        raise ConfigurationError(f"bad options for optimiser {name!r}: {exc}") from exc
