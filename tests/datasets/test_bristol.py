"""Reading Bristol tactile data sets: bad folders, another sensor, the cache, the real taps."""

import numpy as np
import pytest
from bristol_sets import POSES, REAL_ROWS, SIM_GEOMETRY, write_bristol

from activetouch.data import DatasetError
from activetouch.datasets import bristol, read_bristol


def _frames(n):
    rng = np.random.default_rng(0)
    out = []
    for _ in range(n):
        img = np.zeros((40, 40), np.uint8)
        for y in range(6, 36, 6):
            for x in range(6, 36, 6):
                dx, dy = rng.integers(-1, 2, 2)
                img[y + dy : y + dy + 2, x + dx : x + dx + 2] = 255
        out.append(img)
    return out


def _poses(n):
    return np.c_[np.zeros(n), np.linspace(-6, 6, n), np.full(n, 4.0), np.zeros((n, 2)), np.zeros(n)]


def test_missing_targets_names_the_file(tmp_path):
    with pytest.raises(DatasetError, match=r"targets.csv is missing"):
        read_bristol(tmp_path, cache=False)


def test_missing_folder(tmp_path):
    with pytest.raises(DatasetError, match="is not a folder"):
        read_bristol(tmp_path / "nowhere", cache=False)


def test_wrong_columns_are_named(tmp_path):
    write_bristol(tmp_path, _frames(3), _poses(3), "frame")
    with pytest.raises(DatasetError, match=r"no frame column .*sensor_image or image_name"):
        read_bristol(tmp_path, cache=False)
    text = (tmp_path / "targets.csv").read_text().replace("frame,", "sensor_image,")
    (tmp_path / "targets.csv").write_text(text.replace(",pose_6", ",angle"))
    with pytest.raises(DatasetError, match=r"targets.csv lacks the columns \['pose_6'\]"):
        read_bristol(tmp_path, cache=False)


def test_non_numeric_pose(tmp_path):
    write_bristol(tmp_path, _frames(3), _poses(3), "image_name")
    lines = (tmp_path / "targets.csv").read_text().splitlines()
    lines[2] = lines[2].replace("4.0", "deep", 1)
    (tmp_path / "targets.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match="column 'pose_3' is not numeric"):
        read_bristol(tmp_path, cache=False)


def test_missing_and_unreadable_frames_are_named(tmp_path):
    write_bristol(tmp_path, _frames(4), _poses(4), "sensor_image")
    (tmp_path / "images" / "image_3.png").unlink()
    with pytest.raises(DatasetError, match=r"image_3.png \(named in .*targets.csv\) is missing"):
        read_bristol(tmp_path, cache=False)
    (tmp_path / "images" / "image_3.png").write_bytes(b"not a png")
    with pytest.raises(DatasetError, match=r"image_3.png is not a readable image"):
        read_bristol(tmp_path, cache=False)


def test_bad_meta_json(tmp_path):
    write_bristol(tmp_path, _frames(3), _poses(3), "sensor_image")
    (tmp_path / "meta.json").write_text("{oops")
    with pytest.raises(DatasetError, match=r"meta.json is not valid JSON"):
        read_bristol(tmp_path, cache=False)


def test_small_grid_folder(tmp_path):
    write_bristol(tmp_path, _frames(6), _poses(6), "sensor_image")
    rec = read_bristol(tmp_path, cache=False)
    assert rec.dataset.taps.shape == (6, 2, 25, 2)
    assert rec.found.all()
    # the reference is each pin's median over frames jittered by at most 1 px each way
    assert np.abs(rec.dataset.displacements()).max() <= 2.0
    np.testing.assert_allclose(rec.label("pose_2"), np.linspace(-6, 6, 6))
    assert rec.meta["frame_column"] == "sensor_image" and rec.meta["tap_depth"] == -5.0
    part = read_bristol(tmp_path, cache=False, rows=slice(0, None, 2))
    assert part.label("row").tolist() == [0, 2, 4]


def test_another_tactip_simulated(sim_edge, tmp_path):
    """The simulated TacTip's 91-pin, 320 x 240 frames in the newer layout read as they are."""
    rec = read_bristol(sim_edge, cache=tmp_path)
    assert rec.layout.n_pins == SIM_GEOMETRY.n_pins == 91
    assert rec.images.shape == (400, 240, 320) and rec.meta["frame_column"] == "image_name"
    assert rec.found.mean() > 0.995
    # each fitted reference pin lies near a rest pin of the simulated layout
    rest = SIM_GEOMETRY.rest_pins()
    gap = np.linalg.norm(rec.layout.reference[:, None] - rest[None], axis=2).min(axis=1)
    assert gap.max() < 3.0  # the median tap is pressed a little: 3 px of a 13 px spacing
    np.testing.assert_allclose(rec.label("pose_6"), rec.label("pose_6"))
    # a second read comes from the cache without processing a frame
    original = bristol._process
    bristol._process = None
    try:
        again = read_bristol(sim_edge, cache=tmp_path)
    finally:
        bristol._process = original
    np.testing.assert_array_equal(again.dataset.taps, rec.dataset.taps)
    # a second session keeps the first one's pins and order
    other = read_bristol(sim_edge, layout=rec.layout, cache=False, rows=slice(0, 200))
    assert other.layout.n_pins == 91
    assert np.abs(other.layout.reference - rec.layout.reference).max() < 1.0


def test_real_edge_subset(real_edge):
    rec = read_bristol(real_edge, rows=REAL_ROWS)
    assert len(rec) == 1000 and rec.images.shape[1:] == (128, 128)
    # a 331-pin TacTip: the fitted layout holds its pins (and a few steady rim blobs)
    assert 325 <= rec.layout.n_pins <= 345
    assert rec.found.mean() > 0.99
    d = np.linalg.norm(rec.dataset.displacements()[:, 1], axis=2)
    assert np.median(d) < 1.0 < d.max() < rec.layout.spacing
    assert set(POSES) <= set(rec.dataset.labels)
    assert not rec.images[:, ~rec.mask].any()  # the rim is masked off
