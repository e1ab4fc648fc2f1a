"""The append-only JSON-lines trial log that a search resumes from after a crash."""

from __future__ import annotations

import json
import os
import re
import warnings
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from activetouch.errors import ActiveTouchError

LOG_FORMAT = "activetouch.search.trial-log"
LOG_VERSION = 1
#: Header fields that must match for a log to be continued.
IDENTITY = ("format", "version", "optimiser", "initial_state", "seed", "samples", "objective")
#: Identity fields that older logs may lack: checked only when both headers have them.
OPTIONAL_IDENTITY = ("objective",)
_RECORD_KEYS = ("trial", "thetas", "returns", "state")


class TrialLogError(ActiveTouchError, ValueError):
    """A trial log that cannot be continued: corrupt, out of sequence or of another run."""


class TrialLogWarning(UserWarning):
    """An incomplete last line (a crash mid-write) was found and set aside."""


class TrialLog:
    """An append-only JSON-lines file: a header line, then one line per trial.

    The header identifies the run (optimiser configuration and initial
    state, seed, samples per candidate, and the objective's description:
    a log is never continued on another objective); each trial line holds the trial
    index, candidates, per-sample returns, seeds, timing and the optimiser's
    state after ``tell``. Lines are written whole and flushed, so a crash
    can only leave the *last* line incomplete: :meth:`open` warns about such
    a line (naming the file and line), moves its bytes to ``<path>.corrupt``
    and truncates the log back to the last complete line. Damage anywhere
    else raises :class:`TrialLogError`; it is never silently merged. Floats
    round-trip exactly; non-finite ones (possible only in an optimiser's
    state) use Python's ``NaN``/``Infinity`` extension of JSON.

    Parameters
    ----------
    path : str or Path
        The log file; created (with its directory) if missing.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "run.jsonl"
    >>> header = {"optimiser": {}, "initial_state": "ab", "seed": 0, "samples": 1}
    >>> with TrialLog(path) as log:
    ...     log.open(header)
    ...     log.append({"trial": 0, "thetas": [[0.5]], "returns": [[1.0]], "state": {}})
    []
    >>> with TrialLog(path) as log:
    ...     [r["trial"] for r in log.open(header)]
    [0]
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._file: IO[str] | None = None
        self._next_trial = 0

    def read(self) -> tuple[dict[str, Any] | None, list[dict[str, Any]], int]:
        """Parse the log without changing it.

        Returns
        -------
        header : dict or None
            The header line, or None for a missing or empty file.
        records : list of dict
            The complete trial lines, in order.
        good_bytes : int
            Length of the valid prefix of the file; anything after it is an
            incomplete last line (reported with a :class:`TrialLogWarning`).
        """
        if not self.path.exists():
            return None, [], 0
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        # Every complete line ends in a newline, so the last piece is b"" unless a
        # write was cut short.
        complete, tail = lines[:-1], lines[-1]
        parsed: list[dict[str, Any]] = []
        good = 0
        for number, raw in enumerate(complete, start=1):
            try:
                item = json.loads(raw)
                if not isinstance(item, dict):
                    raise ValueError("not a JSON object")
            except ValueError as exc:
                if number == len(complete) and not tail:
                    self._warn_tail(number, len(raw) + 1, f"it is not valid JSON ({exc})")
                    break
                raise TrialLogError(
                    f"{self.path}: line {number} is corrupt ({exc}); only the last line of a "
                    "trial log can be incomplete, so this log cannot be resumed"
                ) from exc
            parsed.append(item)
            good += len(raw) + 1
        else:
            if tail:
                self._warn_tail(len(complete) + 1, len(tail), "it has no end of line")
        if not parsed:
            return None, [], good
        header, records = parsed[0], parsed[1:]
        if header.get("format") != LOG_FORMAT:
            raise TrialLogError(f"{self.path}: line 1 is not an activetouch trial-log header")
        for number, rec in enumerate(records, start=2):
            missing = [k for k in _RECORD_KEYS if k not in rec]
            if missing:
                raise TrialLogError(f"{self.path}: line {number} lacks {', '.join(missing)}")
            if rec["trial"] != number - 2:
                raise TrialLogError(
                    f"{self.path}: line {number} holds trial {rec['trial']}, expected "
                    f"{number - 2}; trials must be logged once each, in order"
                )
        return header, records, good

    def _warn_tail(self, line: int, size: int, why: str) -> None:
        warnings.warn(
            f"{self.path}: line {line} is incomplete ({size} bytes; {why}), most likely "
            "from a crash while it was written; it is skipped and that trial will be rerun",
            TrialLogWarning,
            stacklevel=4,
        )

    def check(self, header: dict[str, Any]) -> int:
        """How many trials the log holds, if ``header`` may continue it; writes nothing.

        Raises :class:`TrialLogError` as :meth:`open` would (an incomplete
        last line is not an error: :meth:`open` sets it aside).
        """
        header = {"format": LOG_FORMAT, "version": LOG_VERSION, **header}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TrialLogWarning)
            old, records, _ = self.read()
        if old is not None:
            _check_same_run(self.path, old, header)
        return len(records)

    def open(self, header: dict[str, Any]) -> list[dict[str, Any]]:
        """Start the log, or continue it if its header matches ``header``.

        ``header`` needs the :data:`IDENTITY` fields (``format`` and
        ``version`` are filled in). Returns the trial records already in the
        log (empty for a new log).
        """
        header = {"format": LOG_FORMAT, "version": LOG_VERSION, **header}
        old, records, good = self.read()
        if old is not None:
            _check_same_run(self.path, old, header)
        size = self.path.stat().st_size if self.path.exists() else 0
        if good < size:
            with open(self.path, "rb") as f:
                f.seek(good)
                tail = f.read()
            with open(self.path.with_name(self.path.name + ".corrupt"), "ab") as f:
                f.write(tail)
            os.truncate(self.path, good)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "a", encoding="utf-8")
        if old is None:
            self._write(header)
        self._next_trial = len(records)
        return records

    def append(self, record: dict[str, Any]) -> None:
        """Write one trial record (it must carry the next trial index)."""
        if self._file is None:
            raise TrialLogError(f"{self.path}: open() the log before appending")
        if record.get("trial") != self._next_trial:
            raise TrialLogError(
                f"{self.path}: expected trial {self._next_trial}, got {record.get('trial')}"
            )
        self._write(record)
        self._next_trial += 1

    def _write(self, item: dict[str, Any]) -> None:
        self._file.write(json.dumps(item, separators=(",", ":")) + "\n")
        self._file.flush()

    def close(self) -> None:
        """Close the file (appending needs :meth:`open` again)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> TrialLog:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _check_same_run(path: Path, old: dict[str, Any], new: dict[str, Any]) -> None:
    diffs = [
        key
        for key in IDENTITY
        if not (key in OPTIONAL_IDENTITY and (key not in old or key not in new))
        and _comparable(old.get(key)) != _comparable(new.get(key))
    ]
    if diffs:
        detail = config_differences(
            {k: _comparable(old.get(k)) for k in diffs},
            {k: _comparable(new.get(k)) for k in diffs},
            names=("log", "this run"),
        )
        raise TrialLogError(
            f"{path} was written by a different run configuration ({detail}); "
            "use a new log file, or the objective, optimiser, seed and samples of that run"
        )


def _comparable(value: Any) -> Any:
    """A header value without memory addresses (``<function f at 0x7f..>`` differs per process)."""
    return re.sub(r" at 0x[0-9a-fA-F]+", "", value) if isinstance(value, str) else value


def config_differences(
    old: Mapping[str, Any],
    new: Mapping[str, Any],
    limit: int = 40,
    names: tuple[str, str] = ("directory", "given"),
) -> str:
    """The keys in which two configurations differ, with short values (nested keys dotted).

    Examples
    --------
    >>> config_differences({"seed": 0, "options": {"kappa": 2}}, {"seed": 0, "options": {}})
    'options.kappa (directory: 2, given: absent)'
    """

    def short(value: Any) -> str:
        text = "absent" if value is _ABSENT else json.dumps(value, sort_keys=True)
        return text if len(text) <= limit else text[: limit - 3] + "..."

    parts = []
    for key, a, b in _differences(old, new, ""):
        parts.append(f"{key} ({names[0]}: {short(a)}, {names[1]}: {short(b)})")
    return "; ".join(parts)


_ABSENT = object()


def _differences(old: Mapping, new: Mapping, prefix: str) -> Iterator[tuple[str, Any, Any]]:
    for key in [*old, *(k for k in new if k not in old)]:
        a, b = old.get(key, _ABSENT), new.get(key, _ABSENT)
        if isinstance(a, Mapping) and isinstance(b, Mapping):
            yield from _differences(a, b, f"{prefix}{key}.")
        elif a != b:
            yield f"{prefix}{key}", a, b
