"""The thread limits the library's numerics run under: BLAS/OpenMP pools and torch.

Results are reproducible from a seed whatever the thread settings of the
environment (``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``...): the hot
paths (the command line, :func:`~activetouch.search.optimise`,
:func:`~activetouch.experiments.learn`, Bayesian optimisation's fits and
the neural observation model's training) run inside :func:`limited_threads`,
which limits every BLAS and OpenMP library loaded in the process through
threadpoolctl and torch's intra-op threads through ``torch.set_num_threads``,
and restores both afterwards. A worker process of a parallel run (the
workers are the parallelism) keeps one thread for good
(:func:`one_thread_in_workers`).

One thread is also the fastest setting here: the simulator's and the GP's
matrices are small, and BLAS threads fighting over a small machine's cores
make them many times slower under load.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator

from threadpoolctl import ThreadpoolController, threadpool_limits

_worker_limited = False
# the BLAS/OpenMP libraries found by the last scan, and how many modules were imported then:
# a scan costs milliseconds, and new libraries come only with new imports
_pools: ThreadpoolController | None = None
_pools_scanned_at = -1


def _loaded_pools() -> ThreadpoolController:
    global _pools, _pools_scanned_at
    if _pools is None or len(sys.modules) != _pools_scanned_at:
        _pools, _pools_scanned_at = ThreadpoolController(), len(sys.modules)
    return _pools


@contextlib.contextmanager
def limited_threads(threads: int = 1) -> Iterator[None]:
    """Run the block with ``threads`` BLAS/OpenMP and torch threads; restore them afterwards.

    The BLAS and OpenMP libraries are those loaded when the block starts (a
    nested block limits those loaded since); torch is limited if it has been
    imported.

    Parameters
    ----------
    threads : int
        Threads per pool (>= 1).

    Examples
    --------
    >>> import numpy as np
    >>> with limited_threads(1):
    ...     product = np.ones((50, 50)) @ np.ones((50, 50))
    >>> float(product[0, 0])
    50.0
    """
    if isinstance(threads, bool) or int(threads) != threads or threads < 1:
        raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
    threads = int(threads)
    torch = sys.modules.get("torch")
    old_torch = torch.get_num_threads() if torch is not None else threads
    with _loaded_pools().limit(limits=threads):
        if torch is not None and old_torch != threads:
            torch.set_num_threads(threads)
        try:
            yield
        finally:
            if torch is not None and old_torch != threads:
                torch.set_num_threads(old_torch)


def one_thread_in_workers() -> None:
    """In a worker process of a parallel run, limit BLAS, OpenMP and torch to one thread for good.

    Does nothing in the main process (which :func:`limited_threads` limits
    around each hot path instead).
    """
    # imported here: multiprocessing loads socket, which a task's imports must leave out
    import multiprocessing

    global _worker_limited
    if multiprocessing.parent_process() is None:
        return
    if not _worker_limited:
        threadpool_limits(limits=1)
        _worker_limited = True
    torch = sys.modules.get("torch")
    if torch is None:
        os.environ.setdefault("OMP_NUM_THREADS", "1")  # read when torch is imported
    elif torch.get_num_threads() != 1:
        torch.set_num_threads(1)
