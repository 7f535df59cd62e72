import numpy as np
import pytest

from clothfold import transforms as tf
from clothfold.errors import InvalidInputError
from clothfold.grasping import (
    BOX_NAMES,
    FEATURE_NAMES,
    GraspPose,
    GripperModel,
    count_points_in_boxes,
    grasp_features,
    hairpin_fold_cloud,
    pad_cover,
    sample_grasp_poses,
)
from grasp_helpers import random_transform

# Hand-built configuration in the gripper frame (identity pose, opening 0.04, margin 0.01):
PTS = np.array(
    [
        [-0.010, 0.015, 0.000],  # A: space, near the left pad (y >= 0.01)
        [-0.030, -0.018, 0.005],  # B: space, near the right pad (y <= -0.01), deepest point
        [-0.020, 0.000, 0.000],  # C: space, middle
        [0.010, 0.000, 0.000],  # D: beyond the fingertips
        [-0.060, 0.000, 0.000],  # E: in the palm box, not in the space box
        [-0.020, 0.000, 0.015],  # F: above the fingers (|z| > 0.01)
    ]
)
NRM = np.array(
    [
        [0.0, 2.0, 0.0],  # A: points at the left pad (+y), length 2 (normalised inside)
        [0.0, 0.6, 0.8],  # B: |n . (-y)| = 0.6, signed -0.6 (points away from the right pad)
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ]
)
EXPECTED = {
    "space_points": 3,
    "left_margin_points": 1,
    "right_margin_points": 1,
    "left_normal_alignment": 1.0,
    "right_normal_alignment": 0.6,
    "palm_gap": 0.03,
    "opening": 0.04,
}


def _pose(T=None):
    p = GraspPose(position=np.zeros(3), rotation=np.eye(3), opening=0.04)
    return p if T is None else p.transform(T)


def test_feature_names_fixed_order():
    assert FEATURE_NAMES == tuple(EXPECTED)


def test_hand_built_configuration():
    X = grasp_features(PTS, NRM, [_pose()])
    assert X.shape == (1, 7) and X.dtype == np.float64
    np.testing.assert_allclose(X[0], list(EXPECTED.values()), atol=1e-12)


def test_signed_normals():
    X = grasp_features(PTS, NRM, [_pose()], signed_normals=True)
    assert X[0, 3] == pytest.approx(1.0) and X[0, 4] == pytest.approx(-0.6)
    # flipping every normal flips the signed features, not the default |dot| ones
    Xf = grasp_features(PTS, -NRM, [_pose()], signed_normals=True)
    np.testing.assert_allclose(Xf[0, 3:5], [-1.0, 0.6])
    np.testing.assert_allclose(
        grasp_features(PTS, -NRM, [_pose()]), grasp_features(PTS, NRM, [_pose()])
    )


def test_margin_changes_regions():
    X = grasp_features(PTS, NRM, [_pose()], margin=0.015)  # regions: y >= 0.005 / y <= -0.005
    np.testing.assert_allclose(X[0, 1:3], [1, 1])
    X = grasp_features(PTS, NRM, [_pose()], margin=0.03)  # now both regions contain C (y = 0)
    np.testing.assert_allclose(X[0, 1:3], [2, 2])
    np.testing.assert_allclose(X[0, 3], (1.0 + 0.0) / 2)


def test_rigid_motion_invariance_and_many_poses():
    rng = np.random.default_rng(2)
    T = random_transform(rng)
    R = T[:3, :3]
    poses = [_pose(T), _pose(tf.compose(T, random_transform(rng, 0.0)))]
    X = grasp_features(tf.transform_points(T, PTS), NRM @ R.T, poses[:1])
    np.testing.assert_allclose(X[0], list(EXPECTED.values()), atol=1e-9)
    X2 = grasp_features(tf.transform_points(T, PTS), NRM @ R.T, poses)
    np.testing.assert_allclose(X2[0], X[0])


def test_empty_space_box_and_empty_pose_list():
    far = GraspPose(position=[1.0, 1.0, 1.0], rotation=np.eye(3), opening=0.05)
    X = grasp_features(PTS, NRM, [far])
    np.testing.assert_allclose(X[0], [0, 0, 0, 0, 0, 0, 0.05])
    assert grasp_features(PTS, NRM, []).shape == (0, len(FEATURE_NAMES))


def test_space_count_agrees_with_box_counts_on_sampled_poses():
    fold = hairpin_fold_cloud()
    s = sample_grasp_poses(fold.points, fold.normals, fold.grasp_point, rng=0, max_samples=64)
    X = grasp_features(fold.points, fold.normals, s.poses)
    g = GripperModel()
    C, H = g.box_arrays([p.opening for p in s.poses])
    counts = count_points_in_boxes(
        fold.points,
        np.array([p.position for p in s.poses]),
        np.array([p.rotation for p in s.poses]),
        C,
        H,
    )
    np.testing.assert_array_equal(X[:, 0], counts[:, BOX_NAMES.index("space")])
    np.testing.assert_array_equal(X[:, 0], [p.counts["space"] for p in s.poses])
    assert np.all(X[:, 1] <= X[:, 0]) and np.all(X[:, 2] <= X[:, 0])
    assert np.all((X[:, 3:5] >= 0) & (X[:, 3:5] <= 1))
    assert np.all((X[:, 5] >= 0) & (X[:, 5] <= g.finger_length))


def test_feature_bad_inputs():
    pose = [_pose()]
    with pytest.raises(InvalidInputError, match="mismatched lengths"):
        grasp_features(PTS, NRM[:3], pose)
    with pytest.raises(InvalidInputError, match="normals: contains 1 NaN"):
        grasp_features(PTS, np.vstack([NRM[:5], [np.nan, 0, 0]]), pose)
    with pytest.raises(InvalidInputError, match="normals: expected non-zero vectors"):
        grasp_features(PTS, np.zeros_like(NRM), pose)
    with pytest.raises(InvalidInputError, match="points: expected at least 1 row"):
        grasp_features(np.zeros((0, 3)), np.zeros((0, 3)), pose)
    with pytest.raises(InvalidInputError, match=r"poses\[1\]: expected a pose"):
        grasp_features(PTS, NRM, [_pose(), np.eye(4)])
    with pytest.raises(InvalidInputError, match="poses: expected a sequence of poses"):
        grasp_features(PTS, NRM, _pose())
    with pytest.raises(InvalidInputError, match=r"poses\.opening: expected values in \[0, 0.09\]"):
        grasp_features(PTS, NRM, [GraspPose(np.zeros(3), np.eye(3), 0.2)])
    with pytest.raises(InvalidInputError, match="margin"):
        grasp_features(PTS, NRM, pose, margin=-0.01)


def test_pad_cover_known_answers():
    # Hand-built: A (x -10 mm, z 0), B (x -30 mm, z +5 mm), C (x -20 mm, z 0) are in the space
    # box; on the default 5 x 2 grid (9 mm x 10 mm cells) they fall in cells (3, 1), (1, 1),
    # (2, 1): 3 of 10 covered. D, E, F are outside the space box and count for nothing.
    assert pad_cover(PTS, [_pose()]).tolist() == [pytest.approx(0.3)]
    assert pad_cover(PTS, [_pose()], cells=(1, 1)).tolist() == [1.0]
    assert pad_cover(PTS[3:], [_pose()]).tolist() == [0.0]
    assert pad_cover(PTS, []).shape == (0,)
    # a full sheet between the pads covers every cell; its edge 1 cm in covers the tip cells
    g = np.linspace(-0.0449, -0.0001, 60)
    X, Z = np.meshgrid(g, np.linspace(-0.0099, 0.0099, 30), indexing="ij")
    sheet = np.stack([X.ravel(), np.zeros(X.size), Z.ravel()], axis=1)
    assert pad_cover(sheet, [_pose()])[0] == 1.0
    edge = sheet[sheet[:, 0] >= -0.0089]
    assert pad_cover(edge, [_pose()])[0] == pytest.approx(0.2)
    # rigid motions move the poses with the cloud
    T = random_transform(np.random.default_rng(2))
    moved = (sheet @ T[:3, :3].T) + T[:3, 3]
    assert pad_cover(moved, [_pose(T)])[0] == 1.0


def test_pad_cover_bad_inputs():
    with pytest.raises(InvalidInputError, match="cells"):
        pad_cover(PTS, [_pose()], cells=(0, 2))
    with pytest.raises(InvalidInputError, match="cells"):
        pad_cover(PTS, [_pose()], cells=(5,))
    with pytest.raises(InvalidInputError, match="cells"):
        pad_cover(PTS, [_pose()], cells=(500, 2))
    with pytest.raises(InvalidInputError, match="points"):
        pad_cover(np.full((3, 3), np.nan), [_pose()])
    with pytest.raises(InvalidInputError, match="gripper"):
        pad_cover(PTS, [_pose()], gripper="pr2")
