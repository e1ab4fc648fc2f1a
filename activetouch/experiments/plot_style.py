"""The project's figure style: named axes with units, integer counts, legends off the data.

Every figure the library and the benchmarks write goes through these few
helpers, so that a reader sees the dissertation's names with units on every
axis ("focal point (mm)", "offset (deg)"), whole numbers on count axes
(trials, taps, runs), legends beside the data rather than over it, and heat
maps whose colour scale resolves the top of the surface, where the optimum
and the plateaus that matter lie, with any clipping stated on the colour bar.

Examples
--------
>>> axis_label("focal_point")
'focal point (mm)'
>>> scale = top_of_range([-5.9, -2.0, -0.5, -0.45, -0.2])
>>> round(scale.vmin, 2), scale.vmax, scale.extend
(-0.77, -0.2, 'min')
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.axis import Axis
    from matplotlib.figure import Figure

AXIS_LABELS: dict[str, str] = {
    "threshold": "threshold",
    "focal_point": "focal point (mm)",
    "focal point": "focal point (mm)",
    "offset": "offset (deg)",
    "return": "return",
    "trial": "trial",
    "taps": "taps",
    "x": "x (mm)",
    "y": "y (mm)",
}
"""Parameter and quantity names as the dissertation writes them, with their units."""

TOP_FRACTION = 0.1
"""The top of a heat map's range that its colour scale must always resolve."""

DPI = 110


def axis_label(name: str) -> str:
    """The axis label for a parameter or quantity name: the dissertation's name with its unit.

    A name that already carries a unit in parentheses, or that is not known,
    is returned as written (underscores read as spaces).

    >>> axis_label("offset"), axis_label("speed (mm/s)")
    ('offset (deg)', 'speed (mm/s)')
    """
    return AXIS_LABELS.get(name, name.replace("_", " "))


def pyplot():
    """matplotlib.pyplot on the headless Agg backend (no display is needed to write figures)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def integer_ticks(axis: Axis) -> None:
    """Put ticks on whole numbers only, for an axis of counts (trials, taps, runs)."""
    from matplotlib.ticker import MaxNLocator

    axis.set_major_locator(MaxNLocator(integer=True))


def _handles(axes: Iterable[Axes]) -> dict[str, Artist]:
    """The legend handles of ``axes``, one per label, in order of appearance."""
    handles: dict[str, Artist] = {}
    for a in axes:
        for h, label in zip(*a.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, h)
    return handles


def legend_outside(ax: Axes, sources: Iterable[Axes] | None = None) -> None:
    """A legend to the right of ``ax``, so no point is hidden under it.

    It lists the labelled artists of ``sources`` (default: ``ax`` alone),
    one entry per label, e.g. those of a row of panels beside its last one.
    """
    handles = _handles([ax] if sources is None else sources)
    if handles:
        ax.legend(
            list(handles.values()),
            list(handles),
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            borderaxespad=0.0,
            fontsize=8,
            frameon=False,
        )


def legend_below(fig: Figure, ax: Axes | None = None, ncol: int = 4) -> None:
    """One legend for the whole figure, below its panels (for figures of several panels).

    It lists the labelled artists of ``ax`` (default: every axes of ``fig``),
    one entry per label.
    """
    handles = _handles(fig.axes if ax is None else [ax])
    if handles:
        fig.legend(
            list(handles.values()),
            list(handles),
            loc="upper center",
            bbox_to_anchor=(0.5, 0.0),
            ncol=min(ncol, len(handles)),
            fontsize=8,
            frameon=False,
        )


@dataclass(frozen=True)
class ColourScale:
    """The limits of a heat map's colour scale and whether the data were clipped at either end.

    Attributes
    ----------
    vmin, vmax : float
        The colour limits, in the data's unit.
    clipped_below, clipped_above : bool
        Whether values lie beyond ``vmin`` (``vmax``), drawn in the end colour.
    above_note : str
        What ``vmax`` is, when it is not the data's maximum (e.g. "the best
        observed return"), for the colour bar's label.
    """

    vmin: float
    vmax: float
    clipped_below: bool = False
    clipped_above: bool = False
    above_note: str = ""

    @property
    def extend(self) -> str:
        """The colour bar's ``extend``: an arrow at each clipped end."""
        ends = {
            (False, False): "neither",
            (True, False): "min",
            (False, True): "max",
            (True, True): "both",
        }
        return ends[(self.clipped_below, self.clipped_above)]

    def label(self, quantity: str) -> str:
        """The colour bar's label: ``quantity`` and the clipping, if any."""
        notes = []
        if self.clipped_below:
            notes.append(f"clipped below at {self.vmin:.3g}")
        if self.clipped_above:
            notes.append(f"clipped above at {self.vmax:.3g}")
            if self.above_note:
                notes.append(f"({self.above_note})")
        return "\n".join([quantity, *notes])


def top_of_range(
    values: ArrayLike, ceiling: float | None = None, above_note: str = ""
) -> ColourScale:
    """A colour scale for a surface of returns (higher is better) that resolves its top.

    The upper limit is the data's maximum, or ``ceiling`` when that is lower
    (e.g. the best return a model was fitted to: a GP mean above it is the
    model's extrapolation). The lower limit is the median, but always low
    enough to show the top :data:`TOP_FRACTION` of the range and high
    enough that this top covers at least a quarter of the colour scale
    (the lower limit lies between 10% and 40% of the range below the top).
    Cells beyond either limit take the end colours, and the colour bar says so.

    >>> scale = top_of_range([-1.0, -0.5, 0.3], ceiling=0.0)
    >>> scale.vmin, scale.vmax, scale.extend
    (-0.4, 0.0, 'both')
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return ColourScale(0.0, 1.0)
    low, high = float(v.min()), float(v.max())
    top = high if ceiling is None else min(high, float(ceiling))
    span = top - low
    if span <= 0:
        return ColourScale(low, high if high > low else low + 1.0)
    lower = float(np.clip(np.median(v), top - 4 * TOP_FRACTION * span, top - TOP_FRACTION * span))
    lower = max(lower, low)
    return ColourScale(
        lower, top, clipped_below=lower > low, clipped_above=high > top, above_note=above_note
    )


def colour_limits_resolve_top(values: ArrayLike, vmin: float, vmax: float) -> bool:
    """Whether colour limits ``vmin``, ``vmax`` resolve the top of ``values``' range.

    True when the top :data:`TOP_FRACTION` of the range (below the upper
    limit) lies inside the limits and spans at least a quarter of them: the
    check the figure tests apply to every heat map.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    top = min(float(v.max()), vmax)
    band = TOP_FRACTION * (top - float(v.min()))
    return bool(vmin <= top - band and band >= 0.25 * (vmax - vmin) - 1e-12)


def save(fig: Figure, path: str | os.PathLike) -> Path:
    """Write ``fig`` as a PNG at ``path`` (folders created), legends outside included; close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    pyplot().close(fig)
    return path
