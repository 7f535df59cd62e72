"""Point clouds from depth images: back-projection, registration, voxel grid, outliers, normals.

Paper Sec. IV-B: the robot turns the hanging shirt in front of its cameras and registers the point
clouds of all views; Sec. VI-B: surface normals are "estimated as described in [16] by fitting a
least-square plane through a set of neighboring points within a certain radius".

Camera convention (OpenGL / MuJoCo, as :mod:`clothfold.interface`)
-----------------------------------------------------------------
The camera looks along its ``-z`` axis, ``x`` points right and ``y`` up in the image. Intrinsics
are ``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` in pixels, with pixel coordinates ``(u, v)``:
``u`` to the right (column), ``v`` down (row), integer values at pixel centres. A depth value
``z > 0`` is the metric distance along the optical axis, so the camera-frame point is::

    x_c = (u - cx) * z / fx,    y_c = -(v - cy) * z / fy,    z_c = -z

``camera_pose`` (4, 4) is ``T_world_camera``: it maps camera coordinates to world coordinates.
Depth values that are 0, negative, NaN, infinite or beyond ``max_range`` (or beyond
:data:`~clothfold._validation.MAX_COORDINATE`, 1e6 m) are invalid and produce no point. Depth
images of dtype uint16 are millimetres (as RGB-D drivers write them) and are converted to metres;
float depth is metres. The projection arithmetic is
:func:`clothfold.transforms.project` / :func:`clothfold.transforms.back_project`; the functions
here validate their inputs first.

Points, viewpoints and camera positions are metres within ``±MAX_COORDINATE`` (1e6 m, 1000 km);
larger coordinates are refused with :class:`~clothfold.errors.InvalidInputError`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from clothfold._validation import (
    MAX_COORDINATE,
    as_array,
    as_indices,
    as_int,
    as_mask,
    as_points,
    as_transform,
    check_positive,
    row_lengths,
)
from clothfold.errors import InvalidInputError
from clothfold.transforms import back_project, compose, project

__all__ = [
    "PointCloud",
    "VoxelDownsample",
    "depth_to_points",
    "valid_depth",
    "project_points",
    "pixel_rays",
    "register_views",
    "voxel_downsample",
    "remove_outliers",
    "estimate_normals",
]


# ----------------------------------------------------------------------------------------------
# validation helpers (private)
# ----------------------------------------------------------------------------------------------


def _as_intrinsics(K: ArrayLike, name: str = "intrinsics") -> NDArray[np.float64]:
    K = as_array(K, name, (3, 3))
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise InvalidInputError(
            f"{name}: expected fx = K[0, 0] > 0 and fy = K[1, 1] > 0, got {K[0, 0]!r}, {K[1, 1]!r}"
        )
    if not np.allclose(K[2], [0.0, 0.0, 1.0]) or K[1, 0] != 0:
        raise InvalidInputError(
            f"{name}: expected [[fx, s, cx], [0, fy, cy], [0, 0, 1]], got {K.tolist()}"
        )
    return K


def _as_depth(depth: ArrayLike, name: str = "depth") -> NDArray[np.float64]:
    """(H, W) float64 depth [m]; NaN / inf allowed (they are invalid pixels).

    uint16 depth is millimetres (the format of RGB-D drivers, 0 = no measurement) and is
    converted to metres; any other real dtype is metres already.
    """
    try:
        d = np.asarray(depth)
    except Exception as exc:  # ragged lists and such
        raise InvalidInputError(f"{name}: cannot be converted to an array ({exc})") from None
    if d.dtype.kind not in "fiu" or d.dtype.kind == "b":
        raise InvalidInputError(f"{name}: expected a real-valued (H, W) array, got dtype {d.dtype}")
    if d.ndim != 2:
        raise InvalidInputError(f"{name}: expected shape (H, W), got {tuple(d.shape)}")
    if d.size == 0:
        raise InvalidInputError(f"{name}: image is empty, shape {tuple(d.shape)}")
    if d.dtype == np.uint16:
        return d.astype(np.float64) / 1000.0
    return d.astype(np.float64, copy=False)


def _as_camera_pose(camera_pose: ArrayLike | None) -> NDArray[np.float64] | None:
    """``T_world_camera`` or None; the camera position within ``±MAX_COORDINATE``."""
    if camera_pose is None:
        return None
    return as_transform(camera_pose, "camera_pose", max_translation=MAX_COORDINATE)


def _as_max_range(max_range: float | None) -> float:
    if max_range is None:
        return np.inf
    return check_positive(max_range, "max_range")


def valid_depth(
    depth: ArrayLike, *, mask: ArrayLike | None = None, max_range: float | None = None
) -> NDArray[np.bool_]:
    """Pixels whose depth is usable: finite, > 0, <= ``max_range`` and inside ``mask``.

    Depths beyond :data:`~clothfold._validation.MAX_COORDINATE` (1e6 m) are unusable too: no
    sensor measures them, and back-projecting them could overflow.

    Parameters
    ----------
    depth : (H, W) array_like of float or uint16
        Depth along the optical axis [m], or [mm] when uint16; 0, NaN and inf mark missing
        measurements.
    mask : (H, W) array_like of bool, optional
        Pixels to consider (e.g. the cloth pixels).
    max_range : float, optional
        Largest accepted depth [m]; ``None`` accepts any finite depth up to ``MAX_COORDINATE``.

    Returns
    -------
    (H, W) ndarray of bool
    """
    d = _as_depth(depth)
    r = _as_max_range(max_range)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(d) & (d > 0) & (d <= min(r, MAX_COORDINATE))
    if mask is not None:
        ok &= as_mask(mask, "mask", d.shape)
    return ok


# ----------------------------------------------------------------------------------------------
# projection
# ----------------------------------------------------------------------------------------------


def depth_to_points(
    depth: ArrayLike,
    intrinsics: ArrayLike,
    *,
    mask: ArrayLike | None = None,
    camera_pose: ArrayLike | None = None,
    max_range: float | None = None,
) -> NDArray[np.float64]:
    """Back-project a depth image into 3D points (Sec. IV-B).

    Parameters
    ----------
    depth : (H, W) array_like of float or uint16
        Depth along the optical axis [m], or [mm] when uint16 (RGB-D drivers); 0, negative, NaN
        and inf are invalid.
    intrinsics : (3, 3) array_like of float
        ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` [px] (module docstring for the convention).
    mask : (H, W) array_like of bool, optional
        Only these pixels (e.g. the cloth mask) produce points.
    camera_pose : (4, 4) array_like of float, optional
        ``T_world_camera`` (translation within ``±MAX_COORDINATE``); without it the points are
        in the camera frame.
    max_range : float, optional
        Depths beyond this [m] are invalid (the far plane of a rendered background).

    Returns
    -------
    (N, 3) ndarray of float64
        One point per valid pixel, in row-major pixel order, i.e. the order of
        ``np.nonzero(valid_depth(depth, mask=mask, max_range=max_range))``. ``N`` may be 0.
    """
    d = _as_depth(depth)
    K = _as_intrinsics(intrinsics)
    ok = valid_depth(d, mask=mask, max_range=max_range)
    v, u = np.nonzero(ok)
    T_world_camera = _as_camera_pose(camera_pose)
    return back_project(np.stack([u, v], axis=1), d[v, u], K, T_world_camera)


def project_points(
    points: ArrayLike, intrinsics: ArrayLike, camera_pose: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Project 3D points into the image: the inverse of :func:`depth_to_points`.

    Parameters
    ----------
    points : (N, 3) array_like of float
        World-frame points [m] (camera frame when ``camera_pose`` is ``None``), within
        ``±MAX_COORDINATE``.
    intrinsics : (3, 3) array_like of float
        Pinhole matrix [px].
    camera_pose : (4, 4) array_like of float, optional
        ``T_world_camera`` (translation within ``±MAX_COORDINATE``).

    Returns
    -------
    (N, 2) ndarray of float64
        Pixel coordinates ``(u, v)``; NaN for points that are not in front of the camera.

    See Also
    --------
    clothfold.transforms.project : the same projection, unchecked, that also returns the depth.
    """
    P = as_points(points, "points", min_len=0, max_abs=MAX_COORDINATE)
    K = _as_intrinsics(intrinsics)
    T_world_camera = _as_camera_pose(camera_pose)
    pixels, _ = project(P, K, T_world_camera)
    return pixels


def pixel_rays(
    pixels: ArrayLike, intrinsics: ArrayLike, camera_pose: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Viewing rays through pixels.

    Parameters
    ----------
    pixels : (N, 2) array_like of float
        Pixel coordinates ``(u, v)`` [px], any finite values; pixels so far from the principal
        point that their ray direction ``K⁻¹ (u, v, 1)`` overflows are refused.
    intrinsics : (3, 3) array_like of float
        Pinhole matrix [px].
    camera_pose : (4, 4) array_like of float, optional
        ``T_world_camera`` (camera frame when ``None``; translation within ``±MAX_COORDINATE``).

    Returns
    -------
    origin : (3,) ndarray of float64
        The camera centre [m].
    directions : (N, 3) ndarray of float64
        Unit ray directions; the point at depth ``z`` is ``origin + t * d`` with
        ``t = z / (-d_c[2])`` where ``d_c`` is the direction in the camera frame.
    """
    uv = as_points(pixels, "pixels", dim=2, min_len=0)
    K = _as_intrinsics(intrinsics)
    with np.errstate(over="ignore", invalid="ignore"):
        d = back_project(uv, np.ones(len(uv)), K)  # camera-frame points at depth 1
    bad = ~np.isfinite(d).all(axis=1)
    if bad.any():
        raise InvalidInputError(
            f"pixels: expected pixels whose rays K^-1 (u, v, 1) are finite with these intrinsics "
            f"(fx={K[0, 0]:g}, fy={K[1, 1]:g}), got {uv[bad][0].tolist()}"
        )
    d /= row_lengths(d)[:, None]  # the norm of huge (u, v) would overflow
    T_world_camera = _as_camera_pose(camera_pose)
    if T_world_camera is None:
        return np.zeros(3), d
    return T_world_camera[:3, 3].copy(), d @ T_world_camera[:3, :3].T


# ----------------------------------------------------------------------------------------------
# point cloud container and registration
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PointCloud:
    """A registered point cloud (Sec. IV-B) with, per point, the camera that saw it.

    All arrays are in the same frame (the holding gripper's frame after :func:`register_views`).
    """

    points: NDArray[np.float64]
    """(N, 3) positions [m]."""
    viewpoints: NDArray[np.float64]
    """(N, 3) centre of the camera that saw each point [m] (for orienting normals)."""
    view_index: NDArray[np.int64]
    """(N,) index of the view each point comes from."""
    normals: NDArray[np.float64] | None = None
    """(N, 3) unit surface normals oriented towards ``viewpoints``, or ``None``."""

    def __post_init__(self) -> None:
        n = len(self.points)
        for name in ("viewpoints", "view_index"):
            if len(getattr(self, name)) != n:
                raise InvalidInputError(
                    f"{name}: expected {n} rows (one per point), got {len(getattr(self, name))}"
                )
        if self.normals is not None and np.shape(self.normals) != (n, 3):
            raise InvalidInputError(
                f"normals: expected shape ({n}, 3), got {tuple(np.shape(self.normals))}"
            )

    def __len__(self) -> int:
        return len(self.points)

    def select(self, keep: ArrayLike) -> PointCloud:
        """The sub-cloud of the points where ``keep`` ((N,) bool or int indices) selects them."""
        k = np.asarray(keep)
        if k.dtype == np.bool_:
            k = as_mask(k, "keep", (len(self),))
        else:
            k = as_indices(k, "keep", len(self))
        return PointCloud(
            self.points[k],
            self.viewpoints[k],
            self.view_index[k],
            None if self.normals is None else self.normals[k],
        )

    def with_normals(self, normals: ArrayLike) -> PointCloud:
        """A copy with ``normals`` ((N, 3)) attached."""
        n = as_array(normals, "normals", (len(self), 3), finite=False)
        return PointCloud(self.points, self.viewpoints, self.view_index, n)


def _view_field(view: Any, name: str, i: int) -> Any:
    if not hasattr(view, name):
        raise InvalidInputError(
            f"views[{i}]: expected a View with attribute {name!r}, got {type(view).__name__}"
        )
    return getattr(view, name)


def register_views(
    views: Sequence[Any],
    *,
    frame: str = "gripper",
    use_mask: bool = True,
    max_range: float | None = None,
    voxel_size: float | None = None,
) -> PointCloud:
    """Fuse the depth images of a scan into one cloud in the holding gripper's frame (Sec. IV-B).

    The shirt turns with the holding gripper during the scan, so each view's points are mapped
    into that view's gripper frame (``T_gripper_camera = T_gripper_world @ T_world_camera``, with
    ``T_world_gripper = view.gripper_pose`` and ``T_world_camera = view.camera_pose``): points of
    the shirt then land on top of each other whatever the gripper's yaw was.

    Parameters
    ----------
    views : sequence of :class:`clothfold.interface.View`
        Each needs ``depth``, ``mask``, ``intrinsics``, ``camera_pose`` and ``gripper_pose``.
    frame : {"gripper", "world"}
        ``"gripper"`` (each view's gripper frame, the default) or ``"world"`` (no mapping).
    use_mask : bool
        Use only the cloth pixels (``view.mask``).
    max_range : float, optional
        Depths beyond this [m] are dropped.
    voxel_size : float, optional
        Voxel-downsample the fused cloud [m]; each voxel keeps the view index and viewpoint of its
        first point (averaging viewpoints of opposite views would put them on the gripper axis).

    Returns
    -------
    PointCloud
        Points, the camera centre of each point and its view index, in ``frame``.
    """
    if frame not in ("gripper", "world"):
        raise InvalidInputError(f"frame: expected one of ['gripper', 'world'], got {frame!r}")
    views = list(views)
    if not views:
        raise InvalidInputError("views: expected at least 1 view, got 0")
    pts, vps, idx = [], [], []
    for i, view in enumerate(views):
        depth = _as_depth(_view_field(view, "depth", i), f"views[{i}].depth")
        mask = _view_field(view, "mask", i) if use_mask else None
        T_world_camera = as_transform(
            _view_field(view, "camera_pose", i), f"views[{i}].camera_pose"
        )
        if frame == "gripper":
            T_world_gripper = as_transform(
                _view_field(view, "gripper_pose", i), f"views[{i}].gripper_pose"
            )
            # The general (LU) inverse, not transforms.invert: the closed form differs in the
            # last bits, and every scan's cloud (hence its downstream decisions) would change.
            T_gripper_world = np.linalg.inv(T_world_gripper)
            T_frame_camera = compose(T_gripper_world, T_world_camera)
        else:
            T_frame_camera = T_world_camera
        p = depth_to_points(
            depth,
            _view_field(view, "intrinsics", i),
            mask=mask,
            camera_pose=T_frame_camera,
            max_range=max_range,
        )
        pts.append(p)
        vps.append(np.broadcast_to(T_frame_camera[:3, 3], p.shape))
        idx.append(np.full(len(p), i, dtype=np.int64))
    cloud = PointCloud(np.concatenate(pts), np.concatenate(vps), np.concatenate(idx))
    if voxel_size is not None and len(cloud):
        vd = voxel_downsample(cloud.points, voxel_size)
        first = np.full(len(vd.points), len(cloud), dtype=np.int64)
        np.minimum.at(first, vd.inverse, np.arange(len(cloud)))
        cloud = PointCloud(vd.points, cloud.viewpoints[first], cloud.view_index[first])
    return cloud


# ----------------------------------------------------------------------------------------------
# voxel grid, outliers
# ----------------------------------------------------------------------------------------------


_MAX_VOXEL_INDEX = 2.0**62
"""Largest |integer voxel coordinate| of :func:`voxel_downsample` (int64 with room to spare)."""


class VoxelDownsample(NamedTuple):
    """Result of :func:`voxel_downsample`."""

    points: NDArray[np.float64]
    """(M, 3) centroid of the points in each occupied voxel [m]."""
    extras: tuple[NDArray[np.float64], ...]
    """Each extra array averaged per voxel, shape (M, ...)."""
    inverse: NDArray[np.int64]
    """(N,) voxel (row of ``points``) of each input point."""
    counts: NDArray[np.int64]
    """(M,) number of input points per voxel."""


def voxel_downsample(
    points: ArrayLike, voxel_size: float, extras: Sequence[ArrayLike] = ()
) -> VoxelDownsample:
    """Replace the points in each cubic voxel by their centroid (numpy only).

    Parameters
    ----------
    points : (N, 3) array_like of float
        Points [m], within ``±MAX_COORDINATE``.
    voxel_size : float
        Voxel edge length [m], > 0. Voxels are aligned with the origin, and their integer
        coordinates must fit int64: ``voxel_size`` must exceed ``max|points| / 2**62``.
    extras : sequence of (N, ...) array_like of float
        Per-point values (colours, normals, ...) averaged per voxel the same way (a list, a
        tuple, or an array whose first axis enumerates them).

    Returns
    -------
    VoxelDownsample
        ``points`` (M, 3), ``extras``, ``inverse`` (N,), ``counts`` (M,); voxels are ordered
        lexicographically by their integer coordinates.
    """
    P = as_points(points, "points", min_len=0, max_abs=MAX_COORDINATE)
    h = check_positive(voxel_size, "voxel_size")
    if isinstance(extras, str | bytes | Mapping) or not isinstance(extras, Iterable):
        raise InvalidInputError(
            f"extras: expected a sequence of (N, ...) arrays, got {type(extras).__name__}"
        )
    if isinstance(extras, np.ndarray) and extras.ndim == 0:
        raise InvalidInputError("extras: expected a sequence of (N, ...) arrays, got a 0-d array")
    ex = []
    for j, e in enumerate(extras):
        a = as_array(e, f"extras[{j}]")
        if a.ndim == 0 or len(a) != len(P):
            raise InvalidInputError(
                f"extras[{j}]: expected {len(P)} rows (one per point), got shape {a.shape}"
            )
        ex.append(a)
    if len(P) == 0:
        return VoxelDownsample(
            np.zeros((0, 3)),
            tuple(np.zeros((0, *a.shape[1:])) for a in ex),
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
        )
    reach = float(np.abs(P).max())
    if reach >= _MAX_VOXEL_INDEX * h:  # int64 voxel coordinates would overflow
        raise InvalidInputError(
            f"voxel_size: expected >= {reach / _MAX_VOXEL_INDEX:.3g} m for points up to "
            f"{reach:.3g} m from the origin, got {voxel_size!r}"
        )
    keys = np.floor(P / h).astype(np.int64)
    keys -= keys.min(axis=0)
    ext = keys.max(axis=0) + 1
    if float(ext[0]) * float(ext[1]) * float(ext[2]) < 2.0**62:  # one int64 key per voxel (fast)
        flat = (keys[:, 0] * ext[1] + keys[:, 1]) * ext[2] + keys[:, 2]
        _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
    else:
        _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    m = len(counts)

    def _mean(a: NDArray[np.float64]) -> NDArray[np.float64]:
        flat = a.reshape(len(a), -1)
        cols = [np.bincount(inverse, weights=flat[:, c], minlength=m) for c in range(flat.shape[1])]
        out = np.stack(cols, axis=1) if cols else np.zeros((m, 0))
        return (out / counts[:, None]).reshape(m, *a.shape[1:])

    return VoxelDownsample(
        _mean(P), tuple(_mean(a) for a in ex), inverse.astype(np.int64), counts.astype(np.int64)
    )


_MAX_WORKERS = 1024
"""Most KD-tree query threads (``workers``) accepted (scipy starts one thread per worker)."""


def _as_workers(workers: Any) -> int:
    """KD-tree query threads: an integer in [1, _MAX_WORKERS], or -1 for all cores (as scipy)."""
    w = as_int(workers, "workers", min=-1, max=_MAX_WORKERS)
    if w == 0:
        raise InvalidInputError(f"workers: expected an integer in [1, {_MAX_WORKERS}] or -1, got 0")
    return w


def remove_outliers(
    points: ArrayLike, *, k: int = 16, std_ratio: float = 2.0, workers: int = 1
) -> NDArray[np.bool_]:
    """Statistical outlier removal: drop points far from their neighbours.

    For each point the mean distance to its ``k`` nearest neighbours is computed; points whose
    mean distance exceeds ``mean + std_ratio * std`` over the cloud are outliers (the PCL / Open3D
    rule). An extension of the paper, which does not say how its stereo clouds were cleaned.

    Parameters
    ----------
    points : (N, 3) array_like of float
        Points [m], within ``±MAX_COORDINATE``.
    k : int
        Neighbours per point (excluding the point itself), >= 1.
    std_ratio : float
        Threshold in standard deviations, > 0.
    workers : int
        Threads for the KD-tree query, in [1, 1024], or -1 for all cores.

    Returns
    -------
    (N,) ndarray of bool
        ``True`` for the points to keep.
    """
    P = as_points(points, "points", min_len=0, max_abs=MAX_COORDINATE)
    k = as_int(k, "k", min=1)
    ratio = check_positive(std_ratio, "std_ratio")
    workers = _as_workers(workers)
    if len(P) <= 1:
        return np.ones(len(P), dtype=bool)
    kk = min(k, len(P) - 1)
    dist, _ = cKDTree(P).query(P, k=kk + 1, workers=workers)
    mean_d = dist[:, 1:].mean(axis=1)
    thr = mean_d.mean() + ratio * mean_d.std()
    return mean_d <= thr


# ----------------------------------------------------------------------------------------------
# normals
# ----------------------------------------------------------------------------------------------


def smallest_eigenvectors(matrices: ArrayLike) -> NDArray[np.float64]:
    """Unit eigenvectors of the smallest eigenvalue of symmetric (N, 3, 3) matrices.

    The closed form :func:`estimate_normals` uses for the covariance of each neighbourhood
    (Sec. IV-B); signs are arbitrary. ``(N, 3)`` out.
    """
    C = as_array(matrices, "matrices", (None, 3, 3))
    if not np.allclose(C, np.swapaxes(C, 1, 2), rtol=1e-9, atol=1e-12):
        raise InvalidInputError(
            "matrices: expected symmetric (N, 3, 3) matrices, got asymmetric ones"
        )
    return _smallest_eigenvectors(C)


def _smallest_eigenvectors(C: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit eigenvectors of the smallest eigenvalue of symmetric (N, 3, 3) matrices.

    Closed form (trigonometric eigenvalues, then the largest cross product of two rows of
    ``C - λ_min I``), faster than ``np.linalg.eigh`` (``docs/perception.md``); rows where that is
    ill-conditioned (repeated smallest eigenvalue, cross products near round-off) fall back to
    ``eigh``.
    """
    a00, a11, a22 = C[:, 0, 0], C[:, 1, 1], C[:, 2, 2]
    a01, a02, a12 = C[:, 0, 1], C[:, 0, 2], C[:, 1, 2]
    q = (a00 + a11 + a22) / 3.0
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    p2 = (a00 - q) ** 2 + (a11 - q) ** 2 + (a22 - q) ** 2 + 2.0 * p1
    p = np.sqrt(p2 / 6.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        b00, b11, b22 = (a00 - q) / p, (a11 - q) / p, (a22 - q) / p
        b01, b02, b12 = a01 / p, a02 / p, a12 / p
        det = (
            b00 * (b11 * b22 - b12 * b12)
            - b01 * (b01 * b22 - b12 * b02)
            + b02 * (b01 * b12 - b11 * b02)
        )
        phi = np.arccos(np.clip(det / 2.0, -1.0, 1.0)) / 3.0
    lam = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    M = C.copy()
    M[:, 0, 0] -= lam
    M[:, 1, 1] -= lam
    M[:, 2, 2] -= lam
    r0, r1, r2 = M[:, 0], M[:, 1], M[:, 2]
    cands = np.stack([np.cross(r0, r1), np.cross(r0, r2), np.cross(r1, r2)], axis=1)
    norms = np.einsum("nij,nij->ni", cands, cands)
    best = np.argmax(norms, axis=1)
    rows = np.arange(len(C))
    v = cands[rows, best]
    vn = np.sqrt(norms[rows, best])
    scale = np.maximum(q * q, 1e-300)  # cross products scale with the eigenvalues squared
    bad = ~(vn > 1e-10 * scale) | ~np.isfinite(vn) | ~(p > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = v / vn[:, None]
    if bad.any():
        v[bad] = np.linalg.eigh(C[bad])[1][:, :, 0]
    return v


def estimate_normals(
    points: ArrayLike,
    *,
    radius: float,
    viewpoints: ArrayLike | None = None,
    max_neighbors: int = 30,
    min_neighbors: int = 3,
    workers: int = 1,
) -> NDArray[np.float64]:
    """Surface normals from a least-squares plane through the neighbours within a radius.

    Sec. VI-B / ref. [16] (Berkmann & Caelli): the normal of a point is the eigenvector of the
    smallest eigenvalue of the covariance of its neighbours within ``radius``. For speed the
    neighbourhood is capped at the ``max_neighbors`` nearest points inside the radius (one
    vectorised KD-tree query, batched covariance, one ``np.linalg.eigh``) — an implementation
    choice the paper does not specify.

    Parameters
    ----------
    points : (N, 3) array_like of float
        Points [m], within ``±MAX_COORDINATE``.
    radius : float
        Neighbourhood radius [m], > 0. A radius too small to hold even the point itself
        (below ~1e-154 m, where its square underflows) gives every point a NaN normal.
    viewpoints : (3,) or (N, 3) array_like of float, optional
        Camera centre(s) [m], within ``±MAX_COORDINATE``; each normal is flipped to point
        towards the camera that saw its point. Without it the sign is arbitrary (but
        deterministic).
    max_neighbors : int
        At most this many nearest neighbours (the point included) are used.
    min_neighbors : int
        Points with fewer neighbours (the point included) in the radius get a NaN normal; >= 3.
    workers : int
        Threads for the KD-tree query, in [1, 1024], or -1 for all cores.

    Returns
    -------
    (N, 3) ndarray of float64
        Unit normals (NaN rows for points with too few neighbours).
    """
    P = as_points(points, "points", min_len=0, max_abs=MAX_COORDINATE)
    r = check_positive(radius, "radius")
    max_neighbors = as_int(max_neighbors, "max_neighbors", min=3)
    min_neighbors = as_int(min_neighbors, "min_neighbors", min=3)
    if min_neighbors > max_neighbors:
        raise InvalidInputError(
            f"min_neighbors: expected <= max_neighbors ({max_neighbors}), got {min_neighbors}"
        )
    workers = _as_workers(workers)
    vp = None
    if viewpoints is not None:
        vp = as_array(viewpoints, "viewpoints", finite=False)
        vp = (
            as_array(vp, "viewpoints", (3,), max_abs=MAX_COORDINATE)
            if vp.ndim == 1
            else as_array(vp, "viewpoints", (len(P), 3), max_abs=MAX_COORDINATE)
        )
    n = len(P)
    if n == 0:
        return np.zeros((0, 3))
    k = min(max_neighbors, n)
    dist, idx = cKDTree(P).query(P, k=k, distance_upper_bound=r, workers=workers)
    if k == 1:
        dist, idx = dist[:, None], idx[:, None]
    valid = np.isfinite(dist)
    # missing neighbours point at the query point itself: they add zero to the moments below
    idx = np.where(valid, idx, np.arange(n)[:, None])
    cnt = valid.sum(axis=1).astype(np.float64)
    # A point always finds itself, unless radius**2 underflows (the tree compares squares): such
    # rows get a NaN normal below; dividing by 1 keeps their moments at 0 meanwhile.
    cnt_div = np.maximum(cnt, 1.0)
    # moments relative to the query point (precision), float32 1-D gathers (speed)
    PT = np.ascontiguousarray(P.T, dtype=np.float32)
    D = [PT[c][idx] - PT[c][:, None] for c in range(3)]
    mean = np.stack([Dc.sum(axis=1, dtype=np.float64) for Dc in D], axis=1) / cnt_div[:, None]
    C = np.empty((n, 3, 3))
    for a_, b_ in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)):
        C[:, a_, b_] = C[:, b_, a_] = np.einsum("ij,ij->i", D[a_], D[b_], dtype=np.float64)
    C /= cnt_div[:, None, None]
    C -= mean[:, :, None] * mean[:, None, :]
    normals = _smallest_eigenvectors(C)
    if vp is not None:
        flip = np.einsum("ij,ij->i", normals, vp - P) < 0
        normals[flip] *= -1.0
    else:  # deterministic sign: largest |component| positive
        big = np.argmax(np.abs(normals), axis=1)
        flip = normals[np.arange(n), big] < 0
        normals[flip] *= -1.0
    normals[cnt < min_neighbors] = np.nan
    return normals
