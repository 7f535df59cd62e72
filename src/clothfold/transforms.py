"""Rigid transforms and the pinhole camera: the one place clothfold writes them.

Conventions (``docs/conventions.md``): a pose is a (4, 4) homogeneous transform ``T_a_b`` that maps
coordinates in frame *b* to frame *a* (``T_a_b @ [p_b, 1] = [p_a, 1]``), so frames chain as
``T_a_c = T_a_b @ T_b_c`` and ``invert(T_a_b)`` is ``T_b_a``. A pose named without a frame pair
(``camera_pose``, ``gripper_pose``) is ``T_world_<thing>``. Rotations are (3, 3) with the frame's
axes as columns. Cameras follow OpenGL / MuJoCo: the camera looks along its ``-z`` axis, ``y`` is
up in the image and ``x`` to the right; pixel ``(u, v)`` is (column, row) with ``v`` growing
downwards, and depth is the distance along the optical axis (``-z`` in the camera frame).

The functions are thin numpy and vectorised over leading axes where it says so. They trust their
inputs (the public functions that call them validate); use
:func:`clothfold._validation.as_transform` at an API boundary.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "make_pose",
    "invert",
    "compose",
    "transform_points",
    "inverse_transform_points",
    "frame_from_axes",
    "rot_z",
    "rotation_between",
    "rotate_about_z",
    "axis_angle_matrices",
    "project",
    "back_project",
]


def make_pose(rotation: ArrayLike, translation: ArrayLike) -> NDArray[np.float64]:
    """(4, 4) pose from a (3, 3) rotation and a (3,) translation."""
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = translation
    return T


def invert(T_a_b: ArrayLike) -> NDArray[np.float64]:
    """``T_b_a``: the inverse of the rigid transform ``T_a_b`` (``R.T``, ``-R.T @ t``).

    Batched: (..., 4, 4) in, (..., 4, 4) out.
    """
    T = np.asarray(T_a_b, dtype=np.float64)
    R = T[..., :3, :3]
    t = T[..., :3, 3]
    Rt = np.swapaxes(R, -1, -2)
    out = np.zeros(T.shape)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -(Rt @ t[..., None])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def compose(*transforms: ArrayLike) -> NDArray[np.float64]:
    """The product ``T_1 @ T_2 @ ...`` (``compose(T_a_b, T_b_c)`` is ``T_a_c``)."""
    if not transforms:
        return np.eye(4)
    out = np.asarray(transforms[0], dtype=np.float64)
    for T in transforms[1:]:
        out = out @ np.asarray(T, dtype=np.float64)
    return out


def transform_points(T_a_b: ArrayLike, points_b: ArrayLike) -> NDArray[np.float64]:
    """(N, 3) points of frame *b* in frame *a* (``R @ p + t`` for each row)."""
    T = np.asarray(T_a_b, dtype=np.float64)
    P = np.asarray(points_b, dtype=np.float64)
    return P @ T[:3, :3].T + T[:3, 3]


def inverse_transform_points(T_a_b: ArrayLike, points_a: ArrayLike) -> NDArray[np.float64]:
    """(N, 3) points of frame *a* in frame *b* (``R.T @ (p - t)``), without forming the inverse."""
    T = np.asarray(T_a_b, dtype=np.float64)
    P = np.asarray(points_a, dtype=np.float64)
    return (P - T[:3, 3]) @ T[:3, :3]


def frame_from_axes(x_axis: ArrayLike, y_axis: ArrayLike) -> NDArray[np.float64]:
    """Rotation with columns ``x``, ``y`` orthogonalised against ``x``, and ``x × y``.

    For a gripper pose ``x`` is the approach axis and ``y`` the closing axis
    (``clothfold.interface``).
    """
    a = np.asarray(x_axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    c = np.asarray(y_axis, dtype=np.float64)
    c = c - a * (a @ c)
    c = c / np.linalg.norm(c)
    return np.stack([a, c, np.cross(a, c)], axis=1)


def rotation_between(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """(3, 3) the smallest rotation that turns the direction ``a`` into the direction ``b``.

    Rodrigues' formula about ``a × b``; antiparallel directions turn half a turn about x.
    """
    u: NDArray[np.float64] = np.asarray(a, dtype=np.float64)
    w: NDArray[np.float64] = np.asarray(b, dtype=np.float64)
    u = u / np.linalg.norm(u)
    w = w / np.linalg.norm(w)
    v = np.cross(u, w)
    s, c = np.linalg.norm(v), float(u @ w)
    if s < 1e-9:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]) / s
    ang = np.arctan2(s, c)
    return np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K


def rot_z(angle: float) -> NDArray[np.float64]:
    """(3, 3) rotation by ``angle`` [rad] about the z axis."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotate_about_z(pose: ArrayLike, centre: ArrayLike, angle: float) -> NDArray[np.float64]:
    """(4, 4) ``pose`` turned by ``angle`` [rad] about the vertical axis through ``centre``."""
    T = np.asarray(pose, dtype=np.float64)
    c0 = np.asarray(centre, dtype=np.float64)
    Rz = rot_z(angle)
    out = np.eye(4)
    out[:3, :3] = Rz @ T[:3, :3]
    out[:3, 3] = Rz @ (T[:3, 3] - c0) + c0
    return out


def axis_angle_matrices(axis: ArrayLike, angles: ArrayLike) -> NDArray[np.float64]:
    """(T, 3, 3) rotations about one (3,) unit ``axis`` by (T,) ``angles`` [rad] (Rodrigues)."""
    x, y, z = np.asarray(axis, dtype=np.float64)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    a = np.asarray(angles, dtype=np.float64)
    s = np.sin(a)[:, None, None]
    c = np.cos(a)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def project(
    points: ArrayLike, intrinsics: ArrayLike, camera_pose: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pinhole projection of (N, 3) points.

    Parameters
    ----------
    points : (N, 3) array_like of float
        World points [m] (camera frame when ``camera_pose`` is ``None``).
    intrinsics : (3, 3) array_like of float
        ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` [px].
    camera_pose : (4, 4) array_like of float, optional
        ``T_world_camera``.

    Returns
    -------
    pixels : (N, 2) ndarray of float64
        ``(u, v)``; NaN for points not in front of the camera.
    depth : (N,) ndarray of float64
        Distance along the optical axis [m] (negative behind the camera).
    """
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    K = np.asarray(intrinsics, dtype=np.float64)
    if camera_pose is not None:
        P = inverse_transform_points(camera_pose, P)
    z = -P[:, 2]
    out = np.full((len(P), 2), np.nan)
    front = z > 1e-12
    zf = z[front]
    xn = P[front, 0] / zf
    yn = -P[front, 1] / zf
    out[front, 0] = K[0, 0] * xn + K[0, 1] * yn + K[0, 2]
    out[front, 1] = K[1, 1] * yn + K[1, 2]
    return out, z


def back_project(
    pixels: ArrayLike,
    depth: ArrayLike,
    intrinsics: ArrayLike,
    camera_pose: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """(N, 3) points at (N,) ``depth`` [m] along the optical axis behind (N, 2) ``pixels``.

    The inverse of :func:`project` for points in front of the camera; world frame when
    ``camera_pose`` (``T_world_camera``) is given, the camera frame otherwise.
    """
    uv = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    z = np.asarray(depth, dtype=np.float64).reshape(-1)
    K = np.asarray(intrinsics, dtype=np.float64)
    yn = (uv[:, 1] - K[1, 2]) / K[1, 1]
    xn = (uv[:, 0] - K[0, 2] - K[0, 1] * yn) / K[0, 0]
    pts = np.stack([xn * z, -yn * z, -z], axis=1)
    if camera_pose is not None:
        pts = transform_points(camera_pose, pts)
    return pts
