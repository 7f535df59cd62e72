from __future__ import annotations

import cv2
import numpy as np
import pytest

from clothfold import transforms as tf
from clothfold.errors import InvalidInputError
from clothfold.interface import View
from clothfold.perception import (
    detect_markers,
    fuse_marker_observations,
    marker_corners_3d,
    marker_positions_3d,
    markers_from_views,
    point_in_marker_frame,
    project_points,
)
from clothfold.perception.synthetic import (
    accordion_curtain,
    look_at,
    marker_patch,
    render_accordion,
    synthetic_cloth_image,
)

K = np.array([[500.0, 0.0, 319.5], [0.0, 500.0, 239.5], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("rotation", [0.0, 20.0, -35.0])
def test_aruco_round_trip_ids_and_corners(rotation):
    s = synthetic_cloth_image(marker_rotation=rotation, rng=0)
    det = detect_markers(s.image)
    np.testing.assert_array_equal(det.ids, s.marker_ids)  # all found, sorted
    assert det.ids.dtype == np.int64 and det.corners.shape == (len(s.marker_ids), 4, 2)
    assert np.abs(det.corners - s.marker_corners).max() < 1.0  # corner order TL, TR, BR, BL
    np.testing.assert_allclose(det.centres, s.marker_corners.mean(axis=1), atol=0.5)
    assert det.rejected_ids.shape == (0,)
    # grey input gives the same detections
    grey = cv2.cvtColor(s.image, cv2.COLOR_RGB2GRAY)
    np.testing.assert_allclose(detect_markers(grey).corners, det.corners)


def test_unknown_ids_are_reported_not_returned():
    s = synthetic_cloth_image(marker_ids=[3, 60, 7, 99, 12], rng=1)
    det = detect_markers(s.image, known_ids=range(50))
    np.testing.assert_array_equal(det.ids, [3, 7, 12])
    np.testing.assert_array_equal(det.rejected_ids, [60, 99])
    assert det.rejected_corners.shape == (2, 4, 2)
    assert len(detect_markers(s.image).ids) == 5


def test_no_markers_and_other_dictionary():
    empty = np.full((120, 160), 200, np.uint8)
    det = detect_markers(empty)
    assert det.ids.shape == (0,) and det.corners.shape == (0, 4, 2) and det.centres.shape == (0, 2)
    img = np.full((200, 200), 230, np.uint8)
    img[70:130, 70:130] = marker_patch(5, 60, dictionary="DICT_6X6_250")
    assert detect_markers(img, dictionary="DICT_6X6_250").ids.tolist() == [5]


def test_centres_are_diagonal_intersections_under_perspective():
    img = np.full((300, 300), 230, np.uint8)
    patch = marker_patch(9, 100)
    src = np.array([[0, 0], [99, 0], [99, 99], [0, 99]], np.float32)
    dst = np.array([[60, 50], [250, 80], [230, 240], [80, 200]], np.float32)
    H = cv2.getPerspectiveTransform(src, dst)
    warped = cv2.warpPerspective(patch, H, (300, 300), borderValue=255)
    cover = cv2.warpPerspective(np.ones_like(patch), H, (300, 300)) > 0
    img[cover] = warped[cover]
    det = detect_markers(img)
    assert det.ids.tolist() == [9]
    true_centre = cv2.perspectiveTransform(np.array([[[49.5, 49.5]]], np.float32), H)[0, 0]
    assert np.linalg.norm(det.centres[0] - true_centre) < 1.0
    assert np.linalg.norm(det.corners[0].mean(axis=0) - true_centre) > 2.0  # the mean is biased


def test_detect_markers_errors():
    with pytest.raises(InvalidInputError, match="image: expected dtype uint8, got float64"):
        detect_markers(np.zeros((10, 10)))
    with pytest.raises(InvalidInputError, match=r"image: expected shape .*got \(10, 10, 4\)"):
        detect_markers(np.zeros((10, 10, 4), np.uint8))
    with pytest.raises(InvalidInputError, match="dictionary: expected one of"):
        detect_markers(np.zeros((10, 10), np.uint8), dictionary="DICT_NOPE")
    with pytest.raises(InvalidInputError, match="unknown DetectorParameters attribute"):
        detect_markers(np.zeros((10, 10), np.uint8), parameters={"bogus": 1})
    with pytest.raises(InvalidInputError, match="known_ids"):
        detect_markers(np.zeros((10, 10), np.uint8), known_ids=[-1])


def _plane_scene():
    s = synthetic_cloth_image(rng=2)
    det = detect_markers(s.image)
    depth = np.full(s.image.shape[:2], 1.5)
    T_world_camera = tf.make_pose(tf.rot_z(0.4), [0.1, 0.2, 2.0])  # camera -z = world -z: down
    return s, det, depth, T_world_camera


def test_marker_positions_on_a_plane_and_robust_to_holes():
    _, det, depth, T_world_camera = _plane_scene()
    mp = marker_positions_3d(det, depth, K, T_world_camera)
    assert mp.valid.all()
    # the projection of the 3D centre is the detected centre, and it lies on the plane z = 0.5
    np.testing.assert_allclose(
        project_points(mp.positions, K, T_world_camera), det.centres, atol=1e-6
    )
    np.testing.assert_allclose(mp.positions[:, 2], 0.5, atol=1e-9)
    # holes (0, NaN, inf) and far returns inside a marker do not move it
    noisy = depth.copy()
    rng = np.random.default_rng(0)
    bad = rng.random(depth.shape) < 0.3
    noisy[bad] = rng.choice([0.0, np.nan, np.inf, 80.0], size=int(bad.sum()))
    mp2 = marker_positions_3d(det, noisy, K, T_world_camera)
    assert mp2.valid.all()
    np.testing.assert_allclose(mp2.positions, mp.positions, atol=1e-9)
    # a marker without depth is invalid, not an error
    c = det.corners[0]
    u0, v0 = np.floor(c.min(0)).astype(int) - 2
    u1, v1 = np.ceil(c.max(0)).astype(int) + 2
    holes = depth.copy()
    holes[v0:v1, u0:u1] = np.nan
    mp3 = marker_positions_3d(det, holes, K, T_world_camera)
    assert not mp3.valid[0] and np.isnan(mp3.positions[0]).all() and mp3.valid[1:].all()
    # beyond max_range is invalid too
    assert not marker_positions_3d(det, depth, K, T_world_camera, max_range=1.0).valid.any()


def test_marker_positions_errors():
    _, det, depth, T_world_camera = _plane_scene()
    with pytest.raises(InvalidInputError, match=r"detections: expected shape \(K, 4, 2\)"):
        marker_positions_3d(np.zeros((3, 4)), depth, K, T_world_camera)
    with pytest.raises(InvalidInputError, match=r"depth: expected shape \(H, W\)"):
        marker_positions_3d(det, depth[0], K, T_world_camera)
    with pytest.raises(InvalidInputError, match="camera_pose"):
        marker_positions_3d(det, depth, K, np.eye(3))
    with pytest.raises(InvalidInputError, match="min_valid_fraction"):
        marker_positions_3d(det, depth, K, T_world_camera, min_valid_fraction=0.0)
    empty = marker_positions_3d(np.zeros((0, 4, 2)), depth, K, T_world_camera)
    assert empty.positions.shape == (0, 3) and empty.valid.shape == (0,)


def test_fusion_over_rotated_views_recovers_gripper_frame_positions():
    rng = np.random.default_rng(5)
    local = rng.uniform(-0.2, 0.2, (6, 3)) + np.array([0, 0, -0.3])  # markers on the hanging shirt
    marker_ids = np.array([4, 11, 17, 23, 30, 41])
    ids, pos, view, poses = [], [], [], []
    for v, yaw in enumerate(np.linspace(0, 2 * np.pi, 8, endpoint=False)):
        T_world_gripper = tf.make_pose(tf.rot_z(yaw), [0.5, -0.1, 1.3])
        poses.append(T_world_gripper)
        seen = rng.random(6) < 0.7
        for i in np.flatnonzero(seen):
            ids.append(marker_ids[i])
            p_world = tf.transform_points(T_world_gripper, local[i][None])[0]
            pos.append(p_world + rng.normal(0, 0.001, 3))
            view.append(v)
    # one gross outlier observation of marker 17
    ids.append(17)
    pos.append([3.0, 3.0, 3.0])
    view.append(0)
    fused = fuse_marker_observations(ids, pos, np.stack(poses), view_index=view)
    order = np.searchsorted(marker_ids, fused.ids)
    np.testing.assert_array_equal(fused.ids, np.unique(ids))
    assert np.abs(fused.positions - local[order]).max() < 0.004
    counts = np.bincount(np.searchsorted(fused.ids, ids), minlength=len(fused.ids))
    np.testing.assert_array_equal(fused.counts, counts)
    # the same observations given per observation (M, 4, 4) give the same answer
    per_obs = np.stack(poses)[view]
    f2 = fuse_marker_observations(ids, pos, per_obs)
    np.testing.assert_allclose(f2.positions, fused.positions)
    # without the gripper-frame mapping (world frame) the turned views would not agree
    world = fuse_marker_observations(ids, pos, np.tile(np.eye(4), (len(ids), 1, 1)))
    assert np.abs(world.positions - local[order]).max() > 0.1
    # min_count drops rarely seen ids
    assert (fuse_marker_observations(ids, pos, per_obs, min_count=6).counts >= 6).all()


def test_fusion_validity_and_errors():
    T_world_gripper = np.tile(np.eye(4), (2, 1, 1))
    f = fuse_marker_observations(
        [1, 1], [[0, 0, 0], [np.nan, 0, 0]], T_world_gripper, valid=np.array([True, False])
    )
    assert f.ids.tolist() == [1] and f.counts.tolist() == [1]
    with pytest.raises(InvalidInputError, match="marked valid contain NaN"):
        fuse_marker_observations([1, 1], [[0, 0, 0], [np.nan, 0, 0]], T_world_gripper)
    with pytest.raises(InvalidInputError, match="gripper_poses: expected shape"):
        fuse_marker_observations([1], [[0, 0, 0]], np.eye(4))
    with pytest.raises(InvalidInputError, match="view_index"):
        fuse_marker_observations([1], [[0, 0, 0]], T_world_gripper, view_index=[5])
    with pytest.raises(InvalidInputError, match=r"positions: expected shape \(1, 3\)"):
        fuse_marker_observations([1], [[0, 0]], T_world_gripper[:1])
    empty = fuse_marker_observations(np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 4, 4)))
    assert len(empty) == 0 and empty.positions.shape == (0, 3)


def test_markers_from_views_on_a_turning_curtain():
    cur = accordion_curtain(
        3, panel_width=0.14, height=0.3, z_top=0.0, marker_ids=[5, 6, 7], marker_side=0.06
    )
    grip = np.array([0.0, 0.3, 1.2])
    T_world_camera = look_at([0.0, -0.45, 1.1], grip + np.array([0, 0, -0.15]))
    views = []
    for yaw in (0.0, 0.25, -0.25):
        # the curtain hangs from the gripper: render it in the gripper frame
        T_world_gripper = tf.make_pose(tf.rot_z(yaw), grip)
        T_gripper_camera = tf.compose(tf.invert(T_world_gripper), T_world_camera)
        v = render_accordion(cur, T_gripper_camera, shape=(240, 320), rng=0)
        views.append(
            View(v.rgb, v.depth, v.mask, v.intrinsics, T_world_camera, T_world_gripper, arm="left")
        )
    fused = markers_from_views(views, known_ids=[5, 6, 7])
    assert fused.ids.tolist() == [5, 6, 7]
    assert (fused.counts >= 2).all()
    true = np.array([cur.panel_point(j, 0.5, 0.5) for j in range(3)])
    assert np.linalg.norm(fused.positions - true, axis=1).max() < 0.006
    with pytest.raises(InvalidInputError, match="views: expected at least 1 view"):
        markers_from_views([])


def test_marker_vertices_of_reports_unknown_ids():
    from clothfold.perception import marker_vertices_of

    verts, known = marker_vertices_of([2, 5, 77], {2: 10, 5: 31})
    np.testing.assert_array_equal(verts, [10, 31, -1])
    np.testing.assert_array_equal(known, [True, True, False])
    with pytest.raises(InvalidInputError, match="marker_vertices: expected a mapping"):
        marker_vertices_of([1], [3])


def test_non_contiguous_and_flipped_images():
    s = synthetic_cloth_image(rng=3)
    flipped = s.image[:, ::-1]  # a negative-stride view gives what its contiguous copy gives
    np.testing.assert_array_equal(detect_markers(flipped).ids, detect_markers(flipped.copy()).ids)
    strided = np.repeat(np.repeat(s.image, 2, axis=0), 2, axis=1)[::2, ::2]
    np.testing.assert_array_equal(detect_markers(strided).ids, s.marker_ids)


def test_single_channel_image_with_a_channel_axis_is_grey():
    s = synthetic_cloth_image(rng=0)
    grey = cv2.cvtColor(s.image, cv2.COLOR_RGB2GRAY)
    a = detect_markers(grey)
    b = detect_markers(grey[:, :, None])
    assert len(a.ids) > 0
    np.testing.assert_array_equal(a.ids, b.ids)
    np.testing.assert_array_equal(a.corners, b.corners)


def _curtain_views(yaws=(0.0, 0.25, -0.25)):
    cur = accordion_curtain(
        3, panel_width=0.14, height=0.3, z_top=0.0, marker_ids=[5, 6, 7], marker_side=0.06
    )
    grip = np.array([0.0, 0.3, 1.2])
    T_world_camera = look_at([0.0, -0.45, 1.1], grip + np.array([0, 0, -0.15]))
    views = []
    for yaw in yaws:
        T_world_gripper = tf.make_pose(tf.rot_z(yaw), grip)
        T_gripper_camera = tf.compose(tf.invert(T_world_gripper), T_world_camera)
        v = render_accordion(cur, T_gripper_camera, shape=(240, 320), rng=0)
        views.append(
            View(v.rgb, v.depth, v.mask, v.intrinsics, T_world_camera, T_world_gripper, arm="left")
        )
    return cur, views


def _unit(x):
    return x / np.linalg.norm(x)


def test_marker_corners_lie_on_the_tilted_panels_and_give_the_markers_orientation():
    cur, views = _curtain_views((0.0,))
    v = views[0]
    det = detect_markers(v.rgb, known_ids=[5, 6, 7])
    T_gripper_camera = tf.compose(tf.invert(v.gripper_pose), v.camera_pose)
    C = marker_corners_3d(det, v.depth, v.intrinsics, T_gripper_camera)
    assert C.shape == (3, 4, 3) and np.isfinite(C).all()
    for k, j in enumerate(det.ids - 5):
        a, b = cur.panel_point(j, 0.0, 0.0), cur.panel_point(j, 1.0, 0.0)
        across = _unit(b - a)  # the panel's top edge (panels at +-30 degrees to x)
        normal = np.cross(across, [0.0, 0.0, 1.0])
        assert np.abs((C[k] - a) @ normal).max() < 0.006  # on the panel's plane
        np.testing.assert_allclose(C[k].mean(axis=0), cur.panel_point(j), atol=0.003)
        sides = np.linalg.norm(np.roll(C[k], -1, axis=0) - C[k], axis=1)
        np.testing.assert_allclose(sides, 0.06, atol=0.008)
        # the printed frame: u along the top edge, v straight down
        assert _unit(C[k][1] - C[k][0]) @ across > np.cos(np.deg2rad(10))
        assert _unit(C[k][3] - C[k][0]) @ [0.0, 0.0, -1.0] > np.cos(np.deg2rad(5))
        # 15 cm up the panel from the marker's centre: the panel's top
        top = point_in_marker_frame(C[k], [0.0, -0.15], C[k].mean(axis=0))
        np.testing.assert_allclose(top, cur.panel_point(j, 0.5, 0.0), atol=0.01)
    # a marker without depth at a corner has no corners; the others are unchanged
    holes = v.depth.copy()
    u, w = np.rint(det.corners[0, 2]).astype(int)
    holes[w - 4 : w + 5, u - 4 : u + 5] = np.nan
    C2 = marker_corners_3d(det, holes, v.intrinsics, T_gripper_camera)
    assert np.isnan(C2[0]).all() and np.allclose(C2[1:], C[1:])


def test_markers_from_views_fuses_the_corners_in_the_gripper_frame():
    _, views = _curtain_views()
    fused = markers_from_views(views, known_ids=[5, 6, 7])
    assert fused.corners.shape == (3, 4, 3) and np.isfinite(fused.corners).all()
    np.testing.assert_allclose(fused.corners.mean(axis=1), fused.positions, atol=0.004)
    for k in range(3):
        v_axis = _unit(fused.corners[k, 3] - fused.corners[k, 0])
        assert v_axis @ [0.0, 0.0, -1.0] > np.cos(np.deg2rad(5))  # turned views agree


def test_marker_corners_and_marker_frame_errors():
    _, det, depth, T_world_camera = _plane_scene()
    with pytest.raises(InvalidInputError, match="inset"):
        marker_corners_3d(det, depth, K, T_world_camera, inset=1.0)
    with pytest.raises(InvalidInputError, match="window"):
        marker_corners_3d(det, depth, K, T_world_camera, window=-1)
    assert marker_corners_3d(np.zeros((0, 4, 2)), depth, K, T_world_camera).shape == (0, 4, 3)
    # the plane scene: every corner at z = 0.5, like the centres
    C = marker_corners_3d(det, depth, K, T_world_camera)
    np.testing.assert_allclose(C[..., 2], 0.5, atol=1e-9)
    np.testing.assert_allclose(
        project_points(C.reshape(-1, 3), K, T_world_camera), det.corners.reshape(-1, 2), atol=1e-6
    )
    with pytest.raises(InvalidInputError, match="corners: expected a marker with non-zero"):
        point_in_marker_frame(np.zeros((4, 3)), [0.0, 0.01])
    with pytest.raises(InvalidInputError, match=r"uv: expected shape \(2,\)"):
        point_in_marker_frame(C[0], [0.0, 0.01, 0.0])
    # fusion: corners must match the observations
    with pytest.raises(InvalidInputError, match=r"corners: expected shape \(1, 4, 3\)"):
        fuse_marker_observations([1], [[0, 0, 0]], np.eye(4)[None], corners=np.zeros((2, 4, 3)))


def test_point_in_marker_frame_turns_with_the_marker():
    rng = np.random.default_rng(3)
    square = np.array([[-1, 1, 0], [1, 1, 0], [1, -1, 0], [-1, -1, 0]], float) * 0.025
    uv = np.array([0.01, -0.04])
    base = point_in_marker_frame(square, uv)
    np.testing.assert_allclose(base, [0.01, 0.04, 0.0])
    for _ in range(5):
        R = tf.rotation_between([0.0, 0.0, 1.0], rng.normal(size=3)) @ tf.rot_z(rng.uniform(-3, 3))
        T = tf.make_pose(R, rng.uniform(-1, 1, 3))
        moved = point_in_marker_frame(tf.transform_points(T, square), uv)
        np.testing.assert_allclose(moved, tf.transform_points(T, base[None])[0], atol=1e-12)
