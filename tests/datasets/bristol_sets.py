"""Data sets of the data set tests: the real edge taps' place, and simulated sets in their format.

A plain module (not ``conftest``), so that test modules import it by a name no
other directory's ``conftest`` shares.
"""

import csv
import json
import os
from pathlib import Path

import cv2
import numpy as np

from activetouch.hardware.sim import Disk, SimulatedTacTip, render_frame
from activetouch.hardware.sim.tactip import TacTipGeometry

# the shared data sit beside the project root; ACTIVETOUCH_SHARED points elsewhere (a worktree)
SHARED = Path(
    os.environ.get("ACTIVETOUCH_SHARED", Path(__file__).resolve().parents[2] / ".." / "shared")
)
REAL_EDGE = SHARED / "data" / "real-tactip" / "edge_2d" / "tap_train"

POSES = [f"pose_{i}" for i in range(1, 7)]
MOVES = [f"move_{i}" for i in range(1, 7)]

# another TacTip than the real one: 91 pins (5 rings), 320 x 240 frames
SIM_GEOMETRY = TacTipGeometry(
    rings=5, image_size=(320, 240), centre_px=(160.0, 120.0), radius_px=(88.0, 77.0)
)


REAL_ROWS = slice(0, None, 5)
"""The real-data tests read every fifth tap (1,000), as tutorial 8 does: with the session's
dataset cache they and the tutorial process the frames and train the models once."""


def write_bristol(folder: Path, frames: list[np.ndarray], poses: np.ndarray, column: str) -> Path:
    """A Bristol-format data set: frames as PNGs in images/, targets.csv, meta.json."""
    (folder / "images").mkdir(parents=True)
    with open(folder / "targets.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([column, *POSES, *MOVES])
        for i, (frame, pose) in enumerate(zip(frames, poses, strict=True)):
            name = f"image_{i + 1}.png"
            cv2.imwrite(str(folder / "images" / name), frame)
            w.writerow([name, *pose, *([0.0] * 6)])
    (folder / "meta.json").write_text(json.dumps({"tap_depth": -5.0}))
    return folder


def simulated_edge_set(folder: Path, n: int, seed: int) -> Path:
    """``n`` simulated taps on a straight edge at random poses, in the newer Bristol layout.

    Position across the edge uniform in -6..6 mm, angle in -180..180 degrees,
    depth (a nuisance) in 3..5 mm; the frame at the bottom of the tap is
    rendered as a grey camera frame (the reader binarises it); the frame
    column is ``image_name``.
    """
    rng = np.random.default_rng(seed)
    tip = SimulatedTacTip(Disk(200.0, centre=(-200.0, 0.0)), rng=rng, geometry=SIM_GEOMETRY)
    x, angle, depth = rng.uniform(-6, 6, n), rng.uniform(-180, 180, n), rng.uniform(3, 5, n)
    frames = []
    for i in range(n):
        tap = tip.taps_at([[x[i], 0.0, 0.0, 0.0, 0.0, angle[i]]], depth[i])[0]
        pins = tap[tip.frames // 2]
        frames.append(render_frame(pins, rng, image_size=(320, 240), pin_radius=3.0))
    poses = np.stack([np.zeros(n), x, depth, np.zeros(n), np.zeros(n), angle], axis=1)
    return write_bristol(folder, frames, poses, "image_name")
