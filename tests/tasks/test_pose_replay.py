"""The replay world of random-pose recordings."""

import numpy as np
import pytest

from activetouch.actions import Move
from activetouch.tasks.pose_replay import PoseReplayWorld


def _world(**kw):
    where = np.array([0.0, 0.0, 1.0, 3.0, -3.0])
    what = np.array([-179.0, 90.0, 0.0, 170.0, 10.0])
    return PoseReplayWorld(where, what, np.arange(5)[:, None] * 1.0, **kw)


def test_angle_distance_is_circular():
    w = _world()
    # 179 degrees is 2 degrees from -179, not 358
    assert w.nearest(0.0, 179.0, k=1)[0, 0] == 0
    assert w.nearest(3.0, -175.0, k=1)[0, 0] == 3  # 170 is 15 degrees from -175


def test_scales_trade_position_for_angle():
    # at (0 mm, 0 deg): recording 2 is 1 mm off; recording 4 is 3 mm and 10 deg off
    assert _world(where_scale=1.0, what_scale=10.0).nearest(0.0, 0.0, k=1)[0, 0] == 2
    # count a millimetre as little as 0.01 degrees: the angle decides
    assert _world(where_scale=100.0, what_scale=1.0).nearest(0.0, -10.0, k=1)[0, 0] == 2


def test_draws_among_k_nearest_and_moves_are_clipped():
    w = _world(k=2)
    rng = np.random.default_rng(0)
    seen = {w.set_state({"position": 0.0, "angle": 0.0}, rng).index for _ in range(40)}
    assert seen == set(w.nearest(0.0, 0.0)[0].tolist())
    w.reset(np.random.default_rng(1))
    tap = w.act(Move({"position": 100.0}))
    assert w.true_state["position"] == 3.0 and tap.index in (2, 3, 4, 0, 1)
    assert float(tap[0]) == tap.index


def test_reset_draws_over_the_range():
    w = _world()
    rng = np.random.default_rng(2)
    states = []
    for _ in range(200):
        w.reset(rng)
        states.append((w.true_state["position"], w.true_state["angle"]))
    s = np.array(states)
    assert s[:, 0].min() >= -3 and s[:, 0].max() <= 3
    assert s[:, 1].min() < -150 and s[:, 1].max() > 150


def test_bad_inputs():
    with pytest.raises(ValueError, match="one entry per recorded tap"):
        PoseReplayWorld([0.0, 1.0], [0.0], np.zeros((2, 1)))
    with pytest.raises(ValueError, match="k must be between 1"):
        PoseReplayWorld([0.0], [0.0], np.zeros((1, 1)), k=2)
    with pytest.raises(RuntimeError, match="reset"):
        _world().act(Move({"position": 1.0}))


def test_fresh_replay_answers_with_the_least_used_of_the_k_nearest():
    w = _world(fresh=True, k=3)
    rng = np.random.default_rng(0)
    first = w.set_state({"position": 0.0, "angle": 0.0}, rng).index
    # tapping the same pose again: the 3 nearest recordings in turn, nearest first, then again
    seen = [first] + [w.act(Move({"position": 0.0})).index for _ in range(5)]
    assert seen == w.nearest(0.0, 0.0, k=3)[0].tolist() * 2
    # a new episode starts counting afresh
    assert w.set_state({"position": 0.0, "angle": 0.0}, rng).index == first
