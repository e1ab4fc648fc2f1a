import copy

import numpy as np
import pytest

from activetouch.actions import Move
from activetouch.estimators import GaussianLikelihood
from activetouch.tasks.replay import ReplayTap, ReplayWorld, TabulatedLikelihood


def world(repeats=1):
    where = np.tile(np.repeat([0.0, 0.5, 1.0], repeats), 2)
    what = np.repeat([3.0, 7.0], 3 * repeats)
    features = np.arange(where.size, dtype=float)[:, None]
    return ReplayWorld(where, what, features)


def test_lookup_picks_the_nearest_recording():
    w = world()
    u = np.random.default_rng(0).random(4)
    np.testing.assert_array_equal(w.lookup([0, 0, 1, 1], [-9.0, 0.3, 0.7, 9.0], u), [0, 1, 4, 5])
    np.testing.assert_array_equal(w.classes, [3.0, 7.0])
    np.testing.assert_allclose(w.clip([-1, 2]), [0.0, 1.0])


def test_repeated_recordings_are_drawn_uniformly():
    w = world(repeats=4)
    u = np.random.default_rng(1).random(4000)
    idx = w.lookup(np.zeros(4000, dtype=int), np.full(4000, 0.5), u)
    counts = np.bincount(idx, minlength=24)[4:8]
    assert counts.sum() == 4000 and counts.min() > 900


def test_reset_and_act_follow_the_true_state():
    w = world()
    tap = w.reset(np.random.default_rng(3))
    assert isinstance(tap, ReplayTap)
    state = w.true_state
    assert state["object"] in (3.0, 7.0) and state["position"] in (0.0, 0.5, 1.0)
    tap = w.act(Move({"position": 5.0}))
    assert w.true_state["position"] == 1.0  # clipped to the recorded range
    assert tap.index == (2 if state["object"] == 3.0 else 5)
    assert float(tap[0]) == tap.index
    assert (tap * 2).index is None  # derived arrays are not the recording any more


def test_tabulated_likelihood_uses_the_table_and_falls_back():
    model = GaussianLikelihood.from_moments(np.array([[0.0], [5.0]]), 1.0)
    table = np.array([[1.0, 2.0], [3.0, 4.0]])
    tab = TabulatedLikelihood(model, table)
    np.testing.assert_array_equal(tab.log_likelihood(ReplayTap(np.array([9.0]), 1)), [3.0, 4.0])
    np.testing.assert_allclose(tab.log_likelihood(np.array([0.0])), model.log_likelihood([0.0]))
    with pytest.raises(ValueError, match="expected"):
        TabulatedLikelihood(model, np.zeros((2, 3)))


def test_replay_world_validation():
    with pytest.raises(ValueError, match="one entry per"):
        ReplayWorld([0.0, 1.0], [0.0], np.zeros((2, 1)))
    with pytest.raises(ValueError, match="at least one recorded tap"):
        ReplayWorld([0.0, 1.0], [0.0, 1.0], np.zeros((2, 1)))
    with pytest.raises(RuntimeError, match="reset"):
        world().act(Move({"position": 1.0}))


def test_groups_draw_from_every_recording_of_the_group():
    where = np.tile(np.arange(8) * 0.1, 2)  # 0.0 .. 0.7 mm, two classes
    what = np.repeat([0.0, 1.0], 8)
    features = np.arange(16.0)[:, None]
    cells = np.tile(np.repeat([5, 6], 4), 2)  # 0.4 mm cells; any labels will do
    w = ReplayWorld(where, what, features, groups=cells)
    u = np.array([0.0, 0.3, 0.6, 0.9])
    np.testing.assert_array_equal(w.lookup([0] * 4, [0.12] * 4, u), [0, 1, 2, 3])
    np.testing.assert_array_equal(w.lookup([1] * 4, [0.52] * 4, u), [12, 13, 14, 15])
    # without a cell: the nearest position, whatever the draw
    nearest = ReplayWorld(where, what, features)
    np.testing.assert_array_equal(nearest.lookup([1] * 4, [0.52] * 4, u), [13] * 4)
    with pytest.raises(ValueError, match="one label per recorded tap"):
        ReplayWorld(where, what, features, groups=cells[:8])
    split = cells.copy()
    split[8] = 6  # position 0.0 in cell 5 for one class, 6 for the other
    with pytest.raises(ValueError, match="every tap at one position the same label"):
        ReplayWorld(where, what, features, groups=split)


@pytest.mark.parametrize("grouped", [False, True])
def test_one_tap_is_the_vectorised_lookup(grouped):
    """act() picks a recording in plain Python: the one lookup() picks from the same uniform
    draw, at midpoints between recorded positions (ties), outside the range and elsewhere;
    the position is clipped as np.clip clips it."""
    positions = np.repeat([0.0, 0.4, 0.8, 1.2, 2.0], 3)
    world = ReplayWorld(
        np.tile(positions, 2),
        np.repeat([0.0, 1.0], positions.size),
        np.arange(2 * positions.size, dtype=float)[:, None],
        groups=np.tile(positions // 1.0, 2) if grouped else None,
    )
    rng = np.random.default_rng(0)
    world.reset(rng)
    for x in np.r_[rng.uniform(-1.0, 3.0, 300), 0.2, 0.6, 1.0, 1.6, -5.0, 5.0]:
        start, k = world.true_state["position"], int(world.true_state["object"])
        u = copy.deepcopy(rng).random()  # the draw act() makes next
        tap = world.act(Move({"position": x - start}))
        moved = world.true_state["position"]
        assert type(moved) is float and moved == float(np.clip(start + (x - start), 0.0, 2.0))
        assert tap.index == int(world.lookup([k], [moved], [u])[0])
