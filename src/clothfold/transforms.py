"""Rigid transforms and the pinhole camera: the one place clothfold writes them.

Conventions (``docs/conventions.md``): a pose is a (4, 4) homogeneous transform ``T_a_b`` that maps
coordinates in frame *b* to frame *a* (``T_a_b @ [p_b, 1] = [p_a, 1]``), so frames chain as
``T_a_c = T_a_b @ T_b_c`` and ``invert(T_a_b)`` is ``T_b_a``. A pose named without a frame pair
(``camera_pose``, ``gripper_pose``) is ``T_world_<thing>``. Rotations are (3, 3) with the frame's
axes as columns. Cameras follow OpenGL / MuJoCo: the camera looks along its ``-z`` axis, ``y`` is
up in the image and ``x`` to the right; pixel ``(u, v)`` is (column, row) with ``v`` growing
downwards, and depth is the distance along the optical axis (``-z`` in the camera frame).

The functions are thin numpy and vectorised over leading axes where it says so. They check the
shape, dtype and finiteness of their arguments (raising
:class:`~clothfold.errors.InvalidInputError` naming the argument) and refuse zero-length
directions, but trust that a rotation or a pose is rigid; use
:func:`clothfold._validation.as_transform` at an API boundary where that matters.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import as_array, check_finite
from .errors import InvalidInputError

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


def _as_poses(x: ArrayLike, name: str) -> NDArray[np.float64]:
    """(..., 4, 4) finite float64 poses."""
    T = as_array(x, name)
    if T.ndim < 2 or T.shape[-2:] != (4, 4):
        raise InvalidInputError(f"{name}: expected shape (..., 4, 4), got {tuple(T.shape)}")
    return T


def _vector(x: ArrayLike, name: str) -> NDArray[np.float64]:
    """(3,) non-zero ``x``, rescaled only where its norm would overflow or underflow."""
    v = as_array(x, name, (3,))
    m = float(np.abs(v).max())
    if m == 0:
        raise InvalidInputError(f"{name}: expected a non-zero direction, got {v.tolist()}")
    with np.errstate(over="ignore", under="ignore"):
        n = float(np.linalg.norm(v))
    if not (np.isfinite(n) and n > 1e-150):
        v = v / m
    return v


def _finite(out: NDArray[np.float64], names: str) -> NDArray[np.float64]:
    """``out``, computed under ``np.errstate(over="ignore", invalid="ignore")``, if finite."""
    if not np.all(np.isfinite(out)):
        raise InvalidInputError(f"{names}: values too large, the result overflows")
    return out


def _unit(x: ArrayLike, name: str) -> NDArray[np.float64]:
    """(3,) ``x`` normalised; the zero vector is refused."""
    v = _vector(x, name)
    return v / np.linalg.norm(v)


def make_pose(rotation: ArrayLike, translation: ArrayLike) -> NDArray[np.float64]:
    """(4, 4) pose from a (3, 3) rotation and a (3,) translation."""
    T = np.eye(4)
    T[:3, :3] = as_array(rotation, "rotation", (3, 3))
    T[:3, 3] = as_array(translation, "translation", (3,))
    return T


def invert(T_a_b: ArrayLike) -> NDArray[np.float64]:
    """``T_b_a``: the inverse of the rigid transform ``T_a_b`` (``R.T``, ``-R.T @ t``).

    Batched: (..., 4, 4) in, (..., 4, 4) out.
    """
    T = _as_poses(T_a_b, "T_a_b")
    R = T[..., :3, :3]
    t = T[..., :3, 3]
    Rt = np.swapaxes(R, -1, -2)
    out = np.zeros(T.shape)
    out[..., :3, :3] = Rt
    with np.errstate(over="ignore", invalid="ignore"):
        out[..., :3, 3] = -(Rt @ t[..., None])[..., 0]
    out[..., 3, 3] = 1.0
    return _finite(out, "T_a_b")


def compose(*transforms: ArrayLike) -> NDArray[np.float64]:
    """The product ``T_1 @ T_2 @ ...`` (``compose(T_a_b, T_b_c)`` is ``T_a_c``)."""
    if not transforms:
        return np.eye(4)
    out = _as_poses(transforms[0], "transforms[0]")
    for i, T in enumerate(transforms[1:], start=1):
        Ti = _as_poses(T, f"transforms[{i}]")
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                out = out @ Ti
        except ValueError:
            raise InvalidInputError(
                f"transforms[{i}]: batch shape {Ti.shape[:-2]} does not broadcast with "
                f"{out.shape[:-2]}"
            ) from None
    return _finite(out, "transforms")


def transform_points(T_a_b: ArrayLike, points_b: ArrayLike) -> NDArray[np.float64]:
    """(N, 3) points of frame *b* in frame *a* (``R @ p + t`` for each row)."""
    T = as_array(T_a_b, "T_a_b", (4, 4))
    P = as_array(points_b, "points_b", (None, 3))
    with np.errstate(over="ignore", invalid="ignore"):
        return _finite(P @ T[:3, :3].T + T[:3, 3], "T_a_b, points_b")


def inverse_transform_points(T_a_b: ArrayLike, points_a: ArrayLike) -> NDArray[np.float64]:
    """(N, 3) points of frame *a* in frame *b* (``R.T @ (p - t)``), without forming the inverse."""
    T = as_array(T_a_b, "T_a_b", (4, 4))
    P = as_array(points_a, "points_a", (None, 3))
    with np.errstate(over="ignore", invalid="ignore"):
        return _finite((P - T[:3, 3]) @ T[:3, :3], "T_a_b, points_a")


def frame_from_axes(x_axis: ArrayLike, y_axis: ArrayLike) -> NDArray[np.float64]:
    """Rotation with columns ``x``, ``y`` orthogonalised against ``x``, and ``x × y``.

    For a gripper pose ``x`` is the approach axis and ``y`` the closing axis
    (``clothfold.interface``).
    """
    a = _unit(x_axis, "x_axis")
    c = _vector(y_axis, "y_axis")
    scale = float(np.linalg.norm(c))
    c = c - a * (a @ c)
    n = float(np.linalg.norm(c))
    if not n > 1e-9 * scale:
        raise InvalidInputError(f"y_axis: expected a direction not parallel to x_axis, got {c}")
    c = c / n
    return np.stack([a, c, np.cross(a, c)], axis=1)


def rotation_between(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """(3, 3) the smallest rotation that turns the direction ``a`` into the direction ``b``.

    Rodrigues' formula about ``a × b``; antiparallel directions turn half a turn about x.
    """
    u = _unit(a, "a")
    w = _unit(b, "b")
    v = np.cross(u, w)
    s, c = np.linalg.norm(v), float(u @ w)
    if s < 1e-9:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]) / s
    ang = np.arctan2(s, c)
    return np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K


def rot_z(angle: float) -> NDArray[np.float64]:
    """(3, 3) rotation by ``angle`` [rad] about the z axis."""
    angle = check_finite(angle, "angle")
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotate_about_z(pose: ArrayLike, centre: ArrayLike, angle: float) -> NDArray[np.float64]:
    """(4, 4) ``pose`` turned by ``angle`` [rad] about the vertical axis through ``centre``."""
    T = as_array(pose, "pose", (4, 4))
    c0 = as_array(centre, "centre", (3,))
    Rz = rot_z(angle)
    out = np.eye(4)
    with np.errstate(over="ignore", invalid="ignore"):
        out[:3, :3] = Rz @ T[:3, :3]
        out[:3, 3] = Rz @ (T[:3, 3] - c0) + c0
    return _finite(out, "pose, centre")


def axis_angle_matrices(axis: ArrayLike, angles: ArrayLike) -> NDArray[np.float64]:
    """(T, 3, 3) rotations about one (3,) unit ``axis`` by (T,) ``angles`` [rad] (Rodrigues)."""
    x, y, z = u = as_array(axis, "axis", (3,))
    with np.errstate(over="ignore"):
        sq = float(u @ u)
    if not abs(sq - 1.0) <= 1e-6:
        raise InvalidInputError(f"axis: expected a unit vector, got norm {np.linalg.norm(u):.6g}")
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    a = as_array(angles, "angles", (None,))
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
    P = as_array(points, "points", (None, 3))
    K = as_array(intrinsics, "intrinsics", (3, 3))
    if camera_pose is not None:
        P = inverse_transform_points(as_array(camera_pose, "camera_pose", (4, 4)), P)
    z = -P[:, 2]
    out = np.full((len(P), 2), np.nan)
    front = z > 1e-12
    zf = z[front]
    with np.errstate(over="ignore", invalid="ignore"):
        xn = P[front, 0] / zf
        yn = -P[front, 1] / zf
        out[front, 0] = K[0, 0] * xn + K[0, 1] * yn + K[0, 2]
        out[front, 1] = K[1, 1] * yn + K[1, 2]
    _finite(out[front], "points, intrinsics, camera_pose")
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
    uv = as_array(pixels, "pixels", (None, 2))
    z = as_array(depth, "depth", (len(uv),))
    K = as_array(intrinsics, "intrinsics", (3, 3))
    if K[0, 0] == 0 or K[1, 1] == 0:
        raise InvalidInputError(
            f"intrinsics: expected fx = K[0, 0] != 0 and fy = K[1, 1] != 0, got "
            f"{K[0, 0]!r}, {K[1, 1]!r}"
        )
    if camera_pose is not None:
        camera_pose = as_array(camera_pose, "camera_pose", (4, 4))
    with np.errstate(over="ignore", invalid="ignore"):
        yn = (uv[:, 1] - K[1, 2]) / K[1, 1]
        xn = (uv[:, 0] - K[0, 2] - K[0, 1] * yn) / K[0, 0]
        pts = _finite(np.stack([xn * z, -yn * z, -z], axis=1), "pixels, depth, intrinsics")
    if camera_pose is not None:
        try:
            pts = transform_points(camera_pose, pts)
        except InvalidInputError:
            raise InvalidInputError(
                "camera_pose, pixels, depth: values too large, the result overflows"
            ) from None
    return pts
