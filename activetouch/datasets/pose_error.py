"""Scores of an edge-pose estimate (position mm, angle degrees, 10-degree classes) and splits."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

ANGLE_CLASS_WIDTH = 10.0
"""Width of the edge-angle classes, degrees (36 classes over a turn, section 4.2)."""


def angle_difference(a: ArrayLike, b: ArrayLike, period: float = 360.0) -> np.ndarray:
    """Signed smallest difference ``a - b`` of angles, in ``[-period/2, period/2)`` degrees.

    Examples
    --------
    >>> angle_difference([179.0, -170.0], [-179.0, 170.0]).tolist()
    [-2.0, 20.0]
    """
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return (d + period / 2) % period - period / 2


def angle_class(angle: ArrayLike, width: float = ANGLE_CLASS_WIDTH) -> np.ndarray:
    """Class index of angles (degrees): ``floor((angle + 180) / width)`` modulo ``360 / width``.

    Examples
    --------
    >>> angle_class([-180.0, -171.0, 0.0, 179.9]).tolist()
    [0, 0, 18, 35]
    """
    n = round(360.0 / width)
    return np.floor((np.asarray(angle, dtype=float) + 180.0) / width).astype(int) % n


def pose_scores(
    position: ArrayLike,
    angle: ArrayLike,
    true_position: ArrayLike,
    true_angle: ArrayLike,
    width: float = ANGLE_CLASS_WIDTH,
) -> dict[str, float]:
    """Position MAE (mm), angle MAE (degrees) and the share of angle classes right / within one.

    Examples
    --------
    >>> s = pose_scores([0.0, 1.0], [5.0, 12.0], [0.5, 1.0], [4.0, 1.0])
    >>> s["position_mae"], s["angle_mae"], s["class_exact"], s["class_within_one"]
    (0.25, 6.0, 0.5, 1.0)
    """
    n = round(360.0 / width)
    k = (angle_class(angle, width) - angle_class(true_angle, width)) % n
    return {
        "position_mae": float(np.mean(np.abs(np.subtract(position, true_position)))),
        "angle_mae": float(np.mean(np.abs(angle_difference(angle, true_angle)))),
        "class_exact": float(np.mean(k == 0)),
        "class_within_one": float(np.mean((k <= 1) | (k == n - 1))),
    }


def random_split(n: int, test_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Sorted training and test indices of a seeded random split of ``n`` taps.

    Bristol ``targets.csv`` files are sorted by angle: a contiguous split
    would test a few angles only, a random one represents all.

    Examples
    --------
    >>> train, test = random_split(10, 0.2, seed=0)
    >>> len(train), len(test), sorted(np.concatenate([train, test]).tolist()) == list(range(10))
    (8, 2, True)
    """
    if not 0 < test_fraction < 1:
        raise ValueError(f"test_fraction must be in (0, 1), got {test_fraction}")
    order = np.random.default_rng(seed).permutation(n)
    k = round(test_fraction * n)
    return np.sort(order[k:]), np.sort(order[:k])
