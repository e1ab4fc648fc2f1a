"""Names of a package that load their module on first use (PEP 562 module ``__getattr__``).

Importing a task must not load OpenCV, sockets or the simulated controller,
so the packages that export them (:mod:`activetouch.hardware`,
:mod:`activetouch.hardware.sim`, :mod:`activetouch.datasets`) resolve those
names lazily through :func:`lazy_attributes`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from importlib import import_module


def lazy_attributes(package: str, modules: Mapping[str, str]) -> Callable[[str], object]:
    """A module ``__getattr__`` that imports ``package.<modules[name]>`` when ``name`` is read.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    modules : mapping of str to str
        Exported name -> submodule (relative to ``package``) that defines it.

    Examples
    --------
    >>> getattr_ = lazy_attributes("activetouch.datasets", {"PinLayout": "pin_layout"})
    >>> getattr_("PinLayout").__name__
    'PinLayout'
    >>> getattr_("Nothing")
    Traceback (most recent call last):
    ...
    AttributeError: module 'activetouch.datasets' has no attribute 'Nothing'
    """

    def __getattr__(name: str) -> object:
        if name in modules:
            return getattr(import_module(f"{package}.{modules[name]}"), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
