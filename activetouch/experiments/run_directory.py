"""A run directory: its configuration, written atomically, and held by one process at a time.

A learning run keeps everything in one directory (``config.json``, one
trial log per run, ``summary.json``, plots). Two processes writing the same
directory would interleave their trials and ruin the logs for good, so a
process holds the directory through an OS lock on ``.lock`` (released by
the kernel when the process ends, however it ends). The directory is
created with its ``config.json`` in one rename, so a kill at any moment
leaves either no directory or one that resumes.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from activetouch.errors import RunDirectoryBusy, RunDirectoryError
from activetouch.search.trial_log import config_differences

CONFIG = "config.json"
LOCK = ".lock"


def write_atomically(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and a rename.

    A reader (or a process killed mid-write) sees the old file or the new
    one, never a part of either.

    Examples
    --------
    >>> d = Path(tempfile.mkdtemp())
    >>> write_atomically(d / "a.json", "{}").read_text(), sorted(p.name for p in d.iterdir())
    ('{}', ['a.json'])
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def check_output_directory(path: str | os.PathLike) -> Path:
    """Refuse a path that cannot become a directory here, before anything is written.

    Raises :class:`~activetouch.errors.RunDirectoryError` when ``path`` or a
    parent is a file, and :class:`PermissionError` when the nearest existing
    parent is not writable.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise RunDirectoryError(f"{path} is a file, not a directory")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise RunDirectoryError(f"cannot make directory {path}: {existing} is a file")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise PermissionError(errno.EACCES, f"cannot write to {existing}", str(path))
    return path


class RunDirectory:
    """The directory of a learning run.

    Parameters
    ----------
    path : str or Path
        The directory (it need not exist yet).

    Examples
    --------
    >>> d = RunDirectory(Path(tempfile.mkdtemp()) / "run")
    >>> with d.hold({"seed": 0}):
    ...     d.read_config()
    {'seed': 0}
    >>> with d.hold({"seed": 1}):  # doctest: +ELLIPSIS
    ...     pass
    Traceback (most recent call last):
    ...
    activetouch.errors.RunDirectoryError: ... seed (directory: 0, given: 1); ...
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)

    @property
    def config_path(self) -> Path:
        """``config.json`` of the directory."""
        return self.path / CONFIG

    def read_config(self) -> dict[str, Any] | None:
        """The recorded configuration, or None if there is none; corrupt ones name the file."""
        try:
            text = self.config_path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        try:
            config = json.loads(text)
        except json.JSONDecodeError as exc:
            raise RunDirectoryError(f"{self.config_path} is corrupt: {exc}") from None
        if not isinstance(config, dict):
            raise RunDirectoryError(f"{self.config_path} is corrupt: not a JSON object")
        return config

    @contextlib.contextmanager
    def hold(self, config: Mapping[str, Any]) -> Iterator[RunDirectory]:
        """Create the directory with ``config`` (or check it against its own), locked.

        The lock is held until the ``with`` block ends; a second process gets
        :class:`~activetouch.errors.RunDirectoryBusy` at once. A directory of
        another configuration raises
        :class:`~activetouch.errors.RunDirectoryError` naming the keys that
        differ; nothing is written then.
        """
        check_output_directory(self.path)
        text = json.dumps(dict(config), indent=2, sort_keys=True)
        self._create(text)
        with self._lock():
            previous = self.read_config()
            if previous is None:
                write_atomically(self.config_path, text)
            elif previous != json.loads(text):
                raise RunDirectoryError(
                    f"{self.path} holds a run with a different configuration: "
                    f"{config_differences(previous, json.loads(text))}; use a new --out "
                    "directory or --resume it"
                )
            yield self

    def _create(self, config_text: str) -> None:
        """Make the directory and its config in one rename (a no-op if it exists)."""
        if self.path.exists():
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            staging = Path(tempfile.mkdtemp(dir=self.path.parent, prefix=f".{self.path.name}."))
        except OSError as exc:
            raise RunDirectoryError(
                f"cannot write to output directory {self.path}: {exc.strerror or exc}"
            ) from None
        try:
            write_atomically(staging / CONFIG, config_text)
            os.rename(staging, self.path)
        except OSError as exc:
            if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                raise
        finally:
            shutil.rmtree(staging, ignore_errors=True)

    @contextlib.contextmanager
    def _lock(self) -> Iterator[None]:
        # the lock file is never written: a failed call leaves every file as it was
        with open(self.path / LOCK, "a", encoding="utf-8") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise RunDirectoryBusy(
                    f"{self.path} is in use by another process; one process at a time may "
                    "run in a directory: wait for it to finish, or stop it first"
                ) from None
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)


def load_config(directory: str | os.PathLike) -> dict[str, Any]:
    """The configuration a run directory was started with (for ``--resume``).

    Raises :class:`~activetouch.errors.RunDirectoryError` when there is no
    directory or no ``config.json`` in it, or the file is corrupt.
    """
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise RunDirectoryError(f"{directory} is a file, not a run directory")
    config = RunDirectory(directory).read_config()
    if config is None:
        raise RunDirectoryError(
            f"{directory} has no config.json: it is not a learning run (nothing to resume)"
        )
    return config
