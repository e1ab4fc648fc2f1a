"""Optimisers by name, for the command line, configuration files and users' own.

The built-in names are in :data:`OPTIMISERS`. :func:`register_optimiser`
adds a user's :class:`~activetouch.search.Optimiser` under a name that
:func:`make_optimiser` (and so ``learn``, ``activetouch learn --optimiser``
and the benchmarks) then accept. Two ways reach worker processes and other
commands without code that runs first: an entry point of the group
``activetouch.optimisers`` in an installed package (it loads the class), or
a name of the form ``module:Class`` (imported on use).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from activetouch.errors import ConfigurationError
from activetouch.search.bounds import Bounds
from activetouch.search.optimiser import Optimiser, RNGLike

ENTRY_POINT_GROUP = "activetouch.optimisers"
"""The entry-point group a package declares its optimisers in (each loads a class)."""

OptimiserFactory = Callable[..., Optimiser]
"""``factory(bounds, rng=..., **options) -> Optimiser``: an Optimiser class or a function."""

# name -> (module, class, fixed options); modules are imported on use, so that
# asking for "xnes" never imports torch (BayesOpt) or pycma.
_BUILTIN: dict[str, tuple[str, str, dict[str, Any]]] = {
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

#: Every built-in name of a plain ask/tell optimiser (it learns from returns alone), in a
#: stable order.
OPTIMISERS: tuple[str, ...] = tuple(_BUILTIN)

# built-in optimisers that learn from each episode's threshold curve
# (:class:`~activetouch.search.curve_bo.ThresholdCurveBO`): they need a task with
# ``curves()`` and a threshold-independent family, so the generic contract checks skip them
_STRUCTURED: dict[str, tuple[str, str, dict[str, Any]]] = {
    "curve-bo": ("curve_bo", "ThresholdCurveBO", {}),
}

#: Built-in names of optimisers that learn from threshold curves.
CURVE_OPTIMISERS: tuple[str, ...] = tuple(_STRUCTURED)


def entry_points(group: str) -> Any:
    """The installed entry points of ``group``.

    ``importlib.metadata`` is imported here, on first look-up: it imports
    ``email`` and with it ``socket``, which importing a task must not.
    """
    from importlib import metadata

    return metadata.entry_points(group=group)


_USER: dict[str, tuple[OptimiserFactory, dict[str, Any]]] = {}
_entry_points_loaded = False


def register_optimiser(
    name: str, factory: OptimiserFactory, replace: bool = False, **fixed: Any
) -> None:
    """Make ``factory`` (an Optimiser class or function) available as ``name``.

    ``fixed`` options are always passed and may not be given again.

    Examples
    --------
    >>> from activetouch.search.snes import SNES
    >>> register_optimiser("snes-small", SNES, popsize=4)
    >>> make_optimiser("snes-small", Bounds([0.0], [1.0]), rng=0).ask().shape
    (4, 1)
    >>> unregister_optimiser("snes-small")
    """
    if not name or ":" in name:
        raise ValueError(f"an optimiser name is non-empty and has no ':', got {name!r}")
    if not callable(factory):
        raise TypeError(f"factory must be callable, got {type(factory).__name__}")
    if (name in _BUILTIN or name in _STRUCTURED or name in _USER) and not replace:
        raise ValueError(f"an optimiser named {name!r} is already registered")
    _USER[name] = (factory, dict(fixed))


def unregister_optimiser(name: str) -> None:
    """Remove a user's optimiser (built-in names stay)."""
    _USER.pop(name, None)


def _load_entry_points() -> None:
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    for point in entry_points(group=ENTRY_POINT_GROUP):
        if point.name not in _BUILTIN and point.name not in _STRUCTURED and point.name not in _USER:
            _USER[point.name] = (point.load(), {})


def optimiser_names() -> tuple[str, ...]:
    """Every name :func:`make_optimiser` accepts: built-in, registered and installed."""
    _load_entry_points()
    return OPTIMISERS + CURVE_OPTIMISERS + tuple(_USER)


def _resolve(name: str) -> tuple[OptimiserFactory, dict[str, Any]]:
    if name in _BUILTIN or name in _STRUCTURED:
        module, cls, fixed = {**_BUILTIN, **_STRUCTURED}[name]
        return getattr(importlib.import_module(f"activetouch.search.{module}"), cls), fixed
    _load_entry_points()
    if name in _USER:
        return _USER[name]
    module, sep, attribute = name.partition(":")
    if sep and module and attribute:
        try:
            return getattr(importlib.import_module(module), attribute), {}
        except (ImportError, AttributeError) as exc:
            raise ConfigurationError(f"cannot load optimiser {name!r}: {exc}") from None
    raise ConfigurationError(
        f"unknown optimiser {name!r}; choose from {', '.join(optimiser_names())} "
        "(or give module:Class)"
    )


def optimiser_class(name: str) -> OptimiserFactory:
    """The class (or factory) behind a name."""
    return _resolve(name)[0]


def check_optimiser_name(name: str) -> None:
    """Raise a ConfigurationError (naming the choices) unless ``name`` names an optimiser."""
    _resolve(name)


def make_optimiser(name: str, bounds: Bounds, rng: RNGLike = None, **options: Any) -> Optimiser:
    """Build the optimiser registered as ``name`` (see :func:`optimiser_names`).

    ``options`` are passed to the class (e.g. ``popsize``, ``x0``, ``xi``);
    the ``bayes-*`` names fix the acquisition function.

    Examples
    --------
    >>> opt = make_optimiser("snes", Bounds([0.0, 0.0], [1.0, 1.0]), rng=0, popsize=8)
    >>> type(opt).__name__, opt.ask().shape
    ('SNES', (8, 2))
    """
    factory, fixed = _resolve(name)
    clash = set(fixed) & set(options)
    if clash:
        raise ConfigurationError(
            f"optimiser {name!r} fixes {', '.join(sorted(clash))}; do not pass it"
        )
    try:
        optimiser = factory(bounds, rng=rng, **fixed, **options)
    except TypeError as exc:
        raise ConfigurationError(f"bad options for optimiser {name!r}: {exc}") from exc
    if not isinstance(optimiser, Optimiser):
        raise TypeError(f"optimiser {name!r} built a {type(optimiser).__name__}, not an Optimiser")
    return optimiser
