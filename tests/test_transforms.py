import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from clothfold import transforms as tf


def _random_pose(rng):
    return tf.make_pose(
        Rotation.random(random_state=rng.integers(1 << 30)).as_matrix(), rng.normal(size=3)
    )


def test_invert_is_the_inverse_and_batched():
    rng = np.random.default_rng(0)
    Ts = np.stack([_random_pose(rng) for _ in range(5)])
    inv = tf.invert(Ts)
    np.testing.assert_allclose(inv @ Ts, np.broadcast_to(np.eye(4), Ts.shape), atol=1e-12)
    np.testing.assert_allclose(tf.invert(Ts[2]), np.linalg.inv(Ts[2]), atol=1e-12)


def test_compose_chains_frames_and_points_follow():
    rng = np.random.default_rng(1)
    T_ab, T_bc = _random_pose(rng), _random_pose(rng)
    p_c = rng.normal(size=(7, 3))
    T_ac = tf.compose(T_ab, T_bc)
    np.testing.assert_allclose(
        tf.transform_points(T_ac, p_c), tf.transform_points(T_ab, tf.transform_points(T_bc, p_c))
    )
    np.testing.assert_allclose(
        tf.inverse_transform_points(T_ac, tf.transform_points(T_ac, p_c)), p_c, atol=1e-12
    )
    np.testing.assert_array_equal(tf.compose(), np.eye(4))


def test_frame_from_axes_is_a_right_handed_rotation_keeping_x():
    R = tf.frame_from_axes([0, 0, -2.0], [1.0, 0.3, 0.5])
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 0], [0, 0, -1.0])
    assert R[:, 1] @ np.array([1.0, 0.3, 0.5]) > 0


def test_rotate_about_z_fixes_the_axis_and_matches_rot_z():
    T = tf.make_pose(np.eye(3), [1.0, 0.0, 0.5])
    out = tf.rotate_about_z(T, [0.0, 0.0, 0.0], np.pi / 2)
    np.testing.assert_allclose(out[:3, 3], [0.0, 1.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(out[:3, :3], tf.rot_z(np.pi / 2))
    same = tf.rotate_about_z(T, T[:3, 3], 0.7)
    np.testing.assert_allclose(same[:3, 3], T[:3, 3])


def test_axis_angle_matches_scipy():
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    angles = np.linspace(-3, 3, 7)
    want = Rotation.from_rotvec(angles[:, None] * axis).as_matrix()
    np.testing.assert_allclose(tf.axis_angle_matrices(axis, angles), want, atol=1e-12)


def test_project_and_back_project_round_trip_with_the_opengl_camera():
    rng = np.random.default_rng(2)
    K = np.array([[500.0, 0.0, 319.5], [0.0, 500.0, 239.5], [0.0, 0.0, 1.0]])
    T = _random_pose(rng)
    p_cam = np.column_stack(
        [rng.uniform(-0.3, 0.3, 20), rng.uniform(-0.3, 0.3, 20), -rng.uniform(0.5, 2.0, 20)]
    )
    p_world = tf.transform_points(T, p_cam)
    uv, z = tf.project(p_world, K, T)
    np.testing.assert_allclose(z, -p_cam[:, 2])
    np.testing.assert_allclose(tf.back_project(uv, z, K, T), p_world, atol=1e-10)
    # a point straight ahead lands on the principal point; up in the camera is up in the image
    uv0, _ = tf.project([[0.0, 0.0, -1.0], [0.0, 0.1, -1.0]], K)
    np.testing.assert_allclose(uv0[0], [319.5, 239.5])
    assert uv0[1, 1] < 239.5
    behind, zb = tf.project([[0.0, 0.0, 1.0]], K)
    assert np.isnan(behind).all() and zb[0] < 0
