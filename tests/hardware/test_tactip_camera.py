"""TacTipCamera: synthetic video through cv2.VideoWriter/VideoCapture, frame sources, taps."""

import cv2
import numpy as np
import pytest
from scipy.spatial import cKDTree

from activetouch.hardware import (
    AbbRobot,
    CameraError,
    TacTipCamera,
    UnsafeMoveError,
    WorkspaceLimits,
)
from activetouch.hardware.sim import (
    Disk,
    SimulatedAbbController,
    SimulatedCamera,
    SimulatedRobot,
    SimulatedTacTip,
    render_frame,
    render_tap,
)
from activetouch.hardware.tactip import TapCapture, resample

EDGE = Disk(54.0, centre=(-54.0, 0.0))  # a straight-ish edge along y through the origin


def write_video(path, frames, fourcc):
    h, w = frames[0].shape
    video = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), 30, (w, h), False)
    assert video.isOpened(), f"OpenCV cannot write {fourcc}"
    for f in frames:
        video.write(f)
    video.release()


@pytest.fixture(scope="module")
def synthetic_tap():
    tip = SimulatedTacTip(EDGE, rng=3)
    truth = tip.taps_at([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]], depth=5.0)[0]
    return tip, truth, render_tap(truth, np.random.default_rng(4))


@pytest.mark.parametrize(("fourcc", "rms_limit"), [("FFV1", 0.5), ("MJPG", 0.5)])
def test_pins_are_recovered_from_synthetic_video(tmp_path, synthetic_tap, fourcc, rms_limit):
    tip, truth, frames = synthetic_tap
    path = tmp_path / "tap.avi"
    write_video(path, frames, fourcc)
    with TacTipCamera(path, reference=tip.rest) as camera:
        got = camera.read_all()
        pins, found = camera.track(got)
    assert len(got) == 15 and found.all()
    rms = float(np.sqrt(np.mean(np.sum((pins - truth) ** 2, axis=2))))
    assert rms < rms_limit, rms
    # the tap is really there: the peak displacement matches the truth's
    peak = np.linalg.norm(pins - pins[0], axis=2).max()
    assert peak == pytest.approx(np.linalg.norm(truth - truth[0], axis=2).max(), abs=0.5)


def test_lossless_video_round_trips_the_frames_exactly(tmp_path, synthetic_tap):
    _, _, frames = synthetic_tap
    write_video(tmp_path / "tap.avi", frames, "FFV1")
    with TacTipCamera(tmp_path / "tap.avi") as camera:
        assert np.array_equal(np.stack(camera.read_all()), frames)


def test_without_a_reference_the_first_frame_sets_the_order(tmp_path, synthetic_tap):
    tip, truth, frames = synthetic_tap
    write_video(tmp_path / "tap.avi", frames, "FFV1")
    with TacTipCamera(tmp_path / "tap.avi") as camera:
        pins, found = camera.track(camera.read_all())
        reference = camera.reference
    assert pins.shape == (15, 127, 2) and found.all()
    _, order = cKDTree(reference).query(tip.rest)
    assert sorted(order) == list(range(127))
    assert np.sqrt(np.mean((pins[:, order] - truth) ** 2)) < 0.5


def test_a_lost_pin_is_counted_and_keeps_its_last_position():
    tip = SimulatedTacTip(EDGE, rng=0)
    truth = tip.taps_at([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]], depth=4.0)[0]
    rng = np.random.default_rng(0)
    frames = [
        render_frame(np.delete(p, 5, axis=0) if 3 <= i <= 5 else p, rng)
        for i, p in enumerate(truth)
    ]

    class Frames:
        def __init__(self):
            self.left = list(frames)

        def read(self):
            return (True, self.left.pop(0)) if self.left else (False, None)

        def release(self):
            pass

        def set(self, prop, value):
            return False

        def get(self, prop):
            return 0.0

    with TacTipCamera(Frames(), reference=tip.rest) as camera:
        pins, found = camera.track(camera.read_all())
    assert (~found).sum(axis=1).tolist() == [0, 0, 0, 1, 1, 1] + [0] * 9
    assert np.all(~found[3:6, 5])
    assert pins[3, 5] == pytest.approx(pins[2, 5]) and pins[5, 5] == pytest.approx(pins[2, 5])
    capture = TapCapture(np.arange(15.0), pins, found, 0.0, 14.0)
    assert capture.lost_per_frame.tolist() == [0, 0, 0, 1, 1, 1] + [0] * 9
    assert capture.lost_pins == 1


class FakeSource:
    """Records what the camera asks of its source."""

    def __init__(self, frame, size=(640, 480), accept_exposure=True):
        self.frame, self.size, self.accept_exposure = frame, size, accept_exposure
        self.reads, self.sets, self.released = 0, [], False

    def read(self):
        self.reads += 1
        return True, self.frame

    def release(self):
        self.released = True

    def set(self, prop, value):
        self.sets.append((prop, value))
        if prop == cv2.CAP_PROP_EXPOSURE:
            return self.accept_exposure
        return False

    def get(self, prop):
        return {
            cv2.CAP_PROP_FRAME_WIDTH: self.size[0],
            cv2.CAP_PROP_FRAME_HEIGHT: self.size[1],
        }.get(prop, 0.0)


def test_frame_source_is_configured_and_warmed_up():
    source = FakeSource(np.zeros((480, 640), np.uint8))
    camera = TacTipCamera(source, frame_size=(640, 480), exposure=-7, warmup=3)
    assert (cv2.CAP_PROP_FRAME_WIDTH, 640) in source.sets
    assert (cv2.CAP_PROP_FRAME_HEIGHT, 480) in source.sets
    assert (cv2.CAP_PROP_EXPOSURE, -7.0) in source.sets
    assert source.reads == 3
    camera.close()
    camera.close()
    assert source.released
    with pytest.raises(CameraError, match="closed"):
        camera.read()


def test_camera_configuration_errors_are_clear(tmp_path):
    frame = np.zeros((480, 640), np.uint8)
    with pytest.raises(CameraError, match="asked the camera for 1280x720 frames, it gives 640x480"):
        TacTipCamera(FakeSource(frame), frame_size=(1280, 720))
    source = FakeSource(frame, accept_exposure=False)
    with pytest.raises(CameraError, match="refused exposure"):
        TacTipCamera(source, exposure=-7)
    assert source.released  # a failed setup releases the device
    with pytest.raises(CameraError, match="no video file"):
        TacTipCamera(tmp_path / "missing.avi")
    (tmp_path / "junk.avi").write_bytes(b"not a video")
    with pytest.raises(CameraError, match="could not open"):
        TacTipCamera(tmp_path / "junk.avi")
    with pytest.raises(TypeError, match="read"):
        TacTipCamera(object())
    with pytest.raises(ValueError, match="2 frames"):
        TacTipCamera(FakeSource(frame), frames=1)


def test_end_of_video_is_a_camera_error(tmp_path, synthetic_tap):
    _, _, frames = synthetic_tap
    write_video(tmp_path / "tap.avi", frames[:2], "FFV1")
    with TacTipCamera(tmp_path / "tap.avi") as camera:
        camera.read()
        camera.read()
        with pytest.raises(CameraError, match="no frame"):
            camera.read()
        with pytest.raises(ValueError, match="at least one frame"):
            camera.track([])


def test_resample():
    t = np.array([0.0, 1.0, 3.0])
    v = np.array([[0.0, 0.0], [10.0, 1.0], [30.0, 5.0]])
    out = resample(t, v, np.array([-1.0, 0.5, 2.0, 3.0, 9.0]))
    assert out.tolist() == [[0, 0], [5, 0.5], [20, 3], [30, 5], [30, 5]]


# -- taps ------------------------------------------------------------------------------------


def sim_rig(time_scale=0.5, fps=60.0):
    controller = SimulatedAbbController(time_scale=time_scale).start()
    limits = WorkspaceLimits([-60, -60, -8], [60, 60, 60], 50, 50)
    robot = AbbRobot(*controller.address, limits=limits)
    tip = SimulatedTacTip(EDGE, rng=1)
    camera = TacTipCamera(
        SimulatedCamera(tip, controller.work_pose, fps=fps, rng=2), reference=tip.rest
    )
    return controller, robot, tip, camera


def camera_pins(tip, z):
    """Noise-free pins of the simulated camera with the tip at height ``z`` above the origin."""
    return SimulatedCamera(tip, lambda: None).pins_at([0, 0, z, 0, 0, 0])


def test_a_tap_on_the_simulated_rig_records_the_press_and_release():
    controller, robot, tip, camera = sim_rig()
    try:
        robot.set_speed(10, 10)
        tap = camera.tap(robot, [0, 0, 2, 0, 0, 0], depth=6.0)  # touches at z = 0: 4 mm press
        capture = camera.last_capture
        end_pose = robot.pose
    finally:
        robot.close()
        camera.close()
        controller.stop()
    # The camera films in real time, so how many frames a tap gets, and when, depends on the
    # scheduler (fewer on a loaded machine); what is asserted here does not.
    assert tap.shape == (15, 127, 2)
    assert capture.lost_pins == 0 and len(capture.times) >= 3
    assert capture.times[0] <= capture.start and capture.times[-1] >= capture.end
    np.testing.assert_array_equal(
        tap, resample(capture.times, capture.pins, np.linspace(capture.start, capture.end, 15))
    )
    assert end_pose == pytest.approx([0, 0, 2, 0, 0, 0], abs=1e-4)
    # every captured frame shows the tip somewhere on the press, z from 2 down to -4 mm: its
    # pins match the noise-free model there (the z that fits best), within the pin jitter
    heights = np.linspace(-4.0, 2.0, 121)
    models = np.stack([camera_pins(tip, z) for z in heights])  # (heights, pins, 2)
    err = np.sqrt(np.mean(np.sum((capture.pins[:, None] - models[None]) ** 2, axis=3), axis=2))
    assert err.min(axis=1).max() < 0.5, err.min(axis=1)
    # how far each frame presses into the surface (z < 0; frames in the air all look alike):
    # deeper, then shallower, never beyond the 4 mm press; in the air at both ends
    press = np.maximum(-heights[err.argmin(axis=1)], 0.0)
    deepest = int(np.argmax(press))
    assert np.all(np.diff(press[: deepest + 1]) >= -0.3), press
    assert np.all(np.diff(press[deepest:]) <= 0.3), press
    assert press.max() <= 4.0 and press[0] < 0.5 and press[-1] < 0.5, press
    assert np.abs(tap[0] - tip.rest).max() < 1.0 and np.abs(tap[-1] - tip.rest).max() < 1.0


def test_a_tap_whose_press_leaves_the_limits_is_refused_before_any_move():
    robot = SimulatedRobot(
        WorkspaceLimits([-10, -10, 0], [10, 10, 20], 10, 10), [0, 0, 15, 0, 0, 0]
    )
    tip = SimulatedTacTip(EDGE, rng=0)
    camera = TacTipCamera(SimulatedCamera(tip, lambda: robot.pose, fps=1000), reference=tip.rest)
    with pytest.raises(UnsafeMoveError, match="z = -2 mm is below"):
        camera.tap(robot, [5, 0, 3, 0, 0, 0], depth=5.0)
    assert len(robot.trajectory) == 1  # the arm never moved


@pytest.mark.parametrize(
    ("failure", "message"),
    [("no frame", "the camera returned no frame"), ("raise", "reading the camera raised")],
)
def test_a_camera_that_dies_mid_tap_raises_after_the_arm_has_come_back_up(failure, message):
    tip = SimulatedTacTip(EDGE, rng=0)
    robot = SimulatedRobot(WorkspaceLimits([-10, -10, -10], [10, 10, 20], 10, 10))

    class Dying(SimulatedCamera):
        def read(self):
            if len(robot.trajectory) < 3:  # fine until the press has begun
                return super().read()
            if failure == "raise":
                raise RuntimeError("USB unplugged")
            return False, None

    camera = TacTipCamera(Dying(tip, lambda: robot.pose, fps=1000), reference=tip.rest)
    with pytest.raises(CameraError, match=f"capture failed during a tap: {message}"):
        camera.tap(robot, [0, 0, 5, 0, 0, 0], depth=3.0)
    assert robot.pose.tolist() == [0, 0, 5, 0, 0, 0]
    assert [p[2] for p in robot.trajectory] == [5, 5, 2, 5]
