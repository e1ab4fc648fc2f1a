import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from activetouch.data import TapDataset
from activetouch.hardware.sim import (
    Cylinder,
    Disk,
    FlatSurface,
    SimulatedTacTip,
    TacTipGeometry,
    press_profile,
    render_frame,
)

EDGE = Disk(54.0, centre=(-54.0, 0.0))  # its edge passes under the pole at x = 0


def peak_per_frame(tap):
    return np.linalg.norm(tap - tap[0], axis=2).max(axis=1)


def test_geometry():
    g = TacTipGeometry()
    assert g.n_pins == 127
    rest = g.rest_pins()
    assert rest.shape == (127, 2)
    # the real pin field spans about x 154-509, y 66-374 px of a 640 x 480 frame
    assert 150 < rest[:, 0].min() < 160 and 505 < rest[:, 0].max() < 515
    assert 62 < rest[:, 1].min() < 72 and 370 < rest[:, 1].max() < 380
    np.testing.assert_allclose(press_profile(15)[[0, 7, 14]], [0, 1, 0], atol=1e-12)


def test_simulated_edge_tap_resembles_the_real_tap(real_tactip):
    real = TapDataset.from_mat(real_tactip / "abb_tactip_single_tap.mat").taps[0]
    sim = SimulatedTacTip(EDGE, rng=0).taps_at([[0, 0, 0, 0, 0, 0]], depth=5.0)[0]
    assert sim.shape[0] == real.shape[0] == 15
    p_sim, p_real = peak_per_frame(sim), peak_per_frame(real)
    assert int(np.argmax(p_sim)) in (6, 7, 8) and int(np.argmax(p_real)) in (6, 7, 8)
    assert 8.0 <= p_sim.max() <= 16.0
    assert 1.0 <= p_sim[-1] <= 4.0  # a residual of a few px, like the real one (2 px)
    # the rise and fall follow the real tap's shape
    np.testing.assert_allclose(p_sim / p_sim.max(), p_real / p_real.max(), atol=0.15)


def test_displacement_grows_monotonically_with_depth():
    tip = SimulatedTacTip(EDGE, rng=0)
    for surface in (EDGE, FlatSurface(), Cylinder(15.0), Cylinder(35.0)):
        tip.scene = surface
        depths = np.linspace(0.5, 6.0, 12)
        mags = [np.linalg.norm(tip.displacements([[0] * 6], d)[0], axis=1) for d in depths]
        peak = [m.max() for m in mags]
        total = [m.sum() for m in mags]
        assert np.all(np.diff(peak) > 0) and np.all(np.diff(total) > 0)
    assert np.abs(tip.displacements([[0, 0, 30.0, 0, 0, 0]], 5.0)).max() == 0.0  # not touching


def test_deterministic_for_a_seed_and_noisy_across_taps():
    a = SimulatedTacTip(FlatSurface(), rng=7).taps_at(np.zeros((3, 6)), 5.0)
    b = SimulatedTacTip(FlatSurface(), rng=7).taps_at(np.zeros((3, 6)), 5.0)
    np.testing.assert_array_equal(a, b)
    spread = np.abs(a[0] - a[1]).max()
    assert 0.01 < spread < 2.0


def test_taps_are_the_same_whatever_the_blas_thread_setting():
    # With two BLAS threads the skin-stretch product rounded 8 of these 40 cylinder taps
    # differently (by 1 ulp); the datasets collected with either setting then trained
    # appendix B's network to different early stops (1252 or 1253 L-BFGS iterations).
    from activetouch.tasks.registry import task_definition

    definition = task_definition("curvature")
    scene, poses = definition.scene()
    protocol = definition.protocol(poses)
    sites = np.array([site.pose for site in protocol.sites[30:70]])
    taps = []
    for threads in (1, 2):
        with threadpool_limits(threads):
            taps.append(SimulatedTacTip(scene, rng=0).taps_at(sites, protocol.depth, chunk=1))
    np.testing.assert_array_equal(taps[0], taps[1])


def test_rotation_turns_the_pattern():
    tip = SimulatedTacTip(EDGE, rng=0)
    d0 = tip.displacements([[0, 0, 0, 0, 0, 0]], 5.0)[0]
    d180 = tip.displacements([[0, 0, 0, 0, 0, 180.0]], 5.0)[0]
    # turning the sensor half a turn over a straight edge mirrors which pins move
    assert not np.allclose(d0, d180, atol=0.5)
    assert np.linalg.norm(d0, axis=1).max() == pytest.approx(
        np.linalg.norm(d180, axis=1).max(), rel=0.2
    )


def test_bad_input():
    tip = SimulatedTacTip(FlatSurface(), rng=0)
    with pytest.raises(ValueError, match=r"\(n, 6\)"):
        tip.taps_at(np.zeros((2, 5)), 5.0)
    with pytest.raises(ValueError, match="depth"):
        tip.taps_at(np.zeros((1, 6)), -1.0)
    with pytest.raises(ValueError, match="non-negative"):
        SimulatedTacTip(FlatSurface(), rng=0, gain=-1.0)


def test_render_frame_draws_pins_where_they_are():
    tip = SimulatedTacTip(FlatSurface(), rng=0)
    frame = render_frame(tip.rest, np.random.default_rng(0))
    assert frame.shape == (480, 640)
    x, y = np.round(tip.rest).astype(int).T
    assert frame[y, x].mean() > 180
    assert np.median(frame) < 60
    with pytest.raises(ValueError, match="pins"):
        render_frame(np.zeros((3, 3)), np.random.default_rng(0))
