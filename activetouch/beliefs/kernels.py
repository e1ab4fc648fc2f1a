"""Compiled (numba) kernels of a two-axis :class:`~activetouch.beliefs.GridBelief`.

A grid belief's update, normalisation and agent-state summary are a dozen
NumPy calls on a few hundred doubles each, and at that size each call's
overhead is most of its cost. These kernels do the same arithmetic in one
compiled call each. They use NumPy's order of operations, so the results
are the same bit for bit:

- a sum over the whole belief, or over one of its rows, is NumPy's pairwise
  summation (:func:`pairwise_plan`);
- the sum over the first axis adds the rows one after another, as NumPy's
  reduction loop does;
- ``exp`` and ``log`` are the C library's, which NumPy also calls for float64
  on a CPU without AVX-512 (NumPy has its own vectorised versions on
  AVX-512).

:func:`grid_kernel` checks the kernels against NumPy before a belief uses
them: ``exp`` and ``log`` on a probe set, and every kernel on a random belief
of the shape. If anything differs, it returns ``None`` and the belief keeps
its NumPy code. The kernels are compiled once per machine
(``cache=True``, a few seconds) and imported only when a grid belief is
made, so that importing the library does not load numba. They run on the
calling thread and release the GIL, and they keep no state between calls,
so beliefs can be updated from several threads.

The pairwise summation and :func:`_argmax` are shared with the episode
engines' kernels (:mod:`activetouch.tasks.kernels`).
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np


def pairwise_plan(n: int) -> np.ndarray:
    """numpy's pairwise summation of ``n`` doubles as a postfix program for the kernel.

    numpy's ``pairwise_sum`` adds fewer than 8 terms in turn, up to 128 in
    eight interleaved partial sums, and splits more in two at a multiple of
    8 below the half, adding the halves' sums. The program lists that
    recursion's leaves and additions in order: a row ``(start, length)``
    with ``length > 0`` sums a leaf block, ``(0, 0)`` adds the two sums last
    computed.

    Examples
    --------
    >>> pairwise_plan(300).tolist()
    [[0, 72], [72, 72], [0, 0], [144, 72], [216, 84], [0, 0], [0, 0]]
    """
    program: list[tuple[int, int]] = []

    def visit(start: int, size: int) -> None:
        if size <= 128:
            program.append((start, size))
            return
        half = size // 2
        half -= half % 8
        visit(start, half)
        visit(start + half, size - half)
        program.append((0, 0))

    visit(0, int(n))
    return np.array(program, dtype=np.intp).reshape(-1, 2)


@numba.njit(cache=True, nogil=True)
def _leaf(b, start, n):  # pragma: no cover - compiled
    """numpy's ``pairwise_sum`` of ``b[start:start + n]``, ``n <= 128``: its leaf case."""
    if n < 8:
        total = -0.0
        for i in range(start, start + n):
            total += b[i]
        return total
    r0 = b[start]
    r1 = b[start + 1]
    r2 = b[start + 2]
    r3 = b[start + 3]
    r4 = b[start + 4]
    r5 = b[start + 5]
    r6 = b[start + 6]
    r7 = b[start + 7]
    blocks = n // 8
    for t in range(1, blocks):
        i = start + 8 * t
        r0 += b[i]
        r1 += b[i + 1]
        r2 += b[i + 2]
        r3 += b[i + 3]
        r4 += b[i + 4]
        r5 += b[i + 5]
        r6 += b[i + 6]
        r7 += b[i + 7]
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for i in range(start + 8 * blocks, start + n):
        total += b[i]
    return total


@numba.njit(cache=True, nogil=True)
def pairwise_sum(a, plan, stack):  # pragma: no cover - compiled
    """numpy's ``a.sum()`` of a contiguous 1-D array (``plan = pairwise_plan(a.size)``).

    ``stack`` is scratch space for the partial sums (one per plan row).
    """
    top = 0
    for op in range(plan.shape[0]):
        start, n = plan[op, 0], plan[op, 1]
        if n == 0:
            top -= 1
            stack[top - 1] = stack[top - 1] + stack[top]
        else:
            stack[top] = _leaf(a, start, n)
            top += 1
    return stack[0]


@numba.njit(cache=True, nogil=True)
def _argmax(a):  # pragma: no cover - compiled
    """``numpy.argmax`` of a 1-D array: the first maximum, or the first NaN."""
    best, top = 0, a[0]
    if top != top:
        return 0
    for i in range(1, a.size):
        v = a[i]
        if v > top:
            best, top = i, v
        elif v != v:
            return i
    return best


@numba.njit(cache=True, nogil=True)
def add_max(log, ll, out):  # pragma: no cover - compiled
    """``out[:] = log + ll`` and its maximum, NaN if any sum is NaN (``np.maximum.reduce``)."""
    a, b, o = log.ravel(), ll.ravel(), out.ravel()
    top = -np.inf
    nan = False
    for i in range(a.size):
        v = a[i] + b[i]
        o[i] = v
        if v > top:
            top = v
        elif v != v:
            nan = True
    return np.nan if nan else top


@numba.njit(cache=True, nogil=True)
def normalise(log, top, plan):  # pragma: no cover - compiled
    """``z = top + log(sum(exp(log - top)))``; ``log -= z`` if ``z`` is finite; returns ``z``.

    ``top`` is the belief's maximum (``GridBelief._logsumexp``); ``plan`` is
    :func:`pairwise_plan` of its size. Nothing changes when ``top`` is not
    finite (every cell impossible): the caller raises.
    """
    if not math.isfinite(top):
        return top
    a = log.ravel()
    e = np.empty(a.size)
    for i in range(a.size):
        e[i] = math.exp(a[i] - top)
    z = top + math.log(pairwise_sum(e, plan, np.empty(plan.shape[0])))
    if math.isfinite(z):
        for i in range(a.size):
            a[i] -= z
    return z


@numba.njit(cache=True, nogil=True)
def marginal_maps(log, top, plan_rows, plan_columns):  # pragma: no cover - compiled
    """Each axis's marginal MAP index and probability, as ``GridBelief.summary`` computes them.

    ``log`` has shape ``(n0, n1)`` and maximum ``top``; ``plan_rows`` and
    ``plan_columns`` are :func:`pairwise_plan` of ``n0`` and ``n1``.
    Returns ``(k0, p0, k1, p1)``: the first axis's MAP index and its
    marginal probability, then the second's.
    """
    n0, n1 = log.shape
    a = log.ravel()
    e = np.empty(a.size)
    for i in range(a.size):
        e[i] = math.exp(a[i] - top)
    stack = np.empty(max(plan_rows.shape[0], plan_columns.shape[0]))
    rows = np.empty(n0)
    for i in range(n0):
        rows[i] = pairwise_sum(e[i * n1 : (i + 1) * n1], plan_columns, stack)
    columns = e[:n1].copy()
    for i in range(1, n0):
        for j in range(n1):
            columns[j] += e[i * n1 + j]
    total = pairwise_sum(rows, plan_rows, stack)
    for i in range(n0):
        rows[i] = rows[i] / total
    total = pairwise_sum(columns, plan_columns, stack)
    for j in range(n1):
        columns[j] = columns[j] / total
    k0, k1 = _argmax(rows), _argmax(columns)
    return k0, rows[k0], k1, columns[k1]


class GridKernel:
    """The compiled operations of one two-axis shape, with their summation programs.

    Made by :func:`grid_kernel`, which checks them first; the plans are
    read-only, so one kernel serves every belief of its shape, in any thread.
    """

    def __init__(self, shape: tuple[int, int]) -> None:
        self.shape = shape
        self.plan = pairwise_plan(shape[0] * shape[1])
        self.plan_rows = pairwise_plan(shape[0])
        self.plan_columns = pairwise_plan(shape[1])

    def __reduce__(self) -> tuple[object, tuple[tuple[int, int]]]:
        # unpickled in another process (a Dask worker, perhaps another CPU): checked there
        return grid_kernel, (self.shape,)

    def add_max(self, log: np.ndarray, ll: np.ndarray, out: np.ndarray) -> float:
        """``out[:] = log + ll`` (C-contiguous, the kernel's shape); their maximum (NaN if any)."""
        return add_max(log, ll, out)

    def normalise(self, log: np.ndarray, top: float) -> float:
        """Normalise ``log`` (maximum ``top``) in place; the log normaliser ``z``."""
        return normalise(log, top, self.plan)

    def marginal_maps(self, log: np.ndarray, top: float) -> tuple[int, float, int, float]:
        """Both axes' marginal MAP indices and probabilities of a belief with maximum ``top``."""
        return marginal_maps(log, top, self.plan_rows, self.plan_columns)


def _numpy_matches(kernel: GridKernel) -> bool:
    """Whether ``kernel`` gives the bits of ``GridBelief``'s NumPy code on a random belief."""
    from activetouch.beliefs.grid import _amax, _logsumexp, _marginal_map

    rng = np.random.default_rng(0)
    shape = kernel.shape
    log = rng.normal(0.0, 3.0, shape)
    log.reshape(-1)[1::7] = -np.inf  # impossible cells, and at least one possible one
    ll = rng.normal(0.0, 5.0, shape)
    new = np.empty(shape)
    top = kernel.add_max(log, ll, new)
    expected = log + ll
    if not (np.array_equal(new, expected) and top == _amax(expected)):
        return False
    z = kernel.normalise(new, top)
    if not (math.isfinite(z) and np.array_equal(new, expected - _logsumexp(expected, top))):
        return False
    top = top - z
    e = np.exp(new - top)
    k0, p0, k1, p1 = kernel.marginal_maps(new, top)
    return (k0, p0) == _marginal_map(e, (1,)) and (k1, p1) == _marginal_map(e, (0,))


@functools.cache
def _exp_log_match() -> bool:
    """Whether the compiled ``exp`` and ``log`` are NumPy's on a probe set (see the module)."""
    rng = np.random.default_rng(1)
    x = np.concatenate([np.linspace(-750.0, 0.0, 30_001), -rng.exponential(20.0, 30_000)])
    s = np.concatenate([np.linspace(1.0, 2.0, 10_001), rng.uniform(1.0, 1e6, 30_000)])
    got_exp, got_log = np.empty_like(x), np.empty_like(s)
    _exp_log(x, s, got_exp, got_log)
    return bool(np.array_equal(got_exp, np.exp(x)) and np.array_equal(got_log, np.log(s)))


@numba.njit(cache=True, nogil=True)
def _exp_log(x, s, out_exp, out_log):  # pragma: no cover - compiled
    for i in range(x.size):
        out_exp[i] = math.exp(x[i])
    for i in range(s.size):
        out_log[i] = math.log(s[i])


@functools.cache
def grid_kernel(shape: tuple[int, ...]) -> GridKernel | None:
    """The checked kernel of a two-axis ``shape``, or ``None`` (then use NumPy).

    ``None`` for a shape of another number of axes, or with an axis of one
    cell, or when a kernel does not reproduce NumPy's bits here.

    Examples
    --------
    >>> kernel = grid_kernel((100, 5))
    >>> kernel is None or kernel.shape == (100, 5)
    True
    >>> grid_kernel((100,)) is None
    True
    """
    if len(shape) != 2 or min(shape) < 2 or not _exp_log_match():
        return None
    kernel = GridKernel((int(shape[0]), int(shape[1])))
    return kernel if _numpy_matches(kernel) else None
