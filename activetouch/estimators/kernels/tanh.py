"""``tanh(h + bias)`` in place, compiled, equal bit for bit to NumPy's ``np.tanh``.

On x86-64 with AVX2 and FMA (and on AVX-512), NumPy's float64 ``tanh`` is
not the C library's: it is a vectorised port of Intel's SVML that splits
``|x|`` into 16 intervals by its exponent bits and evaluates, on each, a
degree-16 polynomial in ``|x| - b`` by Horner's rule with fused
multiply-adds, from a table of 16 x 18 coefficients (NumPy's
``loops_hyperbolic`` dispatch source). :func:`add_tanh` evaluates the same
operations in the same order: every step is an IEEE-754 operation
(subtraction, FMA, bit masks), each correctly rounded, so given the same
coefficients the results are the same bits for every input. It is faster
because it runs one element at a time without NumPy's table shuffles (about
5 ns instead of 14 ns a value on the 2-core AMD EPYC of docs/benchmarks.md)
and fuses the bias addition that precedes it.

The coefficients are not copied here: they are read from the NumPy build
that is loaded (its ``_multiarray_umath`` extension), so they are always
that build's, and the kernel is used only after it has reproduced
``np.tanh`` on every one of a probe set of inputs spanning all 16 intervals,
the saturated range and the special values. Where that check fails (another
NumPy, a CPU without FMA on which NumPy calls the C library, a table not
found), :func:`add_tanh` uses ``np.tanh`` itself: the result is then the
same by construction, only slower.

The kernel is compiled once per machine (``cache=True``, about 2 s) and runs
on the calling thread (no ``parallel``).
"""

from __future__ import annotations

import importlib
from pathlib import Path

import numba
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

_INTERVALS = 16
_ROWS = 18  # per interval: the offset b, then the coefficients c0..c16
_OFFSETS = np.array(
    [
        *(0.0, 0.21875, 0.3125, 0.4375, 0.625, 0.875, 1.25, 1.75),
        *(2.5, 3.5, 5.0, 7.0, 10.0, 14.0, 20.0, 0.0),
    ]
)
"""NumPy's table's first row, ``b`` per interval, by which the table is found."""


@intrinsic
def _fma(typingctx, a, b, c):  # pragma: no cover - compiled
    """``a * b + c`` rounded once (``llvm.fma``: exact on every target)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(d, [d, d, d]), "llvm.fma.f64"
        )
        return builder.call(fn, args)

    return sig, codegen


@intrinsic
def _bits(typingctx, x):  # pragma: no cover - compiled
    """The IEEE-754 bits of a float64, as an int64."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _float(typingctx, x):  # pragma: no cover - compiled
    """The float64 with these bits."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


@numba.njit(cache=True, nogil=True)
def _add_tanh(h, bias, table):  # pragma: no cover - compiled
    """``h[i, j] = tanh(h[i, j] + bias[j])`` in place, in NumPy's SVML order.

    ``table`` holds per interval ``b, c0, ..., c16`` (18 values). The
    interval index is the exponent and top mantissa bit of ``|x|`` above
    0.125, clamped to 0..15 (interval 15 returns 1 for ``|x| >= 2^6``
    through zero coefficients; ``|x| > 2^1023``, infinities and NaN are
    handled by the masks, as in NumPy).
    """
    rows, width = h.shape
    for i in range(rows):
        for j in range(width):
            v = h[i, j] + bias[j]
            bits = _bits(v)
            high = bits & 0x7FF8000000000000
            o = (min(max((high >> 32) - 0x3FC00000, 0), 0x780000) >> 19) * 18
            y = abs(v) - table[o]
            r = _fma(table[o + 17], y, table[o + 16])
            r = _fma(r, y, table[o + 15])
            r = _fma(r, y, table[o + 14])
            r = _fma(r, y, table[o + 13])
            r = _fma(r, y, table[o + 12])
            r = _fma(r, y, table[o + 11])
            r = _fma(r, y, table[o + 10])
            r = _fma(r, y, table[o + 9])
            r = _fma(r, y, table[o + 8])
            r = _fma(r, y, table[o + 7])
            r = _fma(r, y, table[o + 6])
            r = _fma(r, y, table[o + 5])
            r = _fma(r, y, table[o + 4])
            r = _fma(r, y, table[o + 3])
            r = _fma(r, y, table[o + 2])
            r = _fma(r, y, table[o + 1])
            if high > 0x7FE0000000000000:  # |x| >= 2^1023, inf or NaN
                r = 1.0
            r = _float(_bits(r) | (bits & -0x8000000000000000))  # NumPy ORs in the sign
            h[i, j] = r if v == v else np.nan


def probe_inputs() -> np.ndarray:
    """Inputs on which the kernel must reproduce ``np.tanh``: ``(1, m)`` float64.

    Both signs of a log-spaced sweep from 1e-300 to 1e300 (every interval
    and the saturated range, several hundred values per interval where it
    matters), of a dense sweep of [-25, 25], the interval edges and their
    neighbours, zeros, infinities, NaN and subnormals.
    """
    sweep = np.concatenate(
        [np.geomspace(1e-300, 1e300, 4000), np.geomspace(1e-3, 30.0, 8000), _OFFSETS]
    )
    # intervals change at 2^e and 1.5 * 2^e (the exponent and the top mantissa bit)
    edges = np.array([m * 2.0**e for e in range(-4, 8) for m in (1.0, 1.5)])
    near = np.concatenate([np.nextafter(edges, 0), edges, np.nextafter(edges, np.inf)])
    special = np.array([0.0, 5e-324, 2.2e-308, 22.0, 1.7e308, np.inf, np.nan])
    x = np.concatenate([sweep, near, special])
    return np.concatenate([x, -x])[None, :]


def _find_table() -> np.ndarray | None:
    """NumPy's coefficient table, as ``(16 * 18,)`` per interval, if it reproduces ``np.tanh``."""
    try:
        umath = importlib.import_module("numpy._core._multiarray_umath")
    except ImportError:  # NumPy 1.x
        umath = importlib.import_module("numpy.core._multiarray_umath")
    try:
        data = Path(umath.__file__ or "").read_bytes()
    except OSError:
        return None
    x = probe_inputs()
    expected = np.tanh(x)
    key = _OFFSETS.tobytes()
    at = data.find(key)
    while at >= 0:
        if at + _ROWS * _INTERVALS * 8 <= len(data):
            rows = np.frombuffer(data, np.float64, _ROWS * _INTERVALS, at)
            table = rows.reshape(_ROWS, _INTERVALS).T.copy().ravel()
            got = x.copy()
            _add_tanh(got, np.full(x.shape[1], -0.0), table)  # x + -0.0 is x, even -0.0
            if got.tobytes() == expected.tobytes():
                return table
        at = data.find(key, at + 1)
    return None


_table: list[np.ndarray | None] = []  # found once per process


def compiled_table() -> np.ndarray | None:
    """The verified table the kernel uses, or ``None`` if ``np.tanh`` is used instead."""
    if not _table:
        _table.append(_find_table())
    return _table[0]


def add_tanh(h: np.ndarray, bias: np.ndarray) -> None:
    """``h[:] = np.tanh(h + bias)`` in place, bit for bit, compiled where verified.

    Parameters
    ----------
    h : ndarray, shape (n, H)
        C-contiguous float64, overwritten.
    bias : ndarray, shape (H,)
        float64.

    Examples
    --------
    >>> h = np.array([[0.1, -2.0], [30.0, 0.0]])
    >>> expected = np.tanh(h + [0.5, 1.0])
    >>> add_tanh(h, np.array([0.5, 1.0]))
    >>> bool(np.array_equal(h, expected))
    True
    """
    table = compiled_table()
    if table is None or not h.flags.c_contiguous or h.ndim != 2 or h.dtype != np.float64:
        h += bias
        np.tanh(h, out=h)
    else:
        _add_tanh(h, np.ascontiguousarray(bias, dtype=np.float64), table)
