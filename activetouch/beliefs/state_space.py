"""State spaces for continuous beliefs: named discrete and continuous variables."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class DiscreteVariable:
    """A state variable that takes one of a few values (e.g. an object id).

    Parameters
    ----------
    name : str
        Variable name, e.g. ``"object"``.
    values : array_like, shape (k,)
        The values it can take (class ids as floats), strictly increasing.

    Examples
    --------
    >>> DiscreteVariable("object", [0, 1, 2]).index_of(np.array([2.0, 0.0]))
    array([2, 0])
    """

    name: str
    values: np.ndarray = field(compare=False)

    def __post_init__(self) -> None:
        values = np.asarray(self.values, dtype=float)
        if values.ndim != 1 or values.size == 0:
            raise ValueError(f"variable {self.name!r}: values must be a non-empty 1-D array")
        if not np.all(np.isfinite(values)):
            raise ValueError(f"variable {self.name!r}: values must be finite")
        if np.any(np.diff(values) <= 0):
            raise ValueError(f"variable {self.name!r}: values must be strictly increasing")
        values.setflags(write=False)
        object.__setattr__(self, "values", values)

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, DiscreteVariable)
            and other.name == self.name
            and np.array_equal(other.values, self.values)
        )

    def __hash__(self) -> int:
        return hash((self.name, self.values.tobytes()))

    def index_of(self, x: ArrayLike) -> np.ndarray:
        """Index into :attr:`values` of each value of ``x``; ``ValueError`` for any other value."""
        x = np.asarray(x, dtype=float)
        idx = np.searchsorted(self.values, x)  # >= 0; np.clip costs more than the search here
        np.minimum(idx, self.values.size - 1, out=idx)
        bad = self.values[idx] != x
        if bad.any():
            raise ValueError(
                f"variable {self.name!r} takes the values {self.values.tolist()}; "
                f"got {x[bad][:5].tolist()}"
            )
        return idx


@dataclass(frozen=True)
class ContinuousVariable:
    """A real-valued state variable with a range (e.g. a position in mm or an angle in degrees).

    Parameters
    ----------
    name : str
        Variable name, e.g. ``"position"`` (mm) or ``"angle"`` (degrees).
    low, high : float
        The range, ``low < high``, in the variable's units. A particle filter
        respawns particles uniformly over it and a Kalman filter's default
        prior matches its mean and variance. States may leave a non-periodic
        range (a move can carry them out); a periodic one wraps into
        ``[low, high)``.
    resolution : float
        Width of the interval, centred on an estimate, whose posterior mass is
        reported as the estimate's probability in an
        :class:`~activetouch.beliefs.AgentState`: the continuous counterpart
        of a grid cell (the dissertation's grids: 0.4 mm positions,
        10 degree angles).
    periodic : bool
        Whether the variable wraps around with period ``high - low`` (angles).

    Examples
    --------
    >>> angle = ContinuousVariable("angle", 0.0, 360.0, resolution=10.0, periodic=True)
    >>> angle.wrap(np.array([-10.0, 370.0]))
    array([350.,  10.])
    """

    name: str
    low: float
    high: float
    resolution: float
    periodic: bool = False

    def __post_init__(self) -> None:
        low, high, res = float(self.low), float(self.high), float(self.resolution)
        if not (np.isfinite(low) and np.isfinite(high)) or low >= high:
            raise ValueError(f"variable {self.name!r}: need finite low < high, got {low}, {high}")
        if not (np.isfinite(res) and res > 0):
            raise ValueError(f"variable {self.name!r}: resolution must be > 0, got {res}")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)
        object.__setattr__(self, "resolution", res)
        object.__setattr__(self, "periodic", bool(self.periodic))

    @property
    def period(self) -> float:
        """``high - low``: the period of a periodic variable, the range width otherwise."""
        return self.high - self.low

    def wrap(self, x: ArrayLike) -> np.ndarray:
        """Values wrapped into ``[low, high)`` if periodic, unchanged otherwise."""
        x = np.asarray(x, dtype=float)
        if not self.periodic:
            return x
        out = self.low + np.mod(x - self.low, self.period)
        # np.mod can return the period itself for tiny negative inputs.
        return np.where(out >= self.high, self.low, out)

    def difference(self, a: ArrayLike, b: ArrayLike) -> np.ndarray:
        """``a - b``, taken the short way round the circle if periodic (in ``[-P/2, P/2)``)."""
        d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
        if not self.periodic:
            return d
        half = self.period / 2
        return np.mod(d + half, self.period) - half


Variable = DiscreteVariable | ContinuousVariable


class StateSpace:
    """An ordered set of named discrete and continuous state variables.

    The state space of a continuous belief, e.g. object id x position
    (appendix B.2: cylinders 1-5 x -40..0 mm) or angle x position (B.3:
    0..360 degrees, periodic, x 0..20 mm). It samples uniform states (the
    particle filter's prior and respawn distribution) and checks and wraps
    batches of states.

    Parameters
    ----------
    variables : iterable of DiscreteVariable or ContinuousVariable
        Names must be unique.

    Examples
    --------
    >>> space = StateSpace(
    ...     [DiscreteVariable("object", [0, 1, 2]), ContinuousVariable("position", -40, 0, 0.4)]
    ... )
    >>> states = space.sample(4, np.random.default_rng(0))
    >>> sorted(states), states["position"].shape
    (['object', 'position'], (4,))
    """

    def __init__(self, variables: Iterable[Variable]) -> None:
        variables = tuple(variables)
        if not variables:
            raise ValueError("a state space needs at least one variable")
        for v in variables:
            if not isinstance(v, DiscreteVariable | ContinuousVariable):
                raise TypeError(
                    f"state space variables must be DiscreteVariable or ContinuousVariable, "
                    f"got {type(v).__name__}"
                )
        names = [v.name for v in variables]
        if len(set(names)) != len(names):
            raise ValueError(f"variable names must be unique, got {names}")
        self.variables = variables
        self.names = tuple(names)
        self._by_name = dict(zip(names, variables, strict=True))

    def __getitem__(self, name: str) -> Variable:
        try:
            return self._by_name[name]
        except KeyError:
            raise ValueError(
                f"unknown variable {name!r}; the state space has {list(self.names)}"
            ) from None

    def __iter__(self):
        return iter(self.variables)

    def __len__(self) -> int:
        return len(self.variables)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, StateSpace) and other.variables == self.variables

    def __hash__(self) -> int:
        return hash(self.variables)

    def __repr__(self) -> str:
        parts = []
        for v in self.variables:
            if isinstance(v, DiscreteVariable):
                parts.append(f"{v.name}{v.values.tolist()}")
            else:
                ring = ", periodic" if v.periodic else ""
                parts.append(f"{v.name}[{v.low:g}, {v.high:g}{ring}]")
        return f"StateSpace({' x '.join(parts)})"

    @property
    def discrete(self) -> tuple[DiscreteVariable, ...]:
        """The discrete variables, in order."""
        return tuple(v for v in self.variables if isinstance(v, DiscreteVariable))

    @property
    def continuous(self) -> tuple[ContinuousVariable, ...]:
        """The continuous variables, in order."""
        return tuple(v for v in self.variables if isinstance(v, ContinuousVariable))

    def sample(self, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """``n`` states drawn uniformly: each discrete value equally likely, ranges uniform.

        Returns
        -------
        dict of str to ndarray
            ``(n,)`` values per variable.
        """
        if int(n) < 0:
            raise ValueError(f"number of samples must be >= 0, got {n}")
        out = {}
        for v in self.variables:
            if isinstance(v, DiscreteVariable):
                out[v.name] = v.values[rng.integers(v.values.size, size=int(n))]
            else:
                out[v.name] = v.wrap(rng.uniform(v.low, v.high, size=int(n)))
        return out

    def check(self, states: Mapping[str, ArrayLike], n: int | None = None) -> dict[str, np.ndarray]:
        """Validate a batch of states and return it as float arrays, periodic values wrapped.

        Parameters
        ----------
        states : mapping of str to array_like
            ``(n,)`` values for every variable of the space (extra keys are
            an error, so a misspelt name is caught).
        n : int, optional
            Required batch size.

        Raises
        ------
        ValueError
            For missing or extra variables, arrays of different lengths,
            non-finite values, or a discrete value the variable cannot take.
        """
        if set(states) != set(self.names):
            raise ValueError(
                f"states have variables {sorted(states)}; the state space has {sorted(self.names)}"
            )
        out = {}
        for v in self.variables:
            x = np.asarray(states[v.name], dtype=float)
            if x.ndim != 1:
                raise ValueError(f"states[{v.name!r}] must be 1-D, got shape {x.shape}")
            if n is None:
                n = x.size
            if x.size != n:
                raise ValueError(
                    f"states[{v.name!r}] has {x.size} values; expected {n} like the others"
                )
            if not np.isfinite(x).all():
                raise ValueError(f"states[{v.name!r}] contains NaN or infinite values")
            if isinstance(v, DiscreteVariable):
                v.index_of(x)
            else:
                x = v.wrap(x)
            out[v.name] = x
        return out
