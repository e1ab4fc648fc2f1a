import json
import zipfile

import numpy as np
import pytest

from activetouch.data import FORMAT_VERSION, DatasetError, TapDataset


def small(n=3):
    rng = np.random.default_rng(0)
    taps = rng.normal(100, 5, (n, 15, 7, 2))
    return TapDataset(
        taps,
        {"object": np.arange(n), "position": np.linspace(-1, 1, n)},
        {"sensor": "test", "units": "pixels"},
    )


def test_round_trip_is_lossless(tmp_path):
    ds = small()
    path = ds.save(tmp_path / "d.npz")
    back = TapDataset.load(path)
    np.testing.assert_array_equal(back.taps, ds.taps)
    assert back.labels.keys() == ds.labels.keys()
    for k in ds.labels:
        np.testing.assert_array_equal(back.labels[k], ds.labels[k])
        assert back.labels[k].dtype == ds.labels[k].dtype
    assert back.metadata == ds.metadata
    assert not (tmp_path / "d.npz.tmp").exists()


def test_features():
    ds = small()
    d = ds.displacements()
    np.testing.assert_array_equal(d[:, 0], 0.0)
    np.testing.assert_allclose(d[1, 4], ds.taps[1, 4] - ds.taps[1, 0])
    m = ds.mean_displacement()
    assert m.shape == (3, 14)
    np.testing.assert_allclose(m[2, :2], d[2, :, 0].mean(axis=0))  # pin 0's x then y
    mid = ds.select_frames([6, 7, 8])
    assert mid.frames == 3
    np.testing.assert_array_equal(mid.taps[:, 1], ds.taps[:, 7])
    with pytest.raises(DatasetError, match="outside"):
        ds.select_frames([15])


def test_subset_and_concatenate():
    ds = small(4)
    sub = ds.subset(ds.label("object") % 2 == 0)
    assert len(sub) == 2 and sub.label("object").tolist() == [0, 2]
    both = TapDataset.concatenate([sub, sub])
    assert len(both) == 4
    with pytest.raises(KeyError, match="no label 'angle'"):
        ds.label("angle")


@pytest.mark.parametrize(
    "taps, labels, match",
    [
        (np.zeros((2, 15, 7)), {}, r"\(n, frames, pins, 2\)"),
        (np.full((1, 15, 7, 2), np.nan), {}, "NaN"),
        (np.zeros((2, 15, 7, 2)), {"object": [0]}, "one per tap"),
        (np.zeros((2, 15, 7, 2)), {"object": ["a", "b"]}, "numeric"),
    ],
)
def test_bad_arrays(taps, labels, match):
    with pytest.raises(DatasetError, match=match):
        TapDataset(taps, labels)


def test_truncated_file(tmp_path):
    path = small().save(tmp_path / "d.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match="truncated or corrupt"):
        TapDataset.load(path)


def test_wrong_format_version(tmp_path):
    ds = small()
    path = tmp_path / "d.npz"
    np.savez(path, taps=ds.taps, metadata=np.array(json.dumps({"format_version": 99})))
    with pytest.raises(DatasetError, match="format version 99"):
        TapDataset.load(path)


def test_pickle_inside_is_refused(tmp_path):
    path = tmp_path / "d.npz"
    meta = np.array(json.dumps({"format_version": FORMAT_VERSION}))
    np.savez(path, taps=np.array([{"evil": 1}], dtype=object), metadata=meta)
    with pytest.raises(DatasetError, match="pickled objects"):
        TapDataset.load(path)


def test_not_a_dataset(tmp_path):
    path = tmp_path / "d.npz"
    np.savez(path, something=np.zeros(3))
    with pytest.raises(DatasetError, match="not a tap dataset"):
        TapDataset.load(path)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(DatasetError):
        TapDataset.load(tmp_path / "junk.npz")
    with pytest.raises(FileNotFoundError):
        TapDataset.load(tmp_path / "missing.npz")
    with zipfile.ZipFile(tmp_path / "bad.npz", "w") as z:
        z.writestr("taps.npy", b"garbage")
        z.writestr("metadata.npy", b"garbage")
    with pytest.raises(DatasetError):
        TapDataset.load(tmp_path / "bad.npz")


def test_real_mat_tap_imports(real_tactip):
    ds = TapDataset.from_mat(real_tactip / "abb_tactip_single_tap.mat")
    assert ds.taps.shape == (1, 15, 126, 2)
    peak = np.linalg.norm(ds.displacements()[0], axis=2).max(axis=1)
    assert 10 < peak.max() < 14 and int(np.argmax(peak)) in (6, 7, 8)
    with pytest.raises(DatasetError, match="no variable 'nope'"):
        TapDataset.from_mat(real_tactip / "abb_tactip_single_tap.mat", variable="nope")


def test_mat_errors(tmp_path):
    import scipy.io

    scipy.io.savemat(tmp_path / "x.mat", {"tacData": np.zeros((15, 7))})
    with pytest.raises(DatasetError, match="expected"):
        TapDataset.from_mat(tmp_path / "x.mat")
    (tmp_path / "y.mat").write_bytes(b"garbage" * 20)
    with pytest.raises(DatasetError, match="not a readable"):
        TapDataset.from_mat(tmp_path / "y.mat")
    stack = np.zeros((2, 15, 7, 2))
    scipy.io.savemat(tmp_path / "z.mat", {"tacData": stack})
    assert TapDataset.from_mat(tmp_path / "z.mat").taps.shape == (2, 15, 7, 2)
