"""Episode video: frames at robot-time rate, the step written on them, physics untouched."""

import cv2
import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.sim import SimRobot
from clothfold.sim.video import EpisodeVideo

pytestmark = pytest.mark.sim
pytest.importorskip("imageio")  # the viz extra writes MP4


def test_video_frames_follow_robot_time_and_do_not_change_the_physics(sim_config, tmp_path):
    plain, filmed = SimRobot(sim_config), SimRobot(sim_config)
    path = tmp_path / "clip.mp4"
    with EpisodeVideo(filmed, path, fps=20, size=(160, 120)) as video:
        video.narrated.release("left")  # a protocol call names the step
        assert video.label == "release left"
        filmed.step(0.5)
    plain.release("left")
    plain.step(0.5)
    # 1 frame at the start + one per 1/20 s of robot time
    assert video.n_frames == pytest.approx(1 + 20 * plain.time, abs=2)
    np.testing.assert_array_equal(plain.truth()["cloth_vertices"], filmed.truth()["cloth_vertices"])
    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame)
    cap.release()
    assert len(frames) == video.n_frames and frames[0].shape == (120, 160, 3)
    assert np.ptp(np.asarray(frames[-1], dtype=float)) > 50  # an image, not a blank frame


def test_step_callback_validation(sim_config):
    robot = SimRobot(sim_config)
    with pytest.raises(InvalidInputError, match="callback"):
        robot.add_step_callback(3, 0.1)
    with pytest.raises(InvalidInputError, match="period"):
        robot.add_step_callback(print, 0.0)
    robot.remove_step_callback(print)  # not registered: no error
