"""The robot interface's plain data: a View keeps one source of gripper poses, no ground truth."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.interface import GraspOutcome, View


def _images():
    z = np.zeros((4, 5))
    return np.zeros((4, 5, 3), np.uint8), z, z > 0, np.eye(3), np.eye(4)


def _pose(x: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, 0.0, 1.0)
    return T


def test_gripper_pose_is_the_named_arms_entry_of_gripper_poses():
    A, B = _pose(0.1), _pose(0.2)
    v = View(*_images(), A, arm="left", gripper_poses={"right": B})
    assert v.gripper_poses.keys() == {"left", "right"}
    assert v.gripper_pose is v.gripper_poses["left"]
    np.testing.assert_array_equal(v.gripper_pose, A)
    w = View(*_images(), arm="right", gripper_poses={"left": A, "right": B})
    np.testing.assert_array_equal(w.gripper_pose, B)


def test_replace_keeps_one_source():
    A, B = _pose(0.1), _pose(0.2)
    v = View(*_images(), arm="left", gripper_poses={"left": A, "right": B})
    moved = dataclasses.replace(v, gripper_pose=_pose(0.3))  # the named arm's pose
    np.testing.assert_array_equal(moved.gripper_poses["left"], _pose(0.3))
    np.testing.assert_array_equal(moved.gripper_poses["right"], B)
    swapped = dataclasses.replace(v, arm="right")
    np.testing.assert_array_equal(swapped.gripper_pose, B)
    assert dataclasses.replace(v, camera="left_forearm").camera == "left_forearm"


def test_no_holder_means_the_identity():
    v = View(*_images())
    assert v.arm is None and dict(v.gripper_poses) == {}
    np.testing.assert_array_equal(v.gripper_pose, np.eye(4))


def test_view_rejects_a_pose_without_its_arm():
    with pytest.raises(InvalidInputError, match="arm"):
        View(*_images(), _pose(0.1))
    with pytest.raises(InvalidInputError, match="arm"):
        View(*_images(), _pose(0.1), arm="middle")


def test_no_ground_truth_on_the_algorithms_types():
    assert "truth" not in {f.name for f in dataclasses.fields(View)}
    assert "truth" not in {f.name for f in dataclasses.fields(GraspOutcome)}
    with pytest.raises(TypeError):
        GraspOutcome(True, truth={})  # type: ignore[call-arg]
