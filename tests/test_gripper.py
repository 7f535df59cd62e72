import pickle

import numpy as np
import pytest

from clothfold import transforms as tf
from clothfold.errors import InvalidInputError
from clothfold.grasping import BOX_NAMES, GraspPose, GripperModel, count_points_in_boxes
from clothfold.interface import PoseLike
from grasp_helpers import brute_box_counts, random_rotation, random_transform


def test_default_dimensions_and_palm_width():
    g = GripperModel()
    assert (g.max_opening, g.finger_length, g.finger_thickness) == (0.09, 0.045, 0.01)
    assert (g.finger_height, g.palm_depth, g.palm_height) == (0.02, 0.04, 0.04)
    assert g.palm_width == pytest.approx(0.11)
    assert GripperModel(max_opening=0.05, finger_thickness=0.005).palm_width == pytest.approx(0.06)
    assert GripperModel(palm_width=0.2).palm_width == 0.2


@pytest.mark.parametrize("field", ["max_opening", "finger_length", "palm_depth", "palm_width"])
@pytest.mark.parametrize("value", [0.0, -0.01, float("nan"), float("inf")])
def test_invalid_dimensions_raise(field, value):
    with pytest.raises(InvalidInputError, match=f"gripper.{field}"):
        GripperModel(**{field: value})


def test_boxes_known_geometry():
    g = GripperModel()
    b = g.boxes(0.05)
    assert list(b) == list(BOX_NAMES)
    np.testing.assert_allclose(b["left_finger"][0], [-0.0225, 0.03, 0.0])
    np.testing.assert_allclose(b["right_finger"][0], [-0.0225, -0.03, 0.0])
    np.testing.assert_allclose(b["left_finger"][1], [0.0225, 0.005, 0.01])
    np.testing.assert_allclose(b["palm"][0], [-0.065, 0.0, 0.0])
    np.testing.assert_allclose(b["palm"][1], [0.02, 0.055, 0.02])
    np.testing.assert_allclose(b["space"][0], [-0.0225, 0.0, 0.0])
    np.testing.assert_allclose(b["space"][1], [0.0225, 0.025, 0.01])
    # fingertips at x = 0, fingers touch the space box, palm right behind the fingers
    c, h = b["left_finger"]
    assert c[0] + h[0] == pytest.approx(0.0)
    assert c[1] - h[1] == pytest.approx(b["space"][1][1])
    assert b["palm"][0][0] + b["palm"][1][0] == pytest.approx(-g.finger_length)
    # default opening = max opening
    np.testing.assert_allclose(g.boxes()["space"][1][1], 0.045)


@pytest.mark.parametrize("opening", [-0.001, 0.1, float("nan")])
def test_boxes_rejects_bad_opening(opening):
    with pytest.raises(InvalidInputError, match="opening"):
        GripperModel().boxes(opening)


def test_bounding_radius_holds_every_corner():
    g = GripperModel()
    c, h = g.box_arrays()
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    corners = (c[0][:, None] + signs[None] * h[0][:, None]).reshape(-1, 3)
    assert np.linalg.norm(corners, axis=1).max() == pytest.approx(g.bounding_radius())


def _random_setup(rng, n_points=800, n_poses=23):
    pts = rng.uniform(-0.08, 0.08, (n_points, 3))
    pos = rng.uniform(-0.03, 0.03, (n_poses, 3))
    rot = np.stack([random_rotation(rng) for _ in range(n_poses)])
    openings = rng.uniform(0.0, 0.09, n_poses)
    return pts, pos, rot, openings


def test_counts_match_independent_loop():
    rng = np.random.default_rng(3)
    g = GripperModel()
    pts, pos, rot, openings = _random_setup(rng)
    C, H = g.box_arrays(openings)
    counts = count_points_in_boxes(pts, pos, rot, C, H, chunk_size=5)
    assert counts.shape == (23, 4) and counts.dtype == np.int64
    assert counts.sum() > 50  # the test exercises non-empty boxes
    for i in range(len(pos)):
        ref = brute_box_counts(pts, pos[i], rot[i], openings[i], g)
        assert counts[i].tolist() == [ref[k] for k in BOX_NAMES]


def test_broadcast_boxes_and_faces_are_closed():
    g = GripperModel()
    C, H = g.box_arrays(0.04)
    # on the space box's pad face (y = 0.02), on the fingertip plane, just beyond the tips,
    # inside the left finger
    pts = np.array([[-0.01, 0.02, 0.0], [0.0, 0.0, 0.0], [0.0001, 0.0, 0.0], [-0.01, 0.021, 0.0]])
    counts = count_points_in_boxes(pts, np.zeros((2, 3)), np.stack([np.eye(3)] * 2), C, H)
    assert counts.tolist() == [[1, 0, 0, 2]] * 2


def test_counts_invariant_under_rigid_motion():
    rng = np.random.default_rng(5)
    pts, pos, rot, openings = _random_setup(rng, 500, 10)
    C, H = GripperModel().box_arrays(openings)
    before = count_points_in_boxes(pts, pos, rot, C, H)
    T = random_transform(rng)
    R = T[:3, :3]
    moved_pts, moved_pos = tf.transform_points(T, pts), tf.transform_points(T, pos)
    after = count_points_in_boxes(moved_pts, moved_pos, R @ rot, C, H)
    np.testing.assert_array_equal(before, after)


def test_zero_poses_and_tree_reuse():
    from scipy.spatial import cKDTree

    pts = np.random.default_rng(0).uniform(-0.05, 0.05, (100, 3))
    C, H = GripperModel().box_arrays()
    assert count_points_in_boxes(pts, np.zeros((0, 3)), np.zeros((0, 3, 3)), C, H).shape == (0, 4)
    a = count_points_in_boxes(pts, np.zeros((1, 3)), np.eye(3)[None], C, H)
    b = count_points_in_boxes(pts, np.zeros((1, 3)), np.eye(3)[None], C, H, tree=cKDTree(pts))
    np.testing.assert_array_equal(a, b)
    with pytest.raises(InvalidInputError, match="tree"):
        count_points_in_boxes(pts, np.zeros((1, 3)), np.eye(3)[None], C, H, tree=cKDTree(pts[:5]))


def test_count_bad_inputs():
    g = GripperModel()
    C, H = g.box_arrays()
    pts = np.zeros((5, 3))
    one = (np.zeros((1, 3)), np.eye(3)[None])
    with pytest.raises(InvalidInputError, match=r"points: expected shape \(N, 3\), got \(5, 2\)"):
        count_points_in_boxes(np.zeros((5, 2)), *one, C, H)
    with pytest.raises(InvalidInputError, match="points: contains 1 NaN"):
        count_points_in_boxes(np.array([[np.nan, 0, 0]]), *one, C, H)
    with pytest.raises(InvalidInputError, match="points: expected at least 1 row"):
        count_points_in_boxes(np.zeros((0, 3)), *one, C, H)
    with pytest.raises(InvalidInputError, match=r"rotations: expected shape \(1, 3, 3\)"):
        count_points_in_boxes(pts, np.zeros((1, 3)), np.eye(3), C, H)
    with pytest.raises(InvalidInputError, match="rotations: expected rotation matrices"):
        count_points_in_boxes(pts, np.zeros((1, 3)), 2 * np.eye(3)[None], C, H)
    with pytest.raises(InvalidInputError, match="rotations: expected rotation matrices"):
        count_points_in_boxes(pts, np.zeros((1, 3)), -np.eye(3)[None], C, H)
    with pytest.raises(InvalidInputError, match=r"centres: expected shape \(1 or 1, B, 3\)"):
        count_points_in_boxes(pts, *one, C[0], H)
    with pytest.raises(InvalidInputError, match="half_extents: expected 4 boxes"):
        count_points_in_boxes(pts, *one, C, H[:, :2])
    with pytest.raises(InvalidInputError, match="half_extents: expected values >= 0"):
        count_points_in_boxes(pts, *one, C, -H)
    with pytest.raises(InvalidInputError, match="chunk_size: expected an integer >= 1, got 0"):
        count_points_in_boxes(pts, *one, C, H, chunk_size=0)


def test_grasp_pose_frames_and_protocol():
    rng = np.random.default_rng(1)
    R = random_rotation(rng)
    pose = GraspPose(position=[0.1, 0.2, 0.3], rotation=R, opening=0.03, counts={"space": 12})
    assert isinstance(pose, PoseLike)
    np.testing.assert_allclose(pose.approach, R[:, 0])
    np.testing.assert_allclose(np.cross(pose.approach, pose.closing), pose.height_axis, atol=1e-12)
    T = random_transform(rng)
    moved = pose.transform(T)
    np.testing.assert_allclose(moved.as_matrix(), T @ pose.as_matrix(), atol=1e-12)
    assert moved.opening == 0.03 and moved.counts["space"] == 12
    back = moved.transform(tf.invert(T))
    np.testing.assert_allclose(back.position, pose.position, atol=1e-12)
    assert np.isnan(pose.score) and pose.with_score(1.5).score == 1.5
    with pytest.raises(ValueError):
        pose.position[0] = 1.0  # read-only
    clone = pickle.loads(pickle.dumps(moved))  # poses travel to worker processes
    np.testing.assert_array_equal(clone.as_matrix(), moved.as_matrix())
    assert clone.counts == {"space": 12}


def test_grasp_pose_bad_inputs():
    with pytest.raises(InvalidInputError, match="rotation: expected a rotation matrix"):
        GraspPose(position=np.zeros(3), rotation=np.diag([1.0, 1.0, -1.0]), opening=0.01)
    with pytest.raises(InvalidInputError, match=r"position: expected shape \(3,\), got \(2,\)"):
        GraspPose(position=np.zeros(2), rotation=np.eye(3), opening=0.01)
    with pytest.raises(InvalidInputError, match="opening: expected a finite value >= 0"):
        GraspPose(position=np.zeros(3), rotation=np.eye(3), opening=-0.01)
    with pytest.raises(InvalidInputError, match="T: expected last row"):
        GraspPose(np.zeros(3), np.eye(3), 0.01).transform(np.vstack([np.eye(4)[:3], [1, 0, 0, 1]]))
