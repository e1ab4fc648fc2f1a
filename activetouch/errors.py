"""The project's own error types: what the ``activetouch`` command reports in one line.

Every error that the library raises for bad input, a bad file or a busy
resource derives from :class:`ActiveTouchError`. Errors about a bad value
also derive from :class:`ValueError` (and file errors from :class:`OSError`),
so code that catches the built-in types keeps working. Anything else that
reaches the command line is a bug and is shown with its traceback.

Examples
--------
>>> try:
...     raise ConfigurationError("--init must be >= 2, got 0")
... except ValueError as exc:
...     isinstance(exc, ActiveTouchError), str(exc)
(True, '--init must be >= 2, got 0')
"""

from __future__ import annotations


class ActiveTouchError(Exception):
    """Base of the errors that name a problem of the input, not of the code."""


class ConfigurationError(ActiveTouchError, ValueError):
    """A task, optimiser or option that cannot be used (found before anything is written)."""


class RunDirectoryError(ActiveTouchError, ValueError):
    """A run directory that cannot be used: of another run, corrupt or not a run at all."""


class RunDirectoryBusy(ActiveTouchError, OSError):
    """A run directory that another process holds."""


class CacheError(ActiveTouchError, OSError):
    """The dataset cache cannot be written (``ACTIVETOUCH_CACHE`` names another)."""
