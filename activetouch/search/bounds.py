"""Box bounds on the parameters being searched over."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike


class Bounds:
    """An axis-aligned box ``low <= theta <= high`` in parameter space.

    Parameters
    ----------
    low, high : array_like, shape (d,)
        Lower and upper limits of each parameter, finite, ``low < high``
        elementwise. Scalars give a 1-D box.

    Examples
    --------
    >>> b = Bounds([-5.0, 0.0], [10.0, 15.0])
    >>> b.dim, b.width.tolist()
    (2, [15.0, 15.0])
    >>> b.contains([[0.0, 15.0], [11.0, 1.0]]).tolist()
    [True, False]
    >>> Bounds([0.0], [0.0])
    Traceback (most recent call last):
    ...
    ValueError: bounds need low < high in every dimension; dimension 0 has low 0.0 >= high 0.0
    """

    __slots__ = ("high", "low")
    low: np.ndarray
    high: np.ndarray

    def __init__(self, low: ArrayLike, high: ArrayLike) -> None:
        lo = np.atleast_1d(np.asarray(low, dtype=float)).copy()
        hi = np.atleast_1d(np.asarray(high, dtype=float)).copy()
        if lo.ndim != 1 or hi.ndim != 1 or lo.shape != hi.shape or lo.size == 0:
            raise ValueError(
                f"bounds need low and high of the same shape (d,), got {lo.shape} and {hi.shape}"
            )
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ValueError(f"bounds must be finite, got low {lo.tolist()}, high {hi.tolist()}")
        bad = np.flatnonzero(lo >= hi)
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"bounds need low < high in every dimension; dimension {i} has "
                f"low {lo[i]} >= high {hi[i]}"
            )
        lo.setflags(write=False)
        hi.setflags(write=False)
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("Bounds are immutable")

    def __reduce__(self) -> tuple[type[Bounds], tuple[np.ndarray, np.ndarray]]:
        return (Bounds, (np.array(self.low), np.array(self.high)))

    @classmethod
    def from_pairs(cls, pairs: Sequence[Sequence[float]]) -> Bounds:
        """Bounds from ``[(low_0, high_0), (low_1, high_1), ...]`` (the SciPy layout)."""
        arr = np.asarray(pairs, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ValueError(f"expected a sequence of (low, high) pairs, got shape {arr.shape}")
        return cls(arr[:, 0], arr[:, 1])

    @property
    def dim(self) -> int:
        """Number of parameters ``d``."""
        return int(self.low.size)

    @property
    def width(self) -> np.ndarray:
        """``high - low``, shape (d,)."""
        return self.high - self.low

    @property
    def centre(self) -> np.ndarray:
        """Midpoint of the box, shape (d,)."""
        return 0.5 * (self.low + self.high)

    def contains(self, theta: ArrayLike) -> np.ndarray | bool:
        """Whether each point (last axis of length d) lies in the closed box."""
        x = self._points(theta)
        inside = np.all((x >= self.low) & (x <= self.high), axis=-1)
        return bool(inside) if inside.ndim == 0 else inside

    def clip(self, theta: ArrayLike) -> np.ndarray:
        """Points moved to the nearest point of the box."""
        return np.clip(self._points(theta), self.low, self.high)

    def to_unit(self, theta: ArrayLike) -> np.ndarray:
        """Affine map of the box onto the unit cube ``[0, 1]^d``."""
        return (self._points(theta) - self.low) / self.width

    def from_unit(self, u: ArrayLike) -> np.ndarray:
        """Inverse of :meth:`to_unit`, clipped so that rounding never leaves the box."""
        return self.clip(self.low + self.width * np.asarray(u, dtype=float))

    def to_json(self) -> dict[str, list[float]]:
        """A JSON-serialisable description (exact: floats round-trip through ``repr``)."""
        return {"low": self.low.tolist(), "high": self.high.tolist()}

    @classmethod
    def from_json(cls, data: dict[str, list[float]]) -> Bounds:
        """Inverse of :meth:`to_json`."""
        return cls(data["low"], data["high"])

    def _points(self, theta: ArrayLike) -> np.ndarray:
        x = np.asarray(theta, dtype=float)
        if x.shape[-1:] != (self.dim,):
            raise ValueError(f"expected points with {self.dim} coordinates, got shape {x.shape}")
        return x

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Bounds):
            return NotImplemented
        return np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high)

    def __hash__(self) -> int:
        return hash((self.low.tobytes(), self.high.tobytes()))

    def __repr__(self) -> str:
        return f"Bounds(low={self.low.tolist()}, high={self.high.tolist()})"
