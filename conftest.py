"""Shared test set-up: a session-wide dataset cache, so the user's cache is never touched."""

import os
import signal

import pytest

# A suite started as a background job by a non-interactive shell inherits an ignored
# SIGINT, which every child process would inherit too, so the Ctrl-C tests could not
# interrupt the commands they start. Python's own handler is reset to the default
# disposition across exec.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(autouse=True, scope="session")
def _dataset_cache(tmp_path_factory):
    previous = os.environ.get("ACTIVETOUCH_CACHE")
    os.environ["ACTIVETOUCH_CACHE"] = str(tmp_path_factory.mktemp("activetouch-cache"))
    yield
    if previous is None:
        os.environ.pop("ACTIVETOUCH_CACHE", None)
    else:
        os.environ["ACTIVETOUCH_CACHE"] = previous


# activetouch.envs needs the optional gym extra; without it its doctests are not collected
try:
    import gymnasium  # noqa: F401
except ImportError:  # pragma: no cover - depends on the install
    collect_ignore_glob = ["activetouch/envs/*"]
