"""Drawing a belief as an RGB image (``render_mode="rgb_array"``)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from activetouch.beliefs import AgentState, GridBelief


def belief_image(
    belief: object,
    state: AgentState,
    truth: Mapping[str, float],
    where: str,
    what: str,
    size: tuple[float, float] = (6.4, 3.2),
    dpi: int = 80,
    what_label: str | None = None,
) -> np.ndarray:
    """The belief over (where, what) and the agent state, drawn with matplotlib's Agg canvas.

    A :class:`~activetouch.beliefs.GridBelief` is drawn as its joint
    probabilities (where along x, what along y) with the true state marked;
    any other belief as the agent state's MAP probabilities.

    Parameters
    ----------
    belief : object
        The estimator's belief.
    state : AgentState
        Its summary.
    truth : mapping of str to float
        The world's true state (marked on the picture).
    where, what : str
        The two variables' names.
    size : (float, float)
        Figure size, inches.
    dpi : int
        Resolution, dots per inch.
    what_label : str, optional
        The "what" axis label with its unit (default: ``what``), e.g.
        ``"angle (deg)"`` or ``"object (class index)"``.

    Returns
    -------
    ndarray of uint8, shape (height, width, 3)

    Examples
    --------
    >>> from activetouch.beliefs import GridAxis
    >>> b = GridBelief([GridAxis("position", [0.0, 1.0]), GridAxis("object", [0.0, 1.0])])
    >>> belief_image(b, b.summary(0), {"position": 0.0, "object": 1.0}, "position",
    ...              "object").shape
    (256, 512, 3)
    """
    fig = Figure(figsize=size, dpi=dpi, layout="constrained")
    canvas = FigureCanvasAgg(fig)
    left, right = fig.subplots(1, 2, width_ratios=(3, 1))
    if isinstance(belief, GridBelief) and belief.names == (where, what):
        x, y = belief.axis(where).values, belief.axis(what).values
        image = left.pcolormesh(x, y, belief.prob.T, shading="nearest", cmap="viridis")
        fig.colorbar(image, ax=left, label="probability")
        left.plot(truth[where], truth[what], "r+", markersize=12, label="true state")
        left.legend(loc="upper right", fontsize="small")
        left.set(
            xlabel=f"{where} (mm)",
            ylabel=what_label or what,
            title=f"belief after {state.step} taps",
        )
    else:
        left.bar(range(len(state.variables)), [state.probability[v] for v in state.variables])
        left.set_xticks(range(len(state.variables)), state.variables)
        left.set(ylim=(0, 1), ylabel="P(MAP estimate)", title=f"agent state, {state.step} taps")
    p = state.probability[what]
    right.bar([0], [p], color="tab:orange")
    right.set(
        ylim=(0, 1), xticks=[], ylabel="probability", title=f"P({what} = {state.estimate[what]:g})"
    )
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
