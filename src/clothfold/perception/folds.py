"""Fold lines: 2D detection from shadow lines, RANSAC tangent planes, 3D lifting (paper Sec. VI-A).

"Two neighboring folds or overlapping portions of the cloth create a distinct shadow line on the
shirt surface. These lines can be reliably detected in the camera images by filtering the shadow
gradients and applying a Hough transform [13]." False positives caused by the marker pattern are
removed by checking "for the spacing of gaps in the detected lines that occur at roughly the
spacing of the markers". The 2D lines are then "projected onto the cloth surface" using tangent
planes fitted by RANSAC [14].

Implementation (:func:`detect_fold_lines`):

1. *Shadow filter.* A thin dark shadow line is a valley of the grey image. The scale-normalised
   Hessian's larger eigenvalue ``σ² λ₁`` (positive across a valley) minus the scale-normalised
   gradient magnitude ``σ |∇I|`` responds to thin dark lines but not to step edges (the flanks of
   an edge have a large gradient; the centre of a line has none) — a second-derivative ridge filter
   in the spirit of Steger's line detector, which the paper does not name.
2. Restricted to the cloth mask, eroded so that the silhouette is not a fold, and optionally
   away from the detected marker quadrilaterals (an extension: the paper did not need marker
   information but notes it would help).
3. *Thinning.* Non-maximum suppression across the ridge (the Hessian eigenvector direction,
   quantised to 4 directions as in Canny), then a threshold on the response.
4. ``cv2.HoughLinesP`` (progressive probabilistic Hough transform, ref. [13]; OpenCV 5 returns
   (N, 4)) gives short pieces; collinear pieces are merged and each merged line is refitted by
   weighted least squares to its ridge pixels (sub-pixel angle and offset).
5. *Marker-gap filter* (the paper's rule): a line whose gaps recur at roughly the marker spacing
   is the marker pattern, not a fold. Gaps that fall inside known marker quads are not counted.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, cast

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._raster import fill_union
from clothfold._validation import (
    MAX_COORDINATE,
    as_array,
    as_image,
    as_int,
    as_mask,
    as_points,
    as_rng,
    as_transform,
    check_bool,
    check_nonnegative,
    check_positive,
)
from clothfold.errors import InvalidInputError
from clothfold.perception.cloud import _as_intrinsics, pixel_rays
from clothfold.transforms import project

__all__ = [
    "MAX_FOLD_IMAGE_PIXELS",
    "FoldLine2D",
    "FoldLine3D",
    "PlaneFit",
    "fold_ridge_response",
    "detect_fold_lines",
    "fit_plane_ransac",
    "lift_fold_lines",
]


MAX_FOLD_IMAGE_PIXELS = 2048 * 2048
"""Largest image (H × W pixels) :func:`detect_fold_lines` accepts.

The detector's time grows faster than the pixel count on large textured images; downscale larger
ones (``cv2.resize`` with ``INTER_AREA``) and scale the pixel parameters with them."""

# ----------------------------------------------------------------------------------------------
# 2D lines
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FoldLine2D:
    """A fold line detected in an image (Sec. VI-A, Fig. 3(a))."""

    p0: NDArray[np.float64]
    """(2,) first endpoint ``(u, v)`` [px]."""
    p1: NDArray[np.float64]
    """(2,) second endpoint ``(u, v)`` [px]."""
    strength: float
    """Sum of the ridge response over the line's supporting pixels [grey levels × px]."""
    support: float
    """Length of the line covered by ridge pixels [px]."""

    @property
    def angle(self) -> float:
        """Direction of ``p1 - p0`` in ``[0, π)`` [rad] (u right, v down)."""
        d = self.p1 - self.p0
        return float(np.arctan2(d[1], d[0]) % np.pi)

    @property
    def length(self) -> float:
        """Distance between the endpoints [px]."""
        return float(np.linalg.norm(self.p1 - self.p0))

    def distance(self, pixels: ArrayLike) -> NDArray[np.float64]:
        """(N,) distance of ``pixels`` ((N, 2)) to the segment ``p0``–``p1`` [px]."""
        q = as_points(pixels, "pixels", dim=2, min_len=0)
        return _segment_distance(q, self.p0, self.p1)


def _segment_distance(
    q: NDArray[np.float64], p0: NDArray[np.float64], p1: NDArray[np.float64]
) -> NDArray[np.float64]:
    d = p1 - p0
    dd = float(d @ d)
    t = np.clip(((q - p0) @ d) / dd, 0.0, 1.0) if dd > 0 else np.zeros(len(q))
    return np.linalg.norm(q - (p0 + t[:, None] * d), axis=1)


def _grey(image: NDArray[np.uint8]) -> NDArray[np.float32]:
    image = np.ascontiguousarray(image)
    g = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
    return g.astype(np.float32)


def fold_ridge_response(
    image: ArrayLike, *, sigma: float = 1.5, edge_weight: float = 2.0
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """The shadow-line filter of :func:`detect_fold_lines` (step 1).

    Parameters
    ----------
    image : (H, W) or (H, W, 3) array_like of uint8
        Grey or RGB image; (H, W, 1) counts as grey.
    sigma : float
        Gaussian scale [px], about the half-width of the shadow lines.
    edge_weight : float
        Weight ``α`` of the gradient term, which cancels the response on the flanks of step edges
        (``docs/perception.md`` for the choice of the default).

    Returns
    -------
    response : (H, W) ndarray of float32
        ``σ² λ₁ - α σ |∇I|`` [grey levels]; large on thin dark lines, small on step edges.
    normal_angle : (H, W) ndarray of float32
        Direction of the line normal (across the ridge) [rad], in ``(-π/2, π/2]``.
    """
    img = as_image(image, "image")
    s = check_positive(sigma, "sigma")
    if s > _MAX_SIGMA:  # the kernel (about 6 sigma wide) would be huge and slow
        raise InvalidInputError(f"sigma: expected a value in (0, {_MAX_SIGMA:g}] px, got {sigma!r}")
    alpha = check_nonnegative(edge_weight, "edge_weight")
    if alpha > _MAX_EDGE_WEIGHT:  # float32 responses would overflow
        raise InvalidInputError(
            f"edge_weight: expected a value in [0, {_MAX_EDGE_WEIGHT:g}], got {edge_weight!r}"
        )
    g = cv2.GaussianBlur(_grey(img), (0, 0), s, borderType=cv2.BORDER_REPLICATE)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
    dxx = cv2.Sobel(g, cv2.CV_32F, 2, 0, ksize=3, scale=0.25)
    dyy = cv2.Sobel(g, cv2.CV_32F, 0, 2, ksize=3, scale=0.25)
    dxy = cv2.Sobel(g, cv2.CV_32F, 1, 1, ksize=3, scale=0.25)
    disc = cv2.magnitude(0.5 * (dxx - dyy), dxy)
    lam1 = cv2.addWeighted(dxx, 0.5, dyy, 0.5, 0.0) + disc
    grad = cv2.magnitude(gx, gy)
    response = cv2.addWeighted(lam1, s * s, grad, -alpha * s, 0.0)
    normal_angle = 0.5 * cv2.phase(dxx - dyy, 2.0 * dxy)  # in [0, π)
    normal_angle[normal_angle > np.pi / 2] -= np.float32(np.pi)
    return cast("NDArray[np.float32]", response), cast("NDArray[np.float32]", normal_angle)


_MAX_SIGMA = 1000.0
_MAX_EDGE_WEIGHT = 1e6

_NMS_STEPS = np.array([(1, 0), (1, 1), (0, 1), (-1, 1)], dtype=np.intp)  # (du, dv) per bin


def _nms(
    response: NDArray[np.float32], angle: NDArray[np.float32], candidates: NDArray[np.bool_]
) -> NDArray[np.bool_]:
    """Non-maximum suppression across the ridge (normal quantised to 4 directions, as Canny).

    Only the ``candidates`` pixels are tested (sparse); the result is a subset of them.
    """
    h, w = response.shape
    v, u = np.nonzero(candidates)
    q = np.round(angle[v, u] * np.float32(4.0 / np.pi)).astype(np.intp) % 4
    du, dv = _NMS_STEPS[q, 0], _NMS_STEPS[q, 1]
    c = response[v, u]
    ua, va = np.clip(u + du, 0, w - 1), np.clip(v + dv, 0, h - 1)
    ub, vb = np.clip(u - du, 0, w - 1), np.clip(v - dv, 0, h - 1)
    keep = (c >= response[va, ua]) & (c > response[vb, ub])
    out = np.zeros((h, w), bool)
    out[v[keep], u[keep]] = True
    return out


def _marker_suppression(
    corners: NDArray[np.float64], shape: tuple[int, int], margin: float
) -> NDArray[np.bool_]:
    """Pixels on or near the marker quads (each quad scaled about its centre by 1 + margin)."""
    sup = np.zeros(shape, np.uint8)
    if len(corners):
        c = corners.mean(axis=1, keepdims=True)
        big = c + (corners - c) * (1.0 + margin)
        fill_union(sup, (np.round(q).astype(np.int32) for q in big), 1)  # overlaps stay filled
    return sup.astype(bool)


def _line_params(seg: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Angle in [0, π) and signed offset ``n · p`` with ``n = (-sin, cos)`` for (N, 4) segments."""
    d = seg[:, 2:] - seg[:, :2]
    ang = np.arctan2(d[:, 1], d[:, 0]) % np.pi
    n = np.stack([-np.sin(ang), np.cos(ang)], axis=1)
    mid = 0.5 * (seg[:, :2] + seg[:, 2:])
    return ang, np.einsum("ij,ij->i", n, mid)


def _cluster_segments(
    seg: NDArray[np.float64], angle_tol: float, dist_tol: float
) -> list[NDArray[np.intp]]:
    """Greedy clustering of collinear segments (longest first)."""
    length = np.linalg.norm(seg[:, 2:] - seg[:, :2], axis=1)
    order = np.argsort(-length, kind="stable")
    free = np.ones(len(seg), bool)
    mids = 0.5 * (seg[:, :2] + seg[:, 2:])
    ang, _ = _line_params(seg)
    clusters = []
    for i in order:
        if not free[i]:
            continue
        n = np.array([-np.sin(ang[i]), np.cos(ang[i])])
        off = n @ mids[i]
        dang = np.abs((ang - ang[i] + np.pi / 2) % np.pi - np.pi / 2)
        d0 = np.abs(seg[:, :2] @ n - off)
        d1 = np.abs(seg[:, 2:] @ n - off)
        member = free & (dang <= angle_tol) & (d0 <= dist_tol) & (d1 <= dist_tol)
        member[i] = True
        free &= ~member
        clusters.append(np.flatnonzero(member))
    return clusters


def _fit_line(
    pts: NDArray[np.float64], wts: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Weighted total-least-squares line: (centroid, unit direction), closed form in 2D."""
    wsum = wts.sum()
    c = (wts @ pts) / wsum
    d = pts - c
    wd = d * wts[:, None]
    cxx, cyy, cxy = wd[:, 0] @ d[:, 0], wd[:, 1] @ d[:, 1], wd[:, 0] @ d[:, 1]
    phi = 0.5 * np.arctan2(2.0 * cxy, cxx - cyy)
    return c, np.array([np.cos(phi), np.sin(phi)])


def _runs(occupied: NDArray[np.bool_]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Start and end (exclusive) indices of the True runs of a 1-D mask."""
    x = np.concatenate([[False], occupied, [False]]).astype(np.int8)
    dx = np.diff(x)
    return np.flatnonzero(dx == 1), np.flatnonzero(dx == -1)


def detect_fold_lines(
    image: ArrayLike,
    *,
    mask: ArrayLike | None = None,
    marker_corners: ArrayLike | None = None,
    marker_spacing: float | None = None,
    sigma: float = 1.5,
    min_response: float = 6.0,
    mask_erosion: int | None = None,
    marker_margin: float = 0.3,
    min_length: float = 60.0,
    hough_threshold: int = 12,
    min_piece_length: float = 12.0,
    max_piece_gap: float = 4.0,
    max_gap: float = 80.0,
    angle_tolerance: float = 3.0,
    distance_tolerance: float = 3.0,
    gap_period_tolerance: float = 0.3,
    ray_origin: ArrayLike | None = None,
    max_ray_offset: float | None = None,
    max_lines: int | None = None,
) -> list[FoldLine2D]:
    """Detect fold lines from their shadow lines (Sec. VI-A, Fig. 3(a)).

    Parameters
    ----------
    image : (H, W) or (H, W, 3) array_like of uint8
        Grey or RGB camera image (rendered with shadows; (H, W, 1) counts as grey), at most
        :data:`MAX_FOLD_IMAGE_PIXELS` pixels.
    mask : (H, W) array_like of bool, optional
        Cloth pixels; eroded by ``mask_erosion`` so that the silhouette is not reported as a fold.
    marker_corners : (K, 4, 2) array_like of float, optional
        Detected marker quads [px] (:attr:`MarkerDetections.corners`); ridge pixels on them (and a
        ``marker_margin`` around them) are ignored — an extension of the paper.
    marker_spacing : float, optional
        Centre-to-centre spacing of the markers in the image [px] for the paper's gap filter;
        estimated from ``marker_corners`` (median nearest-neighbour distance) when not given.
        Without both, the gap filter is off.
    sigma : float
        Scale of the shadow filter [px].
    min_response : float
        Threshold on the ridge response [grey levels] (``docs/perception.md`` relates it to the
        depth of a shadow line).
    mask_erosion : int, optional
        Erosion of ``mask`` [px]; default ``ceil(3 * sigma) + 2``.
    marker_margin : float
        Relative enlargement of the marker quads for the suppression.
    min_length : float
        Minimum covered length of a reported line [px].
    hough_threshold, min_piece_length, max_piece_gap
        ``cv2.HoughLinesP`` votes, ``minLineLength`` and ``maxLineGap`` [px] for the pieces.
    max_gap : float
        Largest gap [px] bridged when merging collinear pieces into one line.
    angle_tolerance, distance_tolerance : float
        Collinearity tolerances for merging [deg], [px].
    gap_period_tolerance : float
        Relative tolerance on the gap period in the marker-gap filter.
    ray_origin : (2,) array_like of float, optional
        Image position of the holding gripper [px]. With ``max_ray_offset``, only lines whose
        extension passes within ``max_ray_offset`` pixels of it are kept: the paper focuses "on
        detecting folds that run in a ray within a certain offset from the gripper".
    max_ray_offset : float, optional
        See ``ray_origin`` [px].
    max_lines : int, optional
        Return at most this many lines (strongest first).

    Returns
    -------
    list of FoldLine2D
        Strongest first; empty when no fold is found (a normal result).
    """
    img = as_image(image, "image")
    h, w = img.shape[:2]
    if h * w > MAX_FOLD_IMAGE_PIXELS:
        raise InvalidInputError(
            f"image: expected at most {MAX_FOLD_IMAGE_PIXELS} pixels (MAX_FOLD_IMAGE_PIXELS; "
            f"downscale it), got {h} x {w} = {h * w}"
        )
    s = check_positive(sigma, "sigma")
    thr = check_nonnegative(min_response, "min_response")
    min_len = check_positive(min_length, "min_length")
    check_positive(max_gap, "max_gap")
    ang_tol = np.deg2rad(check_positive(angle_tolerance, "angle_tolerance"))
    dist_tol = check_positive(distance_tolerance, "distance_tolerance")
    period_tol = check_positive(gap_period_tolerance, "gap_period_tolerance")
    hough_threshold = as_int(hough_threshold, "hough_threshold", min=1)
    if max_lines is not None:
        max_lines = as_int(max_lines, "max_lines", min=1)
    check_nonnegative(min_piece_length, "min_piece_length")
    check_nonnegative(max_piece_gap, "max_piece_gap")
    if (ray_origin is None) != (max_ray_offset is None):
        raise InvalidInputError(
            "ray_origin, max_ray_offset: expected both or neither, got "
            f"ray_origin={ray_origin!r}, max_ray_offset={max_ray_offset!r}"
        )
    ray = None
    if ray_origin is not None and max_ray_offset is not None:
        ray = (
            as_array(ray_origin, "ray_origin", (2,)),
            check_nonnegative(max_ray_offset, "max_ray_offset"),
        )

    valid = np.ones((h, w), bool)
    if mask is not None:
        m = as_mask(mask, "mask", (h, w))
        ero = (
            int(np.ceil(3 * s)) + 2
            if mask_erosion is None
            else as_int(mask_erosion, "mask_erosion", min=0)
        )
        m8: NDArray[Any] = m.astype(np.uint8)
        if ero > 0:
            m8 = cv2.erode(m8, np.ones((2 * ero + 1, 2 * ero + 1), np.uint8))
        valid &= m8.astype(bool)
        if not valid.any():
            return []
    else:  # the image border is not a fold either
        b = int(np.ceil(3 * s)) + 1
        valid[:b], valid[-b:], valid[:, :b], valid[:, -b:] = False, False, False, False
    suppressed = np.zeros((h, w), bool)
    spacing = None
    if marker_corners is not None:
        corners = as_array(marker_corners, "marker_corners")
        if corners.size == 0:
            corners = corners.reshape(0, 4, 2)
        if corners.ndim != 3 or corners.shape[1:] != (4, 2):
            raise InvalidInputError(
                f"marker_corners: expected shape (K, 4, 2), got {tuple(corners.shape)}"
            )
        check_nonnegative(marker_margin, "marker_margin")
        suppressed = _marker_suppression(corners, (h, w), marker_margin)
        if len(corners) >= 2 and marker_spacing is None:
            centres = corners.mean(axis=1)
            dd = np.linalg.norm(centres[:, None] - centres[None], axis=2)
            np.fill_diagonal(dd, np.inf)
            spacing = float(np.median(dd.min(axis=1)))
    if marker_spacing is not None:
        spacing = check_positive(marker_spacing, "marker_spacing")

    response, normal_angle = fold_ridge_response(img, sigma=s)
    ridge = _nms(response, normal_angle, (response > thr) & valid & ~suppressed)
    if np.count_nonzero(ridge) < hough_threshold:
        return []
    segs = cv2.HoughLinesP(
        ridge.astype(np.uint8) * 255,
        rho=1.0,
        theta=np.pi / 180.0,
        threshold=hough_threshold,
        minLineLength=float(min_piece_length),
        maxLineGap=float(max_piece_gap),
    )
    if segs is None:
        return []
    seg = np.asarray(segs, dtype=np.float64).reshape(-1, 4)  # OpenCV 5: (N, 4); 4.x: (N, 1, 4)
    if len(seg) == 0:
        return []

    # ridge pixels, for the least-squares refit and the coverage analysis
    rv, ru = np.nonzero(ridge)
    rpts = np.column_stack([ru, rv]).astype(np.float64)
    rw = response[rv, ru].astype(np.float64)
    rn = np.column_stack([np.cos(normal_angle[rv, ru]), np.sin(normal_angle[rv, ru])])

    candidates = []
    seg_len = np.linalg.norm(seg[:, 2:] - seg[:, :2], axis=1)
    for members in _cluster_segments(seg, ang_tol, dist_tol):
        if seg_len[members].sum() < 0.5 * min_len:
            continue  # cannot reach min_length: skip the refit (speed)
        if spacing is not None and marker_corners is None:
            # speed: the Hough pieces alone already show the marker gap pattern (sparse, short,
            # periodic); the refined line is checked again below
            pieces = _pieces_as_line(seg[members])
            span = pieces.runs[-1, 1] - pieces.runs[0, 0]
            if pieces.support < 0.5 * span and _periodic_gaps(pieces, spacing, period_tol):
                continue
        cand = _refine(seg[members], rpts, rw, rn, dist_tol, suppressed | ~valid, max_gap)
        candidates.extend(cand)
    # second pass: refitted lines of different clusters may coincide
    lines = _merge_refined(
        candidates, rpts, rw, rn, ang_tol, dist_tol, suppressed | ~valid, max_gap
    )
    out = []
    for ln in lines:
        if ln.support < min_len:
            continue
        if spacing is not None and _periodic_gaps(ln, spacing, period_tol):
            continue
        if ray is not None:
            d = ln.p1 - ln.p0
            nrm = np.array([-d[1], d[0]]) / max(float(np.linalg.norm(d)), 1e-12)
            if abs(float((ray[0] - ln.p0) @ nrm)) > ray[1]:
                continue
        out.append(FoldLine2D(ln.p0, ln.p1, float(ln.strength), float(ln.support)))
    out.sort(key=lambda f: -f.strength)
    return out if max_lines is None else out[:max_lines]


class _Line(NamedTuple):
    p0: NDArray[np.float64]
    p1: NDArray[np.float64]
    strength: float
    support: float
    runs: NDArray[np.float64]  # (R, 2) covered intervals along p0 -> p1 [px]


def _refine(
    segs: NDArray[np.float64],
    rpts: NDArray[np.float64],
    rw: NDArray[np.float64],
    rn: NDArray[np.float64],
    dist_tol: float,
    unknown: NDArray[np.bool_],
    max_gap: float,
) -> list[_Line]:
    """Refit a cluster of collinear pieces to its ridge pixels; split it at gaps > ``max_gap``."""
    ends = segs.reshape(-1, 2)
    lengths = np.repeat(np.linalg.norm(segs[:, 2:] - segs[:, :2], axis=1), 2)
    c, d = _fit_line(ends, lengths + 1e-9)
    return _support_lines(c, d, ends, rpts, rw, rn, dist_tol, unknown, max_gap)


_COS_ORIENTATION = float(np.cos(np.deg2rad(10.0)))
"""Ridge pixels support a line when their normal is within 10° of the line's normal."""


def _support_lines(
    c: NDArray[np.float64],
    d: NDArray[np.float64],
    ends: NDArray[np.float64],
    rpts: NDArray[np.float64],
    rw: NDArray[np.float64],
    rn: NDArray[np.float64],
    dist_tol: float,
    unknown: NDArray[np.bool_],
    max_gap: float,
) -> list[_Line]:
    h, w = unknown.shape
    out: list[_Line] = []
    # one pass over all ridge pixels with a generous band, then refits on that subset only
    n = np.array([-d[1], d[0]])
    t_ends = (ends - c) @ d
    lo, hi = t_ends.min() - 2 * dist_tol, t_ends.max() + 2 * dist_tol
    rel = rpts - c
    t = rel @ d
    # ridge pixels near the line whose own orientation agrees (not a crossing line)
    aligned = np.abs(rn @ n) >= _COS_ORIENTATION
    cand = np.flatnonzero(aligned & (np.abs(rel @ n) <= 3 * dist_tol) & (t >= lo) & (t <= hi))
    if len(cand) < 3:
        return out
    rpts, rw = rpts[cand], rw[cand]
    for _ in range(2):  # refit twice: pieces -> ridge pixels -> ridge pixels
        n = np.array([-d[1], d[0]])
        rel = rpts - c
        near = np.abs(rel @ n) <= dist_tol
        if np.count_nonzero(near) < 3:
            return out
        c, d = _fit_line(rpts[near], rw[near])
        if d @ (ends[-1] - ends[0]) < 0:
            d = -d
    n = np.array([-d[1], d[0]])
    rel = rpts - c
    t = rel @ d
    t_ends = (ends - c) @ d
    lo, hi = t_ends.min() - 2 * dist_tol, t_ends.max() + 2 * dist_tol
    near = (np.abs(rel @ n) <= dist_tol) & (t >= lo) & (t <= hi)
    tt, ww = t[near], rw[near]
    if len(tt) == 0:
        return out
    t0 = float(np.floor(tt.min()))
    nb = int(np.ceil(tt.max() - t0)) + 1
    bins = np.clip((tt - t0).astype(np.int64), 0, nb - 1)
    occ = np.bincount(bins, minlength=nb) > 0
    # samples along the line that fall on markers / outside the cloth are unknown, not gaps
    ts = t0 + np.arange(nb) + 0.5
    q = c + ts[:, None] * d
    qi = np.clip(np.round(q).astype(np.int64), [0, 0], [w - 1, h - 1])
    unk = unknown[qi[:, 1], qi[:, 0]]
    filled = occ | unk
    # split at long gaps (false runs of `filled` longer than max_gap)
    starts, stops = _runs(~filled)
    cut = [(a, b) for a, b in zip(starts, stops, strict=True) if b - a > max_gap]
    bounds = [0]
    for a, b in cut:
        bounds += [a, b]
    bounds.append(nb)
    for lo_i, hi_i in zip(bounds[::2], bounds[1::2], strict=True):
        seg_occ = occ[lo_i:hi_i]
        if not seg_occ.any():
            continue
        idx = np.flatnonzero(seg_occ)
        a_i, b_i = lo_i + idx[0], lo_i + idx[-1] + 1
        sel = (bins >= a_i) & (bins < b_i)
        # runs of the line that are ridge or unknown (marker / off-cloth), relative to p0 [px];
        # holes of <= 2 px are bridged
        rs, re = _runs(filled[a_i:b_i])
        runs = _bridge(np.column_stack([rs, re]).astype(np.float64), 2.0)
        p0 = c + (t0 + a_i) * d
        p1 = c + (t0 + b_i) * d
        out.append(_Line(p0, p1, float(ww[sel].sum()), float(occ[a_i:b_i].sum()), runs))
    return out


def _pieces_as_line(segs: NDArray[np.float64]) -> _Line:
    """The Hough pieces of one cluster as a line with covered runs (for the gap filter)."""
    ends = segs.reshape(-1, 2)
    lengths = np.repeat(np.linalg.norm(segs[:, 2:] - segs[:, :2], axis=1), 2)
    c, d = _fit_line(ends, lengths + 1e-9)
    t = ((ends - c) @ d).reshape(-1, 2)
    iv = np.sort(t, axis=1)
    iv = iv[np.argsort(iv[:, 0])]
    t0 = iv[0, 0]
    runs = _bridge(iv - t0, 0.0)
    cover = float((runs[:, 1] - runs[:, 0]).sum())
    return _Line(c + t0 * d, c + iv[:, 1].max() * d, 0.0, cover, runs)


def _bridge(runs: NDArray[np.float64], gap: float) -> NDArray[np.float64]:
    if len(runs) <= 1:
        return runs
    out = [runs[0].copy()]
    for r in runs[1:]:
        if r[0] - out[-1][1] <= gap:
            out[-1][1] = r[1]
        else:
            out.append(r.copy())
    return np.array(out)


def _merge_refined(
    lines: list[_Line],
    rpts: NDArray[np.float64],
    rw: NDArray[np.float64],
    rn: NDArray[np.float64],
    ang_tol: float,
    dist_tol: float,
    unknown: NDArray[np.bool_],
    max_gap: float,
) -> list[_Line]:
    if len(lines) <= 1:
        return lines
    seg = np.array([np.concatenate([ln.p0, ln.p1]) for ln in lines])
    out: list[_Line] = []
    for members in _cluster_segments(seg, ang_tol, dist_tol):
        if len(members) == 1:
            out.append(lines[members[0]])
            continue
        ends = seg[members].reshape(-1, 2)
        lengths = np.repeat(np.linalg.norm(seg[members, 2:] - seg[members, :2], axis=1), 2)
        c, d = _fit_line(ends, lengths + 1e-9)
        out.extend(_support_lines(c, d, ends, rpts, rw, rn, dist_tol, unknown, max_gap))
    return out


def _periodic_gaps(line: _Line, spacing: float, tol: float) -> bool:
    """The paper's marker filter: the line's gaps recur at roughly the marker spacing.

    The covered runs of the line are cleaned first: gaps shorter than 0.25 ``spacing`` are
    bridged (holes inside one marker) and runs shorter than 3 px dropped (noise). The line
    is the marker pattern when it is left with >= 2 pieces, every piece is shorter than
    0.6 ``spacing`` (a marker, not a fold), and at least 60 % of the distances between
    consecutive piece centres are within ``tol * spacing`` of a multiple of ``spacing`` (a
    marker may be missing).
    """
    runs = _bridge(line.runs, 0.25 * spacing)
    runs = runs[(runs[:, 1] - runs[:, 0]) >= 3.0]
    if len(runs) < 2:
        return False
    pieces = runs[:, 1] - runs[:, 0]
    if pieces.max() > 0.6 * spacing:
        return False
    ratio = np.diff(runs.mean(axis=1)) / spacing
    k = np.maximum(np.round(ratio), 1.0)
    periodic = np.abs(ratio - k) <= tol
    return bool(periodic.mean() >= 0.6)


# ----------------------------------------------------------------------------------------------
# RANSAC planes and 3D lines
# ----------------------------------------------------------------------------------------------


class PlaneFit(NamedTuple):
    """Result of :func:`fit_plane_ransac`."""

    normal: NDArray[np.float64]
    """(3,) unit plane normal (sign: towards the origin side is arbitrary; see the function)."""
    point: NDArray[np.float64]
    """(3,) centroid of the inliers, a point on the plane [m]."""
    inliers: NDArray[np.bool_]
    """(N,) inlier mask (distance to the plane <= threshold)."""
    rms: float
    """Root-mean-square distance of the inliers to the plane [m]."""


def fit_plane_ransac(
    points: ArrayLike,
    *,
    threshold: float = 0.005,
    n_hypotheses: int = 256,
    rng: np.random.Generator | int | None = None,
    refit: bool = True,
) -> PlaneFit:
    """Fit a plane with RANSAC (ref. [14]), vectorised, then refit on the inliers by SVD.

    All ``n_hypotheses`` minimal samples (3 points) are scored at once with a (N, H) distance
    matrix (chunked for large N); the hypothesis with the most inliers (ties: smallest summed
    inlier distance) wins, and the plane is refitted to its inliers by SVD (twice, recomputing the
    inliers in between).

    Parameters
    ----------
    points : (N, 3) array_like of float
        Points [m], N >= 3, within ``±MAX_COORDINATE``
        (:data:`clothfold._validation.MAX_COORDINATE`, 1e6 m).
    threshold : float
        Inlier distance [m], > 0.
    n_hypotheses : int
        Number of random 3-point hypotheses, in [1, 100000].
    rng : numpy.random.Generator or int, optional
        Random source (same seed, same result).
    refit : bool
        Refit the winning plane to its inliers (SVD).

    Returns
    -------
    PlaneFit
        ``normal`` is oriented so that its largest-magnitude component is positive.
    """
    P = as_points(points, "points", min_len=3, max_abs=MAX_COORDINATE)
    thr = check_positive(threshold, "threshold")
    n_hypotheses = as_int(n_hypotheses, "n_hypotheses", min=1, max=100_000)  # bounded memory
    refit = check_bool(refit, "refit")
    rng = as_rng(rng)
    n = len(P)
    centre = P.mean(axis=0)
    Q = P - centre  # better conditioning
    idx = rng.integers(0, n, size=(n_hypotheses, 3))
    a, b, c = Q[idx[:, 0]], Q[idx[:, 1]], Q[idx[:, 2]]
    nrm = np.cross(b - a, c - a)
    norm = np.linalg.norm(nrm, axis=1)
    ok = norm > 1e-12 * max(float(np.abs(Q).max()) ** 2, 1e-300)
    if not ok.any():
        raise InvalidInputError("points: all points are collinear or coincident; no plane")
    nrm = nrm[ok] / norm[ok, None]
    off = np.einsum("ij,ij->i", nrm, a[ok])
    best_count, best_cost, best = -1, np.inf, 0
    chunk = max(1, int(4_000_000 // max(n, 1)))
    for s in range(0, len(nrm), chunk):
        dist = np.abs(Q @ nrm[s : s + chunk].T - off[s : s + chunk])  # (N, h)
        inl = dist <= thr
        count = inl.sum(axis=0)
        cost = np.where(inl, dist, 0.0).sum(axis=0)
        # lexicographic: most inliers, then smallest cost
        j = int(np.lexsort((cost, -count))[0])
        if count[j] > best_count or (count[j] == best_count and cost[j] < best_cost):
            best_count, best_cost, best = int(count[j]), float(cost[j]), s + j
    normal, d0 = nrm[best], off[best]
    point = normal * d0
    inliers = np.abs(Q @ normal - d0) <= thr
    if refit:
        for _ in range(2):
            if inliers.sum() < 3:
                break
            q = Q[inliers]
            point = q.mean(axis=0)
            _, _, vt = np.linalg.svd(q - point, full_matrices=False)
            normal = vt[2]
            inliers = np.abs((Q - point) @ normal) <= thr
    big = int(np.argmax(np.abs(normal)))
    if normal[big] < 0:
        normal = -normal
    resid = (Q[inliers] - point) @ normal
    rms = float(np.sqrt(np.mean(resid**2))) if len(resid) else float("nan")
    if inliers.any():
        point = Q[inliers].mean(axis=0)
    return PlaneFit(normal, point + centre, inliers, rms)


@dataclass(frozen=True, eq=False)
class FoldLine3D:
    """A fold line lifted onto its tangent plane (Sec. VI-A, Fig. 3(b)): ``l = a + t b``."""

    a: NDArray[np.float64]
    """(3,) the 3D point of the 2D line's first endpoint ``p0`` [m]."""
    b: NDArray[np.float64]
    """(3,) unit direction from ``p0``'s 3D point towards ``p1``'s."""
    length: float
    """Distance between the two lifted endpoints [m] (the line itself is infinite)."""
    plane_normal: NDArray[np.float64]
    """(3,) unit normal of the RANSAC tangent plane, oriented towards the camera."""
    plane_point: NDArray[np.float64]
    """(3,) a point on the tangent plane [m]."""
    inliers: NDArray[np.int64]
    """(I,) indices into ``points`` of the plane's inliers."""
    line2d: FoldLine2D
    """The 2D line it was lifted from."""

    @property
    def end(self) -> NDArray[np.float64]:
        """(3,) the lifted second endpoint ``a + length * b`` [m]."""
        return self.a + self.length * self.b


def _camera_args(camera: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if hasattr(camera, "intrinsics") and hasattr(camera, "camera_pose"):
        K, T = camera.intrinsics, camera.camera_pose
    elif isinstance(camera, Sequence) and len(camera) == 2:
        K, T = camera
    else:
        raise InvalidInputError(
            "camera: expected a View-like object with .intrinsics and .camera_pose or a tuple "
            f"(intrinsics (3, 3), camera_pose (4, 4)), got {type(camera).__name__}"
        )
    return _as_intrinsics(K, "camera.intrinsics"), as_transform(T, "camera.camera_pose")


def lift_fold_lines(
    lines2d: Sequence[FoldLine2D],
    points: ArrayLike,
    camera: Any,
    *,
    band: float = 6.0,
    threshold: float = 0.005,
    n_hypotheses: int = 256,
    min_inliers: int = 20,
    visible_only: bool = True,
    depth_tolerance: float = 0.02,
    zbuffer_cell: int = 4,
    rng: np.random.Generator | int | None = None,
) -> list[FoldLine3D]:
    """Lift 2D fold lines onto RANSAC tangent planes of the cloth (Sec. VI-A).

    For each 2D line, the cloud points whose projection lies within ``band`` pixels of the segment
    are collected (with ``visible_only``, only those within ``depth_tolerance`` of the nearest
    point in their ``zbuffer_cell``-pixel cell: a registered cloud also holds the far side), a
    tangent plane is fitted by :func:`fit_plane_ransac`, and the line is lifted by intersecting
    the viewing rays of its endpoints with that plane.

    Parameters
    ----------
    lines2d : sequence of FoldLine2D
        Lines detected in the image of ``camera``.
    points : (N, 3) array_like of float
        Cloud points, world frame [m] (e.g. this view's depth points or a registered cloud). Any
        frame works when ``camera`` is given in the same frame, e.g. a gripper-frame cloud with
        ``T_gripper_camera = invert(T_world_gripper) @ T_world_camera``; the 3D lines are then in
        that frame.
    camera : View or (intrinsics, camera_pose)
        The camera that took the image: an object with ``.intrinsics`` (3, 3) and
        ``.camera_pose`` (4, 4, ``T_world_camera``), or a 2-tuple of them.
    band : float
        Half-width of the image band around each line [px].
    threshold, n_hypotheses
        As :func:`fit_plane_ransac` [m].
    min_inliers : int
        Lines whose plane has fewer inliers are dropped (not enough surface seen).
    visible_only : bool, depth_tolerance : float, zbuffer_cell : int
        Visibility filter of the band points.
    rng : numpy.random.Generator or int, optional
        Random source for RANSAC.

    Returns
    -------
    list of FoldLine3D
        One per 2D line that could be lifted, in input order.
    """
    lines2d = list(lines2d)
    for j, ln in enumerate(lines2d):
        if not hasattr(ln, "p0") or not hasattr(ln, "p1"):
            raise InvalidInputError(
                f"lines2d[{j}]: expected a FoldLine2D with p0 and p1, got {type(ln).__name__}"
            )
    P = as_points(points, "points", min_len=0)
    K, T_world_camera = _camera_args(camera)
    bw = check_positive(band, "band")
    check_positive(depth_tolerance, "depth_tolerance")
    min_inliers = as_int(min_inliers, "min_inliers", min=3)
    rng = as_rng(rng)
    if not lines2d or len(P) < 3:
        return []
    uv, depth = project(P, K, T_world_camera)
    front = np.isfinite(uv).all(axis=1)
    origin = T_world_camera[:3, 3]
    out = []
    for ln in lines2d:
        p0 = as_array(ln.p0, "lines2d.p0", (2,))
        p1 = as_array(ln.p1, "lines2d.p1", (2,))
        lo, hi = np.minimum(p0, p1) - bw, np.maximum(p0, p1) + bw
        sel = np.flatnonzero(front & np.all((uv >= lo) & (uv <= hi), axis=1))
        sel = sel[_segment_distance(uv[sel], p0, p1) <= bw]
        if visible_only and len(sel):
            cell = np.floor(uv[sel] / max(int(zbuffer_cell), 1)).astype(np.int64)
            _, inv = np.unique(cell, axis=0, return_inverse=True)
            inv = inv.reshape(-1)
            zmin = np.full(inv.max() + 1, np.inf)
            np.minimum.at(zmin, inv, depth[sel])
            sel = sel[depth[sel] <= zmin[inv] + depth_tolerance]
        if len(sel) < max(3, min_inliers):
            continue
        try:
            fit = fit_plane_ransac(P[sel], threshold=threshold, n_hypotheses=n_hypotheses, rng=rng)
        except InvalidInputError:
            continue
        if int(fit.inliers.sum()) < min_inliers:
            continue
        normal = fit.normal if fit.normal @ (origin - fit.point) >= 0 else -fit.normal
        _, dirs = pixel_rays(np.stack([p0, p1]), K, T_world_camera)
        den = dirs @ normal
        if np.any(np.abs(den) < 1e-6):
            continue  # the plane is seen edge-on
        tpar = ((fit.point - origin) @ normal) / den
        if np.any(tpar <= 0):
            continue
        X = origin + tpar[:, None] * dirs
        v = X[1] - X[0]
        length = float(np.linalg.norm(v))
        if length < 1e-9:
            continue
        out.append(
            FoldLine3D(
                a=X[0],
                b=v / length,
                length=length,
                plane_normal=normal,
                plane_point=fit.point,
                inliers=sel[fit.inliers].astype(np.int64),
                line2d=ln,
            )
        )
    return out
