"""Histogram (grid) beliefs over a factored state space, kept in log space."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from activetouch.beliefs.agent_state import AgentState

if TYPE_CHECKING:
    from activetouch.beliefs.kernels import GridKernel


@dataclass(frozen=True)
class GridAxis:
    """One named, discretised state variable of a grid belief.

    Parameters
    ----------
    name : str
        Variable name, e.g. ``"position"`` (mm), ``"object"`` (class id) or
        ``"angle"`` (degrees).
    values : array_like, shape (n,)
        Coordinates of the grid cells along this axis, strictly increasing.
    periodic : bool
        Whether the axis wraps around (angles): a shift then rotates the
        belief instead of dropping cells.

    Examples
    --------
    >>> GridAxis("position", [0.0, 0.5, 1.0]).spacing
    0.5
    """

    name: str
    values: np.ndarray = field(compare=False)
    periodic: bool = False

    def __post_init__(self) -> None:
        values = np.asarray(self.values, dtype=float)
        if values.ndim != 1 or values.size == 0:
            raise ValueError(f"axis {self.name!r}: values must be a non-empty 1-D array")
        if not np.all(np.isfinite(values)):
            raise ValueError(f"axis {self.name!r}: values must be finite")
        if values.size > 1 and np.any(np.diff(values) <= 0):
            raise ValueError(f"axis {self.name!r}: values must be strictly increasing")
        values.setflags(write=False)
        object.__setattr__(self, "values", values)
        steps = np.diff(values)
        even = steps.size > 0 and np.allclose(steps, steps[0], rtol=1e-6, atol=1e-9)
        object.__setattr__(self, "_spacing", float(steps[0]) if even else None)

    def __len__(self) -> int:
        return self.values.size

    @property
    def spacing(self) -> float:
        """Cell spacing in axis units; ``ValueError`` for irregular axes."""
        if self._spacing is None:
            if self.values.size < 2:
                raise ValueError(f"axis {self.name!r} has a single cell and no spacing")
            raise ValueError(f"axis {self.name!r} is not evenly spaced")
        return self._spacing

    def index_of(self, value: ArrayLike) -> np.ndarray:
        """Index of the nearest cell for each value (clipped to the axis)."""
        v = np.asarray(value, dtype=float)
        if self.values.size == 1:
            return np.zeros(v.shape, dtype=np.intp)
        idx = np.searchsorted(self.values, v)
        idx = np.clip(idx, 1, self.values.size - 1)
        left = self.values[idx - 1]
        right = self.values[idx]
        return np.where(np.abs(v - left) <= np.abs(right - v), idx - 1, idx).astype(np.intp)


@functools.cache
def _other_axes(ndim: int) -> tuple[tuple[int, ...], ...]:
    """For every axis, the others (the axes its marginal sums over)."""
    return tuple(tuple(j for j in range(ndim) if j != i) for i in range(ndim))


def _kernel(shape: tuple[int, ...]) -> GridKernel | None:
    """The compiled kernel of a two-axis ``shape`` (None: NumPy); numba is loaded here."""
    if len(shape) != 2 or min(shape) < 2:
        return None
    from activetouch.beliefs.kernels import grid_kernel

    return grid_kernel(shape)


def _amax(a: np.ndarray) -> float:
    """``a.max()`` (NaN if any is NaN), without ndarray.max's Python wrapper."""
    return np.maximum.reduce(a, axis=None)


def _logsumexp(a: np.ndarray, m: float | None = None) -> float:
    """``log(sum(exp(a)))``; ``m`` is ``a.max()`` when the caller has it already."""
    if m is None:
        m = _amax(a)
    if not math.isfinite(m):
        return float(m)
    # np.add.reduce is what ndarray.sum calls, without its Python wrapper
    return float(m + np.log(np.add.reduce(np.exp(a - m), axis=None)))


def _marginal_map(e: np.ndarray, others: tuple[int, ...]) -> tuple[int, float]:
    """MAP index and probability of the marginal of ``e`` (``exp(log - max)``) over ``others``."""
    p = np.add.reduce(e, axis=others) if others else e  # = e.sum(axis=others)
    p = p / np.add.reduce(p, axis=None)
    k = int(p.argmax())
    return k, float(p[k])


class GridBelief:
    """A normalised probability distribution over a factored grid, in log space.

    The belief is an array of log probabilities with one dimension per
    :class:`GridAxis` (for example position x object, dissertation Table 3.2:
    "represented as a discrete probability distribution"). It never
    underflows: updates add log-likelihoods and renormalise with a
    log-sum-exp, so thousands of updates with extreme likelihoods stay finite
    and normalised.

    Parameters
    ----------
    axes : sequence of GridAxis
        The state variables, in array-dimension order. Names must be unique.
    log_prob : array_like, optional
        Unnormalised log probabilities of shape ``tuple(len(a) for a in axes)``;
        uniform when omitted.

    Examples
    --------
    >>> b = GridBelief([GridAxis("position", [0.0, 1.0, 2.0]), GridAxis("object", [0, 1])])
    >>> b.update(np.log([[1, 1], [1, 3], [1, 1]]))
    >>> round(float(b.marginal("object")[1]), 4)
    0.625
    >>> value, p = b.marginal_map("position")
    >>> value, round(p, 4)
    (1.0, 0.5)
    """

    compiled = True
    """Whether beliefs made from now on use the compiled kernels of
    :mod:`activetouch.beliefs.kernels` for two-axis grids (the same results
    bit for bit, where the kernels' check passes; ``False``: NumPy, the
    reference)."""

    def __init__(self, axes: Sequence[GridAxis], log_prob: ArrayLike | None = None) -> None:
        axes = tuple(axes)
        if not axes:
            raise ValueError("a grid belief needs at least one axis")
        names = [a.name for a in axes]
        if len(set(names)) != len(names):
            raise ValueError(f"axis names must be unique, got {names}")
        self._axes = axes
        self._names = tuple(names)
        self.shape = tuple(len(a) for a in axes)
        self._others = _other_axes(len(axes))
        self._kernel = _kernel(self.shape) if GridBelief.compiled else None
        # the largest log probability once normalised (None: not known), which summary() reuses
        self._max: float | None = None
        # a uniform prior's log probability of one cell: the prior, and what a shift fills in
        self._fill = -np.log(self.size)
        if log_prob is None:
            self._log = np.full(self.shape, self._fill)
            self._max = self._fill
        else:
            lp = np.array(log_prob, dtype=float)
            self._check_log_array(lp, "log_prob")
            self._log = lp
            self._normalise()

    # -- structure ---------------------------------------------------------
    @property
    def axes(self) -> tuple[GridAxis, ...]:
        """The grid axes, in array-dimension order."""
        return self._axes

    @property
    def names(self) -> tuple[str, ...]:
        """Axis names, in array-dimension order."""
        return self._names

    @property
    def size(self) -> int:
        """Number of grid cells."""
        return math.prod(self.shape)

    def axis(self, name: str) -> GridAxis:
        """The axis called ``name``; ``ValueError`` if there is none."""
        return self._axes[self.axis_index(name)]

    def axis_index(self, name: str) -> int:
        """Array dimension of the axis called ``name``."""
        try:
            return self._names.index(name)
        except ValueError:
            raise ValueError(
                f"unknown axis {name!r}; the belief has axes {list(self._names)}"
            ) from None

    def copy(self) -> GridBelief:
        """An independent copy."""
        out = GridBelief.__new__(GridBelief)
        out._axes, out._names, out.shape = self._axes, self._names, self.shape
        out._others, out._kernel = self._others, self._kernel
        out._log = self._log.copy()
        out._max, out._fill = self._max, self._fill
        return out

    # -- probabilities -----------------------------------------------------
    @property
    def log_prob(self) -> np.ndarray:
        """Normalised log probabilities, shape :attr:`shape` (read-only view)."""
        view = self._log.view()
        view.setflags(write=False)
        return view

    @property
    def prob(self) -> np.ndarray:
        """Normalised probabilities, shape :attr:`shape`."""
        return np.exp(self._log)

    def marginal(self, name: str) -> np.ndarray:
        """Marginal probabilities of one axis, shape ``(len(axis),)``."""
        i = self.axis_index(name)
        others = tuple(j for j in range(len(self.shape)) if j != i)
        m = np.max(self._log)
        p = np.exp(self._log - m).sum(axis=others) if others else np.exp(self._log - m)
        return p / p.sum()

    def map_index(self) -> tuple[int, ...]:
        """Grid index of the joint MAP cell."""
        return tuple(int(i) for i in np.unravel_index(np.argmax(self._log), self.shape))

    def map(self) -> dict[str, float]:
        """Joint MAP estimate: the coordinates of the most probable cell."""
        idx = self.map_index()
        return {a.name: float(a.values[i]) for a, i in zip(self._axes, idx, strict=True)}

    def marginal_map(self, name: str) -> tuple[float, float]:
        """Per-axis MAP: the most probable value of one marginal and its probability."""
        p = self.marginal(name)
        k = int(np.argmax(p))
        return float(self.axis(name).values[k]), float(p[k])

    def entropy(self) -> float:
        """Shannon entropy of the joint distribution, in nats."""
        p = np.exp(self._log)
        finite = p > 0
        return float(-np.sum(p[finite] * self._log[finite]))

    def summary(self, step: int) -> AgentState:
        """The agent state: per-axis marginal MAP and its probability.

        Each variable's estimate is the mode of its own marginal (not the
        joint MAP), because the decision rule of section 2.4 thresholds the
        marginal posterior of the "what" variable.
        """
        top = _amax(self._log) if self._max is None else self._max
        if self._kernel is not None:
            k0, p0, k1, p1 = self._kernel.marginal_maps(self._log, top)
            (a0, a1), (n0, n1) = self._axes, self._names
            return AgentState.of_checked(
                {n0: float(a0.values[k0]), n1: float(a1.values[k1])}, {n0: p0, n1: p1}, step
            )
        est, prob = {}, {}
        # every marginal from one exp(log - max), the array marginal() computes for each
        e = np.exp(self._log - top)
        for axis, name, others in zip(self._axes, self._names, self._others, strict=True):
            k, prob[name] = _marginal_map(e, others)
            est[name] = float(axis.values[k])
        return AgentState.of_checked(est, prob, step)

    # -- operations --------------------------------------------------------
    def update(self, log_likelihood: ArrayLike) -> None:
        """Bayes update in place: add a log-likelihood per cell and renormalise.

        Parameters
        ----------
        log_likelihood : array_like
            Shape :attr:`shape` (or flat, of length :attr:`size`). ``-inf`` is
            allowed for impossible cells; NaN and ``+inf`` are not.
        """
        ll = log_likelihood
        if type(ll) is not np.ndarray or ll.dtype != np.float64:
            ll = np.asarray(ll, dtype=float)
        if ll.shape != self.shape:
            if ll.ndim == 1 and ll.size == self.size:
                ll = ll.reshape(self.shape)
            else:
                raise ValueError(
                    f"log-likelihood has shape {ll.shape}; expected {self.shape} "
                    f"(axes {list(self._names)}) or ({self.size},)"
                )
        if self._kernel is not None:
            if not ll.flags.c_contiguous:
                ll = np.ascontiguousarray(ll)
            new = np.empty(self.shape)
            top = self._kernel.add_max(self._log, ll, new)
        else:
            new = self._log + ll
            top = _amax(new)
        # the belief holds no NaN or +inf, so a finite maximum means the likelihood holds
        # neither (np.max propagates NaN): one pass checks the input in the usual case
        if not math.isfinite(top):
            self._check_log_array(ll, "log-likelihood")
            raise ValueError(
                "the observation has zero likelihood under every state with non-zero "
                "belief; the belief cannot be updated"
            )
        self._log = new
        self._normalise(top)

    def shift(self, name: str, delta: float) -> None:
        """Deterministic translation along one axis, in place (Table 3.2 motion model).

        The belief moves by ``round(delta / spacing)`` cells. On a periodic
        axis it rotates. Otherwise, cells pushed off the end of the grid are
        dropped, and the cells that enter from the other side get the mass a
        uniform prior gives one cell (``1 / size``), after which the belief is
        renormalised. This is the BRL choice: a move into unexplored territory
        should restore ignorance there, not invent certainty.

        Parameters
        ----------
        name : str
            Axis to shift along.
        delta : float
            Translation in axis units (mm, degrees).
        """
        i = self.axis_index(name)
        delta = float(delta)
        if not math.isfinite(delta):
            raise ValueError(f"shift along {name!r} must be finite, got {delta}")
        axis = self._axes[i]
        if len(axis) == 1:
            return
        cells = round(delta / axis.spacing)
        if cells == 0:
            return
        if axis.periodic:
            self._log = np.roll(self._log, cells, axis=i)  # the same cells: the same maximum
            return
        n, fill = len(axis), self._fill
        out = np.empty(self.shape)
        if abs(cells) < n:
            # the cells that enter get the uniform prior's mass, the others move along axis i
            head = (slice(None),) * i
            if cells > 0:
                out[(*head, slice(0, cells))] = fill
                out[(*head, slice(cells, n))] = self._log[(*head, slice(0, n - cells))]
            else:
                out[(*head, slice(n + cells, n))] = fill
                out[(*head, slice(0, n + cells))] = self._log[(*head, slice(-cells, n))]
        else:
            out.fill(fill)
        self._log = out
        self._normalise()

    # -- internals ---------------------------------------------------------
    def _check_log_array(self, a: np.ndarray, what: str) -> None:
        if a.shape != self.shape:
            raise ValueError(f"{what} has shape {a.shape}; expected {self.shape}")
        if np.isfinite(a.sum()):  # no NaN and no infinity anywhere: the usual case, one pass
            return
        if np.any(np.isnan(a)):
            raise ValueError(f"{what} contains NaN")
        if np.any(a == np.inf):
            raise ValueError(f"{what} contains +inf")

    def _normalise(self, top: float | None = None) -> None:
        if top is None:
            top = _amax(self._log)
        if self._kernel is not None:
            z = self._kernel.normalise(self._log, top)  # subtracts z itself where it is finite
        else:
            z = _logsumexp(self._log, top)
        if not math.isfinite(z):
            raise ValueError("belief has no finite mass; every cell is impossible")
        if self._kernel is None:
            self._log -= z
        # rounding is monotone, so the largest of the (log - z) is (largest log) - z exactly
        self._max = top - z

    def __repr__(self) -> str:
        dims = " x ".join(f"{a.name}[{len(a)}]" for a in self._axes)
        return f"GridBelief({dims}, entropy={self.entropy():.3f} nats)"
