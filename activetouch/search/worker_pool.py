"""A local process pool that stops when asked and never outlives the process that made it."""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor

_PR_SET_PDEATHSIG = 1


class WorkerPool(ProcessPoolExecutor):
    """A ``ProcessPoolExecutor`` (spawned workers) for ``optimise`` and ``learn``.

    Its workers ignore Ctrl-C (the process that owns the pool decides what
    an interrupt means, and calls :meth:`terminate`) and end when that
    process ends, even by ``kill -9``: on Linux the kernel sends them
    SIGTERM (``PR_SET_PDEATHSIG``); elsewhere each worker checks its parent
    once a second.

    Parameters
    ----------
    workers : int
        Worker processes, >= 1.

    Examples
    --------
    >>> pool = WorkerPool(1)
    >>> pool.submit(pow, 2, 10).result()
    1024
    >>> pool.terminate()
    """

    def __init__(self, workers: int) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
        super().__init__(
            workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_follow_parent,
            initargs=(os.getpid(),),
        )

    def terminate(self) -> None:
        """Cancel the work not started and stop the workers now (work in progress is lost)."""
        processes = list((getattr(self, "_processes", None) or {}).values())
        self.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(10)


def _follow_parent(parent: int) -> None:
    """Worker initialiser: ignore SIGINT, and die with the parent process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0) == 0:
            if os.getppid() != parent:  # the parent died before prctl took effect
                os._exit(1)
            return
    threading.Thread(target=_watch, args=(parent,), daemon=True).start()


def _watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)
