from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from clothfold import transforms as tf
from clothfold.errors import InvalidInputError
from clothfold.interface import View
from clothfold.perception import (
    PointCloud,
    depth_to_points,
    estimate_normals,
    pixel_rays,
    project_points,
    register_views,
    remove_outliers,
    valid_depth,
    voxel_downsample,
)
from clothfold.perception.synthetic import accordion_curtain, look_at, render_accordion

K = np.array([[300.0, 0.0, 79.5], [0.0, 280.0, 61.0], [0.0, 0.0, 1.0]])


def _rot(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return tf.axis_angle_matrices(axis, [angle])[0]


def test_convention_known_answer():
    depth = np.full((3, 3), 2.0)
    Kc = np.array([[100.0, 0, 1.0], [0, 50.0, 1.0], [0, 0, 1]])
    P = depth_to_points(depth, Kc)
    # row-major: pixel (u, v) = (1, 1) is the principal point -> straight ahead along -z
    np.testing.assert_allclose(P[4], [0.0, 0.0, -2.0])
    np.testing.assert_allclose(P[5], [2.0 / 100.0, 0.0, -2.0])  # u + 1: x right
    np.testing.assert_allclose(P[7], [0.0, -2.0 / 50.0, -2.0])  # v + 1 (down): y negative


def test_depth_points_projection_round_trip():
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.5, 3.0, (120, 160))
    T = tf.make_pose(_rot([0.3, -1.0, 0.5], 0.8), [0.2, -1.0, 1.5])
    P = depth_to_points(depth, K, camera_pose=T)
    uv = project_points(P, K, T)
    vv, uu = np.mgrid[0:120, 0:160]
    np.testing.assert_allclose(uv, np.column_stack([uu.ravel(), vv.ravel()]), atol=1e-8)
    # depth along the optical axis is recovered
    cam = tf.inverse_transform_points(T, P)
    np.testing.assert_allclose(-cam[:, 2], depth.ravel(), rtol=1e-12)
    # the rays through the pixels pass through the points
    o, d = pixel_rays(uv, K, T)
    v = P - o
    cross = np.linalg.norm(np.cross(v, d), axis=1)
    assert cross.max() < 1e-9 and np.all(np.einsum("ij,ij->i", v, d) > 0)


def test_invalid_depth_is_skipped():
    depth = np.full((4, 5), 1.0)
    depth[0, 0] = np.nan
    depth[1, 1] = 0.0
    depth[2, 2] = np.inf
    depth[3, 3] = -1.0
    depth[3, 4] = 50.0
    P = depth_to_points(depth, K, max_range=10.0)
    assert P.shape == (15, 3)
    assert np.isfinite(P).all()
    ok = valid_depth(depth, max_range=10.0)
    assert ok.sum() == 15 and not ok[0, 0] and not ok[3, 4]
    mask = np.zeros((4, 5), bool)
    mask[0] = True
    assert depth_to_points(depth, K, mask=mask).shape == (4, 3)
    assert depth_to_points(depth, K, mask=np.zeros((4, 5), bool)).shape == (0, 3)


def test_project_points_behind_camera_is_nan():
    uv = project_points([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]], K)
    np.testing.assert_allclose(uv[0], [K[0, 2], K[1, 2]])
    assert np.isnan(uv[1]).all()


def test_cloud_errors():
    with pytest.raises(InvalidInputError, match=r"depth: expected shape \(H, W\), got \(4,\)"):
        depth_to_points(np.ones(4), K)
    with pytest.raises(InvalidInputError, match="depth: expected a real-valued"):
        depth_to_points(np.ones((4, 4), dtype=bool), K)
    with pytest.raises(InvalidInputError, match=r"intrinsics: expected shape \(3, 3\)"):
        depth_to_points(np.ones((4, 4)), np.eye(2))
    with pytest.raises(InvalidInputError, match="fx"):
        depth_to_points(np.ones((4, 4)), np.diag([0.0, 1.0, 1.0]))
    with pytest.raises(InvalidInputError, match=r"mask: expected shape \(4, 4\), got \(3, 4\)"):
        depth_to_points(np.ones((4, 4)), K, mask=np.ones((3, 4), bool))
    with pytest.raises(InvalidInputError, match="mask: expected dtype bool"):
        depth_to_points(np.ones((4, 4)), K, mask=np.ones((4, 4)))
    with pytest.raises(InvalidInputError, match="camera_pose"):
        depth_to_points(np.ones((4, 4)), K, camera_pose=np.ones((4, 4)))
    with pytest.raises(InvalidInputError, match="image is empty"):
        depth_to_points(np.ones((0, 4)), K)
    with pytest.raises(InvalidInputError, match="points: contains 1 NaN"):
        project_points([[np.nan, 0, -1]], K)


def test_voxel_downsample_known_answer_and_extras():
    P = np.array([[0.01, 0.01, 0.01], [0.03, 0.03, 0.03], [0.11, 0.0, 0.0], [0.12, 0.02, 0.04]])
    col = np.array([[1.0, 0], [3.0, 0], [5.0, 2], [7.0, 4]])
    vd = voxel_downsample(P, 0.1, extras=[col])
    np.testing.assert_allclose(vd.points, [[0.02, 0.02, 0.02], [0.115, 0.01, 0.02]])
    np.testing.assert_allclose(vd.extras[0], [[2.0, 0], [6.0, 3]])
    np.testing.assert_array_equal(vd.inverse, [0, 0, 1, 1])
    np.testing.assert_array_equal(vd.counts, [2, 2])
    # permutation invariant
    perm = np.array([3, 1, 0, 2])
    np.testing.assert_allclose(voxel_downsample(P[perm], 0.1).points, vd.points)
    assert voxel_downsample(np.zeros((0, 3)), 0.1).points.shape == (0, 3)
    with pytest.raises(InvalidInputError, match="voxel_size"):
        voxel_downsample(P, 0.0)
    with pytest.raises(InvalidInputError, match=r"extras\[0\]: expected 4 rows"):
        voxel_downsample(P, 0.1, extras=[np.zeros(3)])


def test_remove_outliers_drops_far_points():
    rng = np.random.default_rng(2)
    plane = np.column_stack([rng.uniform(0, 0.3, (2000, 2)), rng.normal(0, 0.001, 2000)])
    outliers = rng.uniform(-1, 1, (40, 3)) + np.array([0, 0, 1.0])
    keep = remove_outliers(np.vstack([plane, outliers]), k=16, std_ratio=2.0)
    assert keep[:2000].mean() > 0.97
    assert not keep[2000:].any()
    with pytest.raises(InvalidInputError, match="k: expected an integer >= 1"):
        remove_outliers(plane, k=0)


def _angle_deg(a, b):
    return np.degrees(np.arccos(np.clip(np.abs(np.einsum("ij,ij->i", a, b)), 0, 1)))


def test_normals_of_a_noisy_plane():
    rng = np.random.default_rng(3)
    R = _rot([1, 2, 3], 0.9)
    local = np.column_stack([rng.uniform(-0.2, 0.2, (6000, 2)), rng.normal(0, 0.0005, 6000)])
    P = local @ R.T + [0.5, 0.1, 1.0]
    true = np.tile(R[:, 2], (len(P), 1))
    viewpoint = np.array([0.5, 0.1, 1.0]) + 2.0 * R[:, 2]
    N = estimate_normals(P, radius=0.02, viewpoints=viewpoint)
    assert _angle_deg(N, true).mean() < 2.0
    assert np.all(N @ R[:, 2] > 0)  # oriented towards the camera
    np.testing.assert_allclose(np.linalg.norm(N, axis=1), 1.0)


def test_normals_of_a_cylinder_oriented_to_per_point_viewpoints():
    rng = np.random.default_rng(4)
    th = rng.uniform(0, 2 * np.pi, 8000)
    z = rng.uniform(0, 0.4, 8000)
    r = 0.1
    P = np.column_stack([r * np.cos(th), r * np.sin(th), z]) + rng.normal(0, 0.0005, (8000, 3))
    true = np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)])
    vps = P + 0.5 * true  # each point seen from outside
    N = estimate_normals(P, radius=0.015, viewpoints=vps)
    assert _angle_deg(N, true).mean() < 5.0
    assert np.mean(np.einsum("ij,ij->i", N, true) > 0) > 0.99


def test_normals_isolated_points_are_nan_and_errors():
    P = np.array([[0, 0, 0], [0.001, 0, 0], [0, 0.001, 0], [1.0, 1.0, 1.0]])
    N = estimate_normals(P, radius=0.01)
    assert np.isnan(N[3]).all()
    np.testing.assert_allclose(np.abs(N[0]), [0, 0, 1], atol=1e-9)
    with pytest.raises(InvalidInputError, match="radius"):
        estimate_normals(P, radius=0)
    with pytest.raises(InvalidInputError, match=r"viewpoints: expected shape \(4, 3\)"):
        estimate_normals(P, radius=0.1, viewpoints=np.zeros((2, 3)))
    with pytest.raises(InvalidInputError, match="points: contains"):
        estimate_normals([[np.nan, 0, 0]], radius=0.1)
    assert estimate_normals(np.zeros((0, 3)), radius=0.1).shape == (0, 3)


def _scan_views(yaws, shape=(96, 128)):
    """A curtain held by a gripper turned to several yaws, seen by one fixed camera."""
    cur = accordion_curtain(3, panel_width=0.1, height=0.3, z_top=0.0)
    grip = np.array([0.0, 0.3, 1.2])
    T_world_camera = look_at([0.0, -0.6, 1.1], grip + np.array([0, 0, -0.15]))
    views = []
    for yaw in yaws:
        T_world_gripper = tf.make_pose(tf.rot_z(yaw), grip)
        # the curtain is fixed in the gripper frame: render it from the camera's pose relative
        # to the gripper, then store the world poses in the view
        T_gripper_camera = tf.compose(tf.invert(T_world_gripper), T_world_camera)
        v = render_accordion(cur, T_gripper_camera, shape=shape, rng=0)
        views.append(
            View(
                v.rgb,
                v.depth,
                v.mask,
                v.intrinsics,
                T_world_camera,
                T_world_gripper,
                arm="left",
            )
        )
    return cur, views


def _distance_to_curtain(cur, P):
    d = np.full(len(P), np.inf)
    for j in range(cur.n_panels):
        p0, p1 = cur.vertices[j], cur.vertices[j + 1]
        e = p1 - p0
        s = np.clip((P[:, :2] - p0) @ e / (e @ e), 0, 1)
        q = p0 + s[:, None] * e
        d = np.minimum(d, np.linalg.norm(P[:, :2] - q, axis=1))
    return d


def test_register_views_rotated_about_the_gripper_axis():
    yaws = [0.0, 0.5, -0.6]
    cur, views = _scan_views(yaws)
    cloud = register_views(views)
    assert isinstance(cloud, PointCloud)
    assert set(np.unique(cloud.view_index)) == {0, 1, 2}
    # every point of every view lands on the curtain in the gripper frame
    assert _distance_to_curtain(cur, cloud.points).max() < 1e-6
    # ... which the world frame does not give for the turned views
    world = register_views(views, frame="world")
    far = _distance_to_curtain(cur, world.points - [0.0, 0.3, 1.2])[world.view_index == 1]
    assert np.median(far) > 0.01
    # the viewpoint of each point is its camera centre in the gripper frame
    T_world_gripper = views[1].gripper_pose
    c1 = tf.compose(tf.invert(T_world_gripper), views[1].camera_pose)[:3, 3]
    vp1 = cloud.viewpoints[cloud.view_index == 1]
    np.testing.assert_allclose(vp1, np.broadcast_to(c1, vp1.shape))
    # normals oriented to the viewpoints face the cameras
    n = estimate_normals(cloud.points, radius=0.02, viewpoints=cloud.viewpoints)
    ok = np.isfinite(n).all(axis=1)
    assert np.all(np.einsum("ij,ij->i", n[ok], cloud.viewpoints[ok] - cloud.points[ok]) > 0)
    # voxel downsampling keeps one view index and viewpoint per voxel
    vox = register_views(views, voxel_size=0.01)
    assert len(vox) < len(cloud) and set(np.unique(vox.view_index)) <= {0, 1, 2}
    assert _distance_to_curtain(cur, vox.points).max() < 0.005


def test_register_views_errors():
    with pytest.raises(InvalidInputError, match="views: expected at least 1 view"):
        register_views([])
    with pytest.raises(InvalidInputError, match=r"views\[0\]: expected a View"):
        register_views([object()])
    _, views = _scan_views([0.0], shape=(24, 32))
    with pytest.raises(InvalidInputError, match="frame"):
        register_views(views, frame="camera")


def test_point_cloud_select():
    c = PointCloud(np.arange(12.0).reshape(4, 3), np.zeros((4, 3)), np.arange(4))
    s = c.select(np.array([True, False, True, False]))
    np.testing.assert_array_equal(s.view_index, [0, 2])
    np.testing.assert_array_equal(c.select([3]).points, [[9.0, 10.0, 11.0]])
    with pytest.raises(InvalidInputError, match="keep"):
        c.select([7])
    with pytest.raises(InvalidInputError, match="view_index"):
        PointCloud(np.zeros((4, 3)), np.zeros((4, 3)), np.arange(3))


def test_closed_form_smallest_eigenvectors_match_eigh():
    from clothfold.perception.cloud import smallest_eigenvectors

    rng = np.random.default_rng(9)
    A = rng.normal(size=(500, 3, 3))
    C = A @ A.transpose(0, 2, 1)
    C[:3] = [np.eye(3), np.diag([1.0, 1.0, 0.0]), np.zeros((3, 3))]  # degenerate cases
    v = smallest_eigenvectors(C)
    w, V = np.linalg.eigh(C)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0)
    # v is an eigenvector of the smallest eigenvalue
    np.testing.assert_allclose(np.einsum("nij,nj->ni", C, v), w[:, :1] * v, atol=1e-9)
    ok = w[:, 1] - w[:, 0] > 1e-6
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", v[ok], V[ok, :, 0])), 1.0, atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(
    fx=st.floats(50, 2000),
    fy=st.floats(50, 2000),
    cx=st.floats(-10, 170),
    cy=st.floats(-10, 130),
    axis=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(0.1, 1)),
    angle=st.floats(-3.1, 3.1),
    t=st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5)),
    seed=st.integers(0, 2**31 - 1),
)
def test_round_trip_property(fx, fy, cx, cy, axis, angle, t, seed):
    Kh = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    T = tf.make_pose(_rot(axis, angle), t)
    depth = np.random.default_rng(seed).uniform(0.2, 20.0, (12, 16))
    P = depth_to_points(depth, Kh, camera_pose=T)
    vv, uu = np.mgrid[0:12, 0:16]
    np.testing.assert_allclose(
        project_points(P, Kh, T), np.column_stack([uu.ravel(), vv.ravel()]), atol=1e-6
    )


def test_smallest_eigenvectors_rejects_bad_matrices():
    from clothfold.perception.cloud import smallest_eigenvectors

    with pytest.raises(InvalidInputError, match=r"matrices: expected shape \(N, 3, 3\)"):
        smallest_eigenvectors(np.zeros((4, 3)))
    with pytest.raises(InvalidInputError, match="matrices: expected symmetric"):
        smallest_eigenvectors(np.arange(9.0).reshape(1, 3, 3))


# --- issue 18: uint16 depth in millimetres, tiny voxels ------------------------------------------


def test_uint16_depth_is_millimetres():
    mm = np.array([[2000, 0], [1500, 65535]], dtype=np.uint16)  # 0 = no measurement
    Kc = np.array([[100.0, 0, 0.0], [0, 100.0, 0.0], [0, 0, 1]])
    P = depth_to_points(mm, Kc)
    np.testing.assert_allclose(P, depth_to_points(mm.astype(np.float64) / 1000.0, Kc))
    np.testing.assert_allclose(P[0], [0.0, 0.0, -2.0])
    np.testing.assert_array_equal(valid_depth(mm), [[True, False], [True, True]])
    assert valid_depth(mm, max_range=3.0).tolist() == [[True, False], [True, False]]
    # float depth stays metres
    np.testing.assert_allclose(depth_to_points(np.full((1, 1), 2.0), Kc), [[0.0, 0.0, -2.0]])


@pytest.mark.parametrize("voxel_size", [1e-17, 1e-300, 5e-324])
def test_voxel_size_too_small_for_the_cloud_is_refused(voxel_size):
    P = np.random.default_rng(0).random((50, 3)) + 1000.0
    with pytest.raises(InvalidInputError, match=r"voxel_size: expected >= .* got"):
        voxel_downsample(P, voxel_size)


def test_tiny_voxels_near_the_origin_keep_every_point():
    P = np.random.default_rng(0).random((50, 3))
    assert len(voxel_downsample(P, 1e-15).points) == 50
