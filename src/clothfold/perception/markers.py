"""Fiducial markers: detection, 3D positions from depth, fusion over a scan (paper Sec. IV-A).

The paper prints ARTag-style markers on the shirt and detects them with a modified ARToolKitPlus;
here the markers are ArUco (OpenCV 5 :class:`cv2.aruco.ArucoDetector`, default dictionary
``DICT_4X4_100``, the one the shirt texture uses). During the 360° scan (Sec. IV-B) the 3D marker
positions of all views are collected in the holding gripper's frame, since the shirt turns with
the gripper, and fused per id; Sec. V turns them into the grasped-vertex estimate.

OpenCV 5 notes: ``ids`` comes back as (K,) (4.x: (K, 1)) and ``corners`` as a tuple of (1, 4, 2)
float32 arrays; corner order is the marker's top-left, top-right, bottom-right, bottom-left.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, NamedTuple, cast

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import (
    as_array,
    as_image,
    as_indices,
    as_int,
    as_mask,
    as_transform,
    check_bool,
)
from clothfold.errors import InvalidInputError
from clothfold.perception.bent_markers import find_bent_markers
from clothfold.perception.cloud import _as_depth, _as_intrinsics, _as_max_range, pixel_rays
from clothfold.transforms import transform_points

__all__ = [
    "DEFAULT_DICTIONARY",
    "MarkerDetections",
    "MarkerPositions",
    "FusedMarkers",
    "aruco_dictionary",
    "detect_markers",
    "marker_positions_3d",
    "marker_corners_3d",
    "point_in_marker_frame",
    "fuse_marker_observations",
    "markers_from_views",
    "marker_vertices_of",
]

DEFAULT_DICTIONARY = "DICT_4X4_100"
"""The ArUco dictionary printed on the shirt texture."""


# ----------------------------------------------------------------------------------------------
# detection
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class MarkerDetections:
    """ArUco markers found in one image."""

    ids: NDArray[np.int64]
    """(K,) marker ids (only ids in ``known_ids`` when that was given)."""
    corners: NDArray[np.float64]
    """(K, 4, 2) corner pixels ``(u, v)``: top-left, top-right, bottom-right, bottom-left."""
    centres: NDArray[np.float64]
    """(K, 2) marker centre pixels (intersection of the diagonals, perspective-correct; for a
    bent marker the centre of its curved square)."""
    rejected_ids: NDArray[np.int64]
    """(R,) decoded ids that are not on the shirt (not in ``known_ids``); ignored."""
    rejected_corners: NDArray[np.float64]
    """(R, 4, 2) corners of the rejected-id detections."""

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def side_lengths(self) -> NDArray[np.float64]:
        """(K,) mean side length of each quadrilateral [px]."""
        c = self.corners
        return np.linalg.norm(c - np.roll(c, -1, axis=1), axis=2).mean(axis=1)


def aruco_dictionary(name: str = DEFAULT_DICTIONARY) -> cv2.aruco.Dictionary:
    """The predefined OpenCV ArUco dictionary called ``name`` (e.g. ``"DICT_4X4_100"``)."""
    return _dictionary(_check_dictionary(name))


def _check_dictionary(name: Any) -> str:
    choices = sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_"))
    if not isinstance(name, str) or name not in choices:
        raise InvalidInputError(f"dictionary: expected one of {choices}, got {name!r}")
    return name


@lru_cache(maxsize=16)
def _dictionary(name: str) -> cv2.aruco.Dictionary:
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


@lru_cache(maxsize=32)
def _detector(name: str, params: tuple[tuple[str, Any], ...]) -> cv2.aruco.ArucoDetector:
    p = cv2.aruco.DetectorParameters()
    for key, value in params:
        setattr(p, key, value)
    return cv2.aruco.ArucoDetector(_dictionary(name), p)


def _params_key(parameters: Mapping[str, Any] | None, refine: bool) -> tuple[tuple[str, Any], ...]:
    items: dict[str, Any] = {}
    if refine:
        items["cornerRefinementMethod"] = int(cv2.aruco.CORNER_REFINE_SUBPIX)
    if parameters is not None:
        if not isinstance(parameters, Mapping):
            raise InvalidInputError(
                "parameters: expected a mapping of cv2.aruco.DetectorParameters attributes, "
                f"got {type(parameters).__name__}"
            )
        valid = {n for n in dir(cv2.aruco.DetectorParameters()) if not n.startswith("_")}
        for key, value in parameters.items():
            if key not in valid:
                raise InvalidInputError(
                    f"parameters: unknown DetectorParameters attribute {key!r}; "
                    f"expected one of {sorted(valid)}"
                )
            items[key] = value
    try:
        cache_key = tuple(sorted(items.items()))
        hash(cache_key)
    except TypeError as exc:
        raise InvalidInputError(f"parameters: values must be hashable scalars ({exc})") from None
    return cache_key


def _quad_centres(corners: NDArray[np.float64]) -> NDArray[np.float64]:
    """Intersection of the diagonals 0-2 and 1-3 of each (4, 2) quadrilateral."""
    p0, p1, p2, p3 = (corners[:, i] for i in range(4))
    d1, d2 = p2 - p0, p3 - p1
    den = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    rel = p1 - p0
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (rel[:, 0] * d2[:, 1] - rel[:, 1] * d2[:, 0]) / den
    centre = p0 + t[:, None] * d1
    bad = ~np.isfinite(centre).all(axis=1)
    centre[bad] = corners[bad].mean(axis=1)
    return centre


def _as_known_ids(known_ids: Iterable[int] | ArrayLike | None) -> NDArray[np.int64] | None:
    if known_ids is None:
        return None
    try:
        if isinstance(known_ids, set | frozenset | Mapping):
            known_ids = sorted(known_ids)
        elif isinstance(known_ids, Iterator):  # a generator: read it once
            known_ids = list(known_ids)
        flat = np.asarray(list(np.ravel(cast("ArrayLike", known_ids))))
    except Exception as exc:  # ragged lists, unorderable sets and such
        raise InvalidInputError(f"known_ids: cannot be converted to an array ({exc})") from None
    return as_indices(flat, "known_ids")


def detect_markers(
    image: ArrayLike,
    *,
    dictionary: str = DEFAULT_DICTIONARY,
    known_ids: Iterable[int] | ArrayLike | None = None,
    parameters: Mapping[str, Any] | None = None,
    refine_corners: bool = True,
    bent: bool = False,
) -> MarkerDetections:
    """Detect ArUco markers in an image (Sec. IV-A).

    Parameters
    ----------
    image : (H, W) or (H, W, 3) array_like of uint8
        Grey or RGB image; (H, W, 1) counts as grey.
    dictionary : str
        Name of an OpenCV predefined dictionary (``cv2.aruco.DICT_*``), default ``"DICT_4X4_100"``.
    known_ids : iterable of int, optional
        The ids printed on the shirt. Detections of other ids are not errors: they are left out of
        ``ids`` and reported in ``rejected_ids``. ``None`` accepts every id of the dictionary.
    parameters : mapping, optional
        Overrides of :class:`cv2.aruco.DetectorParameters` attributes (e.g.
        ``{"adaptiveThreshWinSizeMax": 33}``). Detectors are cached per dictionary and parameters.
    refine_corners : bool
        Sub-pixel corner refinement (``CORNER_REFINE_SUBPIX``), unless ``parameters`` overrides it.
    bent : bool
        Also read markers bent on the cloth, on the curved outlines of the dark blobs that hold
        no ArUco detection (:func:`~clothfold.perception.bent_markers.find_bent_markers`; an
        extension). Their centres are those of the curved square, not of the diagonals.

    Returns
    -------
    MarkerDetections
        Sorted by id (stable: duplicates keep their detection order).
    """
    img = as_image(image, "image")
    name = _check_dictionary(dictionary)
    known = _as_known_ids(known_ids)
    refine = check_bool(refine_corners, "refine_corners")
    with_bent = check_bool(bent, "bent")
    detector = _detector(name, _params_key(parameters, refine))
    img = np.ascontiguousarray(img)
    grey = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if img.ndim == 3 else img
    corners, ids, _ = detector.detectMarkers(grey)
    if ids is None or len(corners) == 0:
        ids_arr = np.zeros(0, dtype=np.int64)
        c_arr = np.zeros((0, 4, 2))
    else:
        ids_arr = np.asarray(ids).reshape(-1).astype(np.int64)
        c_arr = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2)
    centres = _quad_centres(c_arr)
    if with_bent:
        b_ids, b_corners, b_centres = find_bent_markers(
            grey, _dictionary(name), known_ids=known, exclude=centres
        )
        ids_arr = np.concatenate([ids_arr, b_ids])
        c_arr = np.concatenate([c_arr, b_corners])
        centres = np.concatenate([centres, b_centres])
    order = np.argsort(ids_arr, kind="stable")
    ids_arr, c_arr, centres = ids_arr[order], c_arr[order], centres[order]
    keep = np.ones(len(ids_arr), bool) if known is None else np.isin(ids_arr, known)
    return MarkerDetections(
        ids=ids_arr[keep],
        corners=c_arr[keep],
        centres=centres[keep],
        rejected_ids=ids_arr[~keep],
        rejected_corners=c_arr[~keep],
    )


# ----------------------------------------------------------------------------------------------
# 3D positions
# ----------------------------------------------------------------------------------------------


class MarkerPositions(NamedTuple):
    """Result of :func:`marker_positions_3d`."""

    positions: NDArray[np.float64]
    """(K, 3) marker centres, world frame [m]; NaN rows where ``valid`` is False."""
    valid: NDArray[np.bool_]
    """(K,) whether the marker had enough valid depth pixels."""


def _as_corners(corners: ArrayLike, name: str) -> NDArray[np.float64]:
    c = as_array(corners, name)
    if c.ndim != 3 or c.shape[1:] != (4, 2):
        raise InvalidInputError(f"{name}: expected shape (K, 4, 2), got {tuple(c.shape)}")
    return c


def _inside_quad(
    corners: NDArray[np.float64], shape: tuple[int, int]
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Pixel (row, col) indices whose centres lie inside the (convex) quadrilateral."""
    h, w = shape
    u0 = max(int(np.floor(corners[:, 0].min())), 0)
    u1 = min(int(np.ceil(corners[:, 0].max())), w - 1)
    v0 = max(int(np.floor(corners[:, 1].min())), 0)
    v1 = min(int(np.ceil(corners[:, 1].max())), h - 1)
    if u1 < u0 or v1 < v0:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    vv, uu = np.mgrid[v0 : v1 + 1, u0 : u1 + 1]
    uu, vv = uu.ravel(), vv.ravel()
    e = np.roll(corners, -1, axis=0) - corners  # (4, 2) edges
    cross = e[:, 0, None] * (vv[None] - corners[:, 1, None]) - e[:, 1, None] * (
        uu[None] - corners[:, 0, None]
    )
    inside = np.all(cross >= 0, axis=0) | np.all(cross <= 0, axis=0)
    return vv[inside], uu[inside]


def _depth_inputs(
    detections: MarkerDetections | ArrayLike,
    depth: ArrayLike,
    intrinsics: ArrayLike,
    camera_pose: ArrayLike,
    max_range: float | None,
    mask: ArrayLike | None,
) -> tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.bool_],
]:
    """The checked inputs of the depth lookups, and the mask of valid depth pixels.

    ``(corners, centres, depth, K, T_world_camera, ok)``; ``ok`` is finite, > 0, within
    ``max_range`` and in ``mask``.
    """
    if isinstance(detections, MarkerDetections):
        corners, centres = detections.corners, detections.centres
    else:
        corners = _as_corners(detections, "detections")
        centres = _quad_centres(corners)
    d = _as_depth(depth)
    K = _as_intrinsics(intrinsics)
    T_world_camera = as_transform(camera_pose, "camera_pose")
    r = _as_max_range(max_range)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(d) & (d > 0) & (d <= r)
    if mask is not None:
        ok &= as_mask(mask, "mask", d.shape)
    return corners, centres, d, K, T_world_camera, ok


def marker_positions_3d(
    detections: MarkerDetections | ArrayLike,
    depth: ArrayLike,
    intrinsics: ArrayLike,
    camera_pose: ArrayLike,
    *,
    max_range: float | None = 10.0,
    min_valid_fraction: float = 0.25,
    min_pixels: int = 4,
    mask: ArrayLike | None = None,
) -> MarkerPositions:
    """3D marker centres from a depth image (Sec. IV-B), robust to holes and edges.

    The marker's depth is the median of the valid depth values of the pixels inside its
    quadrilateral (0, NaN, inf and depths beyond ``max_range`` are invalid); its position is the
    viewing ray through the marker centre at that depth.

    Parameters
    ----------
    detections : MarkerDetections or (K, 4, 2) array_like of float
        Detected markers (or just their corners [px]).
    depth : (H, W) array_like of float or uint16
        Depth along the optical axis [m], or [mm] when uint16.
    intrinsics : (3, 3) array_like of float
        Pinhole matrix [px].
    camera_pose : (4, 4) array_like of float
        ``T_world_camera``.
    max_range : float, optional
        Largest valid depth [m].
    min_valid_fraction : float
        A marker is valid when at least this fraction of its pixels (and ``min_pixels``) has
        valid depth, in (0, 1].
    min_pixels : int
        Minimum number of valid depth pixels, >= 1.
    mask : (H, W) array_like of bool, optional
        Only depth of these pixels counts (e.g. the cloth mask).

    Returns
    -------
    MarkerPositions
        ``positions`` (K, 3) world frame [m] and ``valid`` (K,).
    """
    corners, centres, d, K, T_world_camera, ok = _depth_inputs(
        detections, depth, intrinsics, camera_pose, max_range, mask
    )
    frac = float(min_valid_fraction)
    if not (np.isfinite(frac) and 0 < frac <= 1):
        raise InvalidInputError(f"min_valid_fraction: expected a value in (0, 1], got {frac!r}")
    min_pixels = as_int(min_pixels, "min_pixels", min=1)
    n = len(corners)
    z = np.full(n, np.nan)
    for i in range(n):
        vv, uu = _inside_quad(corners[i], d.shape)
        if len(vv) == 0:
            continue
        good = ok[vv, uu]
        n_good = int(good.sum())
        if n_good >= min_pixels and n_good >= frac * len(vv):
            z[i] = float(np.median(d[vv[good], uu[good]]))
    valid = np.isfinite(z)
    positions = np.full((n, 3), np.nan)
    if valid.any():
        _, dirs_c = pixel_rays(centres[valid], K)
        t = z[valid] / -dirs_c[:, 2]
        p_cam = dirs_c * t[:, None]
        positions[valid] = transform_points(T_world_camera, p_cam)
    return MarkerPositions(positions, valid)


def marker_corners_3d(
    detections: MarkerDetections | ArrayLike,
    depth: ArrayLike,
    intrinsics: ArrayLike,
    camera_pose: ArrayLike,
    *,
    max_range: float | None = 10.0,
    mask: ArrayLike | None = None,
    inset: float = 0.2,
    window: int = 2,
    min_pixels: int = 3,
) -> NDArray[np.float64]:
    """3D corners of each marker's black square from a depth image (an extension of Sec. IV-B).

    The paper uses the marker centres only; the corners give the marker's orientation on the
    cloth, so that a point next to a marker can be located from it (the folding procedure's
    ``aim_shift``). A corner's depth is the median valid depth in a ``(2 window + 1)²`` pixel
    window around the point ``inset`` of the way from the corner to the centre (on the printed
    square rather than across its edge); the corner is its viewing ray at that depth.

    Parameters
    ----------
    detections : MarkerDetections or (K, 4, 2) array_like of float
        Detected markers (or just their corners [px], OpenCV order).
    depth, intrinsics, camera_pose, max_range, mask
        As :func:`marker_positions_3d`.
    inset : float
        Fraction of the way from a corner to the centre where its depth is read, in [0, 1).
    window : int
        Half-size of the depth window [px], >= 0.
    min_pixels : int
        A corner needs at least this many valid depth pixels in its window, >= 1.

    Returns
    -------
    (K, 4, 3) ndarray of float64
        Corners in the world frame [m], OpenCV order (top-left, top-right, bottom-right,
        bottom-left as the marker reads); NaN rows for markers with a corner without depth.
    """
    corners, centres, d, K, T_world_camera, ok = _depth_inputs(
        detections, depth, intrinsics, camera_pose, max_range, mask
    )
    a = float(inset)
    if not (np.isfinite(a) and 0.0 <= a < 1.0):
        raise InvalidInputError(f"inset: expected a value in [0, 1), got {inset!r}")
    w = as_int(window, "window", min=0)
    min_pixels = as_int(min_pixels, "min_pixels", min=1)
    n = len(corners)
    out = np.full((n, 4, 3), np.nan)
    if n == 0:
        return out
    h, wd = d.shape
    at = corners + a * (centres[:, None, :] - corners)  # (K, 4, 2) where the depth is read
    off = np.arange(-w, w + 1)
    du, dv = np.meshgrid(off, off)
    uu = np.rint(at[..., 0])[..., None] + du.ravel()  # (K, 4, P)
    vv = np.rint(at[..., 1])[..., None] + dv.ravel()
    inside = (uu >= 0) & (uu < wd) & (vv >= 0) & (vv < h)
    ui = np.clip(uu, 0, wd - 1).astype(np.intp)
    vi = np.clip(vv, 0, h - 1).astype(np.intp)
    good = inside & ok[vi, ui]
    z = np.where(good, d[vi, ui], np.nan)
    enough = good.sum(axis=2) >= min_pixels
    with warnings.catch_warnings():  # corners without depth: all-NaN windows, dropped below
        warnings.simplefilter("ignore", RuntimeWarning)
        zc = np.nanmedian(z, axis=2)  # (K, 4)
    valid = enough.all(axis=1)
    if valid.any():
        _, dirs_c = pixel_rays(corners[valid].reshape(-1, 2), K)
        t = zc[valid].reshape(-1) / -dirs_c[:, 2]
        out[valid] = transform_points(T_world_camera, dirs_c * t[:, None]).reshape(-1, 4, 3)
    return out


def point_in_marker_frame(
    corners: ArrayLike, uv: ArrayLike, centre: ArrayLike | None = None
) -> NDArray[np.float64]:
    """The point at ``uv`` in a seen marker's printed frame (an extension of Sec. IV-B).

    The frame of :meth:`clothfold.garment.TshirtMesh.marker_frame_coordinates`: ``u`` along the
    marker's top edge, ``v`` down its left edge, here as the corners are seen (the mean of the
    two opposite edges each, normalised); the point is ``centre + u û + v v̂``, in the frame of
    ``corners``. Locally the cloth is the marker's plane, so the further ``uv`` is from the
    centre, the less it holds on curved cloth.

    Parameters
    ----------
    corners : (4, 3) array_like of float
        The marker's corners [m], OpenCV order (:func:`marker_corners_3d`).
    uv : (2,) array_like of float
        Coordinates in the marker's frame [m].
    centre : (3,) array_like of float, optional
        The marker's centre (e.g. its fused position); default the corners' mean.

    Returns
    -------
    (3,) float64

    Examples
    --------
    >>> c = [[0, 0, 0.05], [0.05, 0, 0.05], [0.05, 0, 0], [0, 0, 0]]  # upright, facing -y
    >>> point_in_marker_frame(c, [0.0, -0.045]).round(4).tolist()  # 4.5 cm above its centre
    [0.025, 0.0, 0.07]
    """
    C = as_array(corners, "corners", (4, 3))
    w = as_array(uv, "uv", (2,))
    o = C.mean(axis=0) if centre is None else as_array(centre, "centre", (3,))
    u = (C[1] - C[0]) + (C[2] - C[3])
    v = (C[3] - C[0]) + (C[2] - C[1])
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    if nu < 1e-9 or nv < 1e-9:
        raise InvalidInputError(
            f"corners: expected a marker with non-zero edges, got edge lengths {nu / 2:g}, "
            f"{nv / 2:g} m"
        )
    return np.asarray(o + w[0] * u / nu + w[1] * v / nv, dtype=np.float64)


# ----------------------------------------------------------------------------------------------
# fusion over a scan
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FusedMarkers:
    """Marker positions fused over the views of a scan, in the holding gripper's frame."""

    ids: NDArray[np.int64]
    """(K,) marker ids, ascending, unique."""
    positions: NDArray[np.float64]
    """(K, 3) fused position of each marker, gripper frame [m] (per-axis median)."""
    counts: NDArray[np.int64]
    """(K,) number of observations fused per marker."""
    spread: NDArray[np.float64]
    """(K,) median distance of the observations from the fused position [m]."""
    corners: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 4, 3)))
    """(K, 4, 3) fused corners of each marker's square, gripper frame [m] (per-axis median of
    the observations with corners, :func:`marker_corners_3d`); NaN rows for markers without;
    empty when the fusion was given no corners."""

    def __len__(self) -> int:
        return len(self.ids)


def fuse_marker_observations(
    ids: ArrayLike,
    positions: ArrayLike,
    gripper_poses: ArrayLike,
    *,
    view_index: ArrayLike | None = None,
    valid: ArrayLike | None = None,
    min_count: int = 1,
    corners: ArrayLike | None = None,
) -> FusedMarkers:
    """Fuse marker observations of many views into one position per id (Sec. IV-B, V).

    The shirt turns with the holding gripper during the scan, so each observation (world frame)
    is first mapped into the gripper frame of its own view, ``p_gripper = T_gripper_world @
    p_world`` with ``T_world_gripper = gripper_poses[view]``; the observations of each id are then
    fused by the per-axis median (robust to a bad view).

    Parameters
    ----------
    ids : (M,) array_like of int
        Marker id of each observation.
    positions : (M, 3) array_like of float
        Observed marker centres, world frame [m]. Rows with NaN must be marked invalid.
    gripper_poses : (M, 4, 4) or (V, 4, 4) array_like of float
        Holding-gripper pose ``T_world_gripper`` of each observation, or of each view together with
        ``view_index``.
    view_index : (M,) array_like of int, optional
        View of each observation (indexes ``gripper_poses``).
    valid : (M,) array_like of bool, optional
        Observations to use (e.g. :attr:`MarkerPositions.valid`).
    min_count : int
        Ids seen fewer times are dropped, >= 1.
    corners : (M, 4, 3) array_like of float, optional
        Corners of each observation, world frame [m] (:func:`marker_corners_3d`; NaN rows
        where unknown); fused like the positions over the valid observations that have them.

    Returns
    -------
    FusedMarkers
        ``ids``, ``positions`` (gripper frame), ``counts``, ``spread`` and, with ``corners``,
        the fused ``corners``.
    """
    ids_a = as_indices(ids, "ids")
    m = len(ids_a)
    P = as_array(positions, "positions", (m, 3), finite=False)
    T_world_gripper = as_array(gripper_poses, "gripper_poses")
    if T_world_gripper.ndim != 3 or T_world_gripper.shape[1:] != (4, 4):
        raise InvalidInputError(
            "gripper_poses: expected shape (M, 4, 4) or (V, 4, 4), "
            f"got {tuple(T_world_gripper.shape)}"
        )
    for j in range(len(T_world_gripper)):
        as_transform(T_world_gripper[j], f"gripper_poses[{j}]")
    if view_index is None:
        if len(T_world_gripper) != m:
            raise InvalidInputError(
                f"gripper_poses: expected shape ({m}, 4, 4) without view_index, "
                f"got {T_world_gripper.shape}"
            )
        vi = np.arange(m)
    else:
        vi = as_indices(view_index, "view_index", len(T_world_gripper))
        if len(vi) != m:
            raise InvalidInputError(f"view_index: expected shape ({m},), got {tuple(vi.shape)}")
    ok = np.ones(m, bool) if valid is None else as_mask(valid, "valid", (m,)).copy()
    bad = ok & ~np.isfinite(P).all(axis=1)
    if bad.any():
        raise InvalidInputError(
            f"positions: {int(bad.sum())} observation(s) marked valid contain NaN or infinity"
        )
    min_count = as_int(min_count, "min_count", min=1)
    C = None
    if corners is not None:
        C = as_array(corners, "corners", (m, 4, 3), finite=False)[ok]
    ids_a, P, vi = ids_a[ok], P[ok], vi[ok]
    R = T_world_gripper[vi, :3, :3]
    t = T_world_gripper[vi, :3, 3]
    local = np.einsum("nji,nj->ni", R, P - t)  # R^T (p - t), one pose per row
    order = np.argsort(ids_a, kind="stable")
    ids_s, local = ids_a[order], local[order]
    uniq, start, counts = np.unique(ids_s, return_index=True, return_counts=True)
    fused = np.zeros((len(uniq), 3))
    spread = np.zeros(len(uniq))
    for j, (s, c) in enumerate(zip(start, counts, strict=True)):
        group = local[s : s + c]
        fused[j] = np.median(group, axis=0)
        spread[j] = np.median(np.linalg.norm(group - fused[j], axis=1))
    keep = counts >= min_count
    fused_corners = np.zeros((0, 4, 3))
    if C is not None:
        with np.errstate(invalid="ignore"):  # NaN rows stay NaN
            cl = np.einsum("nji,nkj->nki", R, C - t[:, None, :])[order]
        fused_corners = np.full((len(uniq), 4, 3), np.nan)
        for j, (s, c) in enumerate(zip(start, counts, strict=True)):
            group = cl[s : s + c]
            group = group[np.isfinite(group).all(axis=(1, 2))]
            if len(group):
                fused_corners[j] = np.median(group, axis=0)
        fused_corners = fused_corners[keep]
    return FusedMarkers(
        uniq[keep], fused[keep], counts[keep].astype(np.int64), spread[keep], fused_corners
    )


def markers_from_views(
    views: Sequence[Any],
    *,
    dictionary: str = DEFAULT_DICTIONARY,
    known_ids: Iterable[int] | ArrayLike | None = None,
    parameters: Mapping[str, Any] | None = None,
    max_range: float | None = 10.0,
    use_mask: bool = False,
    min_count: int = 1,
) -> FusedMarkers:
    """Detect, locate and fuse the markers of a scan (Sec. IV-A/B): one position per marker id.

    Parameters
    ----------
    views : sequence of :class:`clothfold.interface.View`
        Each needs ``rgb``, ``depth``, ``intrinsics``, ``camera_pose``, ``gripper_pose`` (and
        ``mask`` when ``use_mask``).
    dictionary, known_ids, parameters
        As :func:`detect_markers`.
    max_range : float, optional
        As :func:`marker_positions_3d`.
    use_mask : bool
        Use only depth of cloth pixels (``view.mask``).
    min_count : int
        As :func:`fuse_marker_observations`.

    Returns
    -------
    FusedMarkers
        Marker positions (and corners, :func:`marker_corners_3d`) in the holding gripper's
        frame.
    """
    views = list(views)
    if not views:
        raise InvalidInputError("views: expected at least 1 view, got 0")
    all_ids, all_pos, all_valid, all_view, poses, all_corners = [], [], [], [], [], []
    for i, v in enumerate(views):
        for attr in ("rgb", "depth", "intrinsics", "camera_pose", "gripper_pose"):
            if not hasattr(v, attr):
                raise InvalidInputError(
                    f"views[{i}]: expected a View with attribute {attr!r}, got {type(v).__name__}"
                )
        det = detect_markers(
            v.rgb, dictionary=dictionary, known_ids=known_ids, parameters=parameters
        )
        seen = (det, v.depth, v.intrinsics, v.camera_pose)
        mask = v.mask if use_mask else None
        mp = marker_positions_3d(*seen, max_range=max_range, mask=mask)
        all_corners.append(marker_corners_3d(*seen, max_range=max_range, mask=mask))
        all_ids.append(det.ids)
        all_pos.append(mp.positions)
        all_valid.append(mp.valid)
        all_view.append(np.full(len(det), i, dtype=np.int64))
        poses.append(as_transform(v.gripper_pose, f"views[{i}].gripper_pose"))
    return fuse_marker_observations(
        np.concatenate(all_ids),
        np.concatenate(all_pos),
        np.stack(poses),
        view_index=np.concatenate(all_view),
        valid=np.concatenate(all_valid),
        min_count=min_count,
        corners=np.concatenate(all_corners),
    )


def marker_vertices_of(
    ids: ArrayLike, marker_vertices: Mapping[int, int]
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """Mesh vertex of each marker id (Sec. IV-A: markers identify the cloth parts).

    Parameters
    ----------
    ids : (K,) array_like of int
        Marker ids (e.g. :attr:`FusedMarkers.ids`).
    marker_vertices : mapping of int to int
        Marker id -> mesh vertex (``TshirtMesh.marker_vertices``).

    Returns
    -------
    vertices : (K,) ndarray of int64
        The vertex of each id (-1 where the id is not on the mesh).
    known : (K,) ndarray of bool
        Whether the id is on the mesh; unknown ids are reported this way, never raised.
    """
    ids_a = as_indices(ids, "ids")
    if not isinstance(marker_vertices, Mapping):
        raise InvalidInputError(
            "marker_vertices: expected a mapping id -> vertex, "
            f"got {type(marker_vertices).__name__}"
        )
    verts = np.array([int(marker_vertices.get(int(i), -1)) for i in ids_a], dtype=np.int64)
    return verts, verts >= 0
