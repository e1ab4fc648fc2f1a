"""Import time of the real TacTip taps: from scratch and from the cache (issue 15's targets).

Reads ``../shared/data/real-tactip/edge_2d/tap_train`` (or ``$ACTIVETOUCH_SHARED``)
with :func:`activetouch.datasets.read_bristol` into a fresh temporary cache,
then again from that cache, and prints both times against issue 15's
targets (2 minutes, 5 s) beside a reference measured in the same run:
decoding every frame with OpenCV and nothing else, the part of an import
no processing can avoid. The machine is shared, so the ratio to that
reference is the figure to compare across runs; the load average is
printed with it.

Usage: ``python benchmarks/real_tactip_import.py``.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import cv2

from activetouch.datasets import read_bristol
from activetouch.datasets.bristol import read_targets

SHARED = Path(
    os.environ.get("ACTIVETOUCH_SHARED", Path(__file__).resolve().parents[1] / ".." / "shared")
)
FOLDER = SHARED / "data" / "real-tactip" / "edge_2d" / "tap_train"


def main() -> None:
    names = read_targets(FOLDER)[0]
    frames = FOLDER / "images" if (FOLDER / "images").is_dir() else FOLDER
    t = time.perf_counter()
    for name in names:
        cv2.imread(str(frames / name), cv2.IMREAD_GRAYSCALE)
    decode = time.perf_counter() - t
    with tempfile.TemporaryDirectory() as cache:
        t = time.perf_counter()
        rec = read_bristol(FOLDER, cache=cache)
        scratch = time.perf_counter() - t
        t = time.perf_counter()
        again = read_bristol(FOLDER, cache=cache)
        cached = time.perf_counter() - t
    assert len(again) == len(rec)
    load = os.getloadavg()
    print(f"{len(rec)} taps, {rec.layout.n_pins} pins; load average {load[0]:.1f} {load[1]:.1f}")
    print(f"reference: decoding the {len(names)} frames only: {decode:.1f} s")
    print(f"from scratch: {scratch:.1f} s (target < 120 s; x{scratch / decode:.1f} the reference)")
    print(f"from the cache: {cached:.2f} s (target < 5 s; x{cached / decode:.2f} the reference)")


if __name__ == "__main__":
    main()
