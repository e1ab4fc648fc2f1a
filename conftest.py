"""Shared test set-up: a session-wide dataset cache, so the user's cache is never touched,
and where the shared data are (``ACTIVETOUCH_SHARED``, else ``../shared`` beside the project)."""

import os
import signal
from pathlib import Path

import pytest
from _pytest.doctest import DoctestItem

ROOT = Path(__file__).resolve().parent
#: How the docs and doctests name the shared data: relative to the project root.
SHARED_PREFIX = "../shared/"


def shared_dir() -> Path:
    """The shared data folder: ``$ACTIVETOUCH_SHARED``, else ``../shared`` beside the project."""
    return Path(os.environ.get("ACTIVETOUCH_SHARED", ROOT.parent / "shared")).resolve()


def shared_path(*parts: str) -> Path:
    """A path inside the shared folder; the test is skipped if it is not there."""
    path = shared_dir().joinpath(*parts)
    if not path.exists():
        pytest.skip(
            f"the shared data are not at {path} "
            "(../shared from the project root, or set ACTIVETOUCH_SHARED)"
        )
    return path


def run_beside_shared(work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Make ``work`` the current folder, with ``../shared`` linked to the shared data."""
    work.mkdir(parents=True, exist_ok=True)
    link = work.parent / "shared"
    if shared_dir().is_dir() and not link.exists():
        link.symlink_to(shared_dir())
    monkeypatch.chdir(work)


@pytest.fixture(autouse=True)
def _doctests_see_the_shared_data(request, tmp_path, monkeypatch):
    """A doctest that reads ``../shared/...`` runs where that resolves, or is skipped."""
    item = request.node
    if not isinstance(item, DoctestItem) or item.dtest is None:
        return
    needs = [e.source for e in item.dtest.examples if SHARED_PREFIX in e.source]
    if not needs:
        return
    for source in needs:
        name = source.split(SHARED_PREFIX, 1)[1].split('"')[0].split("'")[0]
        shared_path(name)
    run_beside_shared(tmp_path / "work", monkeypatch)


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


@pytest.fixture
def shared_data():
    """``shared_data(*parts)``: a path in the shared folder, or the test is skipped."""
    return shared_path


@pytest.fixture
def real_tactip():
    """The folder of real TacTip recordings; the test is skipped without it."""
    return shared_path("data", "real-tactip")


@pytest.fixture
def beside_shared(monkeypatch):
    """``beside_shared(work)``: chdir to ``work``, where ``../shared`` is the shared folder."""
    return lambda work: run_beside_shared(work, monkeypatch)


# activetouch.envs needs the optional gym extra; without it its doctests are not collected
try:
    import gymnasium  # noqa: F401
except ImportError:  # pragma: no cover - depends on the install
    collect_ignore_glob = ["activetouch/envs/*"]
