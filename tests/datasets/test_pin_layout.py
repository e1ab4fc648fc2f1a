"""The reference pin layout: gated one-to-one assignment and a robust fit."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from activetouch.datasets.pin_layout import PinLayout, find_blobs

GRID = np.array([[x, y] for y in range(0, 50, 5) for x in range(0, 50, 5)], float)


def test_a_merged_blob_claims_one_pin_only():
    layout = PinLayout(GRID)
    pts = np.delete(GRID, [1], axis=0)
    pts[0] = [2.5, 0.0]  # pins 0 and 1 merged into one blob between them
    pins, found = layout.assign(pts)
    assert found.sum() == len(GRID) - 1
    # nearest-neighbour matching would give both pins the merged blob
    assert np.sum(np.all(pins == [2.5, 0.0], axis=1)) == 1


def test_gate_rejects_far_blobs():
    layout = PinLayout(GRID)
    assert layout.gate == 0.75 * 5.0
    j = layout.match([[100.0, 100.0], [0.5, 0.0]])
    assert j[0] == 1 and (j[1:] == -1).all()


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31), st.floats(0.0, 1.5))
def test_assignment_recovers_a_shuffled_displaced_frame(seed, shift):
    rng = np.random.default_rng(seed)
    moved = GRID + rng.uniform(-1, 1, GRID.shape) + shift
    order = rng.permutation(len(GRID))
    pins, found = PinLayout(GRID).assign(moved[order])
    assert found.all()
    np.testing.assert_allclose(pins, moved)


def test_fit_takes_medians_and_drops_spurious_blobs():
    rng = np.random.default_rng(0)
    frames = []
    for _ in range(60):
        p = GRID + rng.normal(0, 0.3, GRID.shape)
        if rng.random() < 0.2:  # a noise blob now and then
            p = np.vstack([p, rng.uniform(0, 45, 2)])
        frames.append(rng.permutation(p))
    layout = PinLayout.fit(frames)
    assert layout.n_pins == len(GRID)
    # every grid pin has its fitted median within 0.2 px (medians of 60 frames of 0.3 px noise)
    gap = np.linalg.norm(GRID[:, None] - layout.reference[None], axis=2).min(axis=1)
    assert gap.max() < 0.2
    again = PinLayout.fit([f + 2.0 for f in frames], initial=layout)
    np.testing.assert_allclose(again.reference, layout.reference + 2.0, atol=0.2)


def test_find_blobs_drops_large_ones():
    img = np.zeros((30, 30), np.uint8)
    img[2:4, 2:4] = 255
    img[10:25, 10:25] = 255
    centres, areas = find_blobs(img, max_area=20)
    assert centres.tolist() == [[2.5, 2.5]] and areas.tolist() == [4]
