"""Progress on the terminal: labelled trial bars with an overall ETA, and long single steps."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from pathlib import Path

from tqdm.auto import tqdm


class RunsProgress:
    """One bar over every trial of every run: "run 2/3", trials done, overall ETA.

    Parameters
    ----------
    runs, trials : int
        Runs and trials per run.
    enabled : bool
        False: nothing is shown (every method is a no-op).

    Examples
    --------
    >>> p = RunsProgress(runs=2, trials=3, enabled=False)
    >>> p.start(1); p.trials(1, 2); p.done
    2
    >>> p.close()
    """

    def __init__(self, runs: int, trials: int, enabled: bool = True) -> None:
        self.runs = runs
        self._counts: dict[int, int] = {}
        self._read: dict[Path, tuple[int, int]] = {}  # log -> (bytes read, lines seen)
        self._bar = tqdm(total=runs * trials, unit="trial", disable=not enabled, desc="learning")

    @property
    def done(self) -> int:
        """Trials done over all runs."""
        return sum(self._counts.values())

    def start(self, run: int) -> None:
        """Label the bar with the run now going (in-process runs: one at a time)."""
        self._bar.set_description(f"run {run + 1}/{self.runs}", refresh=False)
        self._bar.set_postfix_str("", refresh=True)

    def trials(self, run: int, done: int) -> None:
        """Run ``run`` has ``done`` trials."""
        before = self.done
        self._counts[run] = done
        self._bar.update(self.done - before)

    def runs_done(self, finished: int) -> None:
        """Label the bar with the runs finished (parallel runs)."""
        self._bar.set_description(f"{finished}/{self.runs} runs done")

    def stage(self, text: str) -> None:
        """Say what the current run does now (e.g. its fresh-episode evaluation)."""
        self._bar.set_postfix_str(text)

    def watch_logs(self, logs: dict[int, Path]) -> None:
        """Count the trials in the runs' logs (runs in other processes write them)."""
        for run, path in logs.items():
            self.trials(run, max(0, self._lines(path) - 1))

    def _lines(self, path: Path) -> int:
        offset, lines = self._read.get(path, (0, 0))
        try:
            with open(path, "rb") as fh:
                fh.seek(offset)
                new = fh.read()
        except FileNotFoundError:
            return 0
        self._read[path] = (offset + len(new), lines + new.count(b"\n"))
        return self._read[path][1]

    def close(self) -> None:
        """Remove the bar."""
        self._bar.close()


@contextlib.contextmanager
def working(label: str, enabled: bool = True, every: float = 1.0) -> Iterator[None]:
    """Show ``label`` with the time elapsed, refreshed every ``every`` s, while a step runs.

    For one long vectorised step (a brute-force surface) that cannot report
    its own progress without changing its random numbers.

    Examples
    --------
    >>> with working("sum", enabled=False):
    ...     total = sum(range(10))
    """
    bar = tqdm(total=None, desc=label, bar_format="{desc}: {elapsed}", disable=not enabled)
    stop = threading.Event()

    def tick() -> None:
        while not stop.wait(every):
            bar.refresh()

    ticker = threading.Thread(target=tick, daemon=True)
    if enabled:
        ticker.start()
    try:
        yield
    finally:
        stop.set()
        if enabled:
            ticker.join()
        bar.close()
