"""Markers bent on cloth: decoded on the curved outline of their black square (Sec. IV-A).

The ArUco detector (:func:`~clothfold.perception.detect_markers`) finds a marker only where the
outline of its black square is close to a quadrilateral (``polygonalApproxAccuracyRate``), and it
reads the bits through the homography of the four corners. On a hanging shirt most markers lie
across a fold or a curl of the cloth: their outlines are curved and the homography samples the
wrong cells. Here each dark blob's outer contour (adaptive thresholds at several window sizes,
as ArUco does) is split at four corners — the vertices of its convex hull simplified to a
quadrilateral — into four curved edges, and the 6 x 6 cells (one border cell, 4 x 4 bits) are
sampled on the bilinearly blended (Coons) patch of those edges, so the grid follows the bend of
the outline; when the cells read no marker, with either half of the square foreshortened (a
half turned away across a fold). A candidate is a marker when its border cells are dark (at
most ``max_border_errors`` light) and its bits are a dictionary word (exactly, by default:
``correction_rate``) whose id is printed on the shirt.

An extension of the paper (whose ARToolKitPlus reads flat squares); run after ArUco, on the
blobs that hold none of its detections (:func:`detect_markers` with ``bent=True``). The
measurement is in ``docs/perception.md``.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import as_array, as_image, as_int, check_positive, check_real
from clothfold.errors import InvalidInputError

__all__ = [
    "BENT_THRESHOLD_WINDOWS",
    "decode_bent_marker",
    "find_bent_markers",
]

BENT_THRESHOLD_WINDOWS: tuple[int, ...] = (7, 13, 23)
"""Adaptive-threshold windows [px at 640 px image width; scaled with the width, made odd]."""

_SAMPLES_PER_CELL = 6
_CELL_MARGIN = 0.2  # sample the inner 60 % of each cell
_HULL_RATES = (0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.15)
_MIN_CONTRAST = 30.0  # grey levels between the lightest and the darkest cell


def _check_rate(value: Any, name: str) -> float:
    rate = check_real(value, name, "a number in [0, 1]")
    if not 0.0 <= rate <= 1.0:
        raise InvalidInputError(f"{name}: expected a number in [0, 1], got {value!r}")
    return rate


def _check_image_and_dictionary(grey: ArrayLike, dictionary: Any) -> NDArray[np.uint8]:
    g = as_image(grey, "grey")
    if g.ndim != 2:
        raise InvalidInputError(f"grey: expected an (H, W) image, got shape {tuple(g.shape)}")
    if not isinstance(dictionary, cv2.aruco.Dictionary) or int(dictionary.markerSize) != 4:
        raise InvalidInputError(
            f"dictionary: expected a cv2.aruco.Dictionary of 4 x 4 bit markers, got {dictionary!r}"
        )
    return g


def _polyline(contour: NDArray[np.float64], i0: int, i1: int) -> Any:
    """The closed contour from index ``i0`` forward to ``i1``: points and their arclengths."""
    m = len(contour)
    pts = contour[np.arange(i0, i0 + ((i1 - i0) % m) + 1) % m]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    return pts, s


def _at(edge: Any, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points of a polyline at arclength fractions ``t``."""
    pts, s = edge
    q = t * s[-1]
    return np.stack([np.interp(q, s, pts[:, 0]), np.interp(q, s, pts[:, 1])], axis=-1)


def _reverse(edge: Any) -> Any:
    pts, s = edge
    return pts[::-1], s[-1] - s[::-1]


def _corner_indices(contour: NDArray[np.float64]) -> NDArray[np.intp] | None:
    """Contour indices of four corners (in contour order), or None when the hull is no quad."""
    order = np.asarray(cv2.convexHull(contour.astype(np.float32), returnPoints=False))
    hp = contour[order.ravel().astype(np.intp)].astype(np.float32).reshape(-1, 1, 2)
    perimeter = cv2.arcLength(hp, True)
    approx: Any = hp
    for rate in _HULL_RATES:
        approx = cv2.approxPolyDP(hp, rate * perimeter, True)
        if len(approx) <= 4:
            break
    if len(approx) != 4:
        return None
    d = np.linalg.norm(contour[None, :, :] - approx.reshape(4, 1, 2), axis=2)
    return np.sort(np.argmin(d, axis=1))


def _coons(
    top: NDArray[np.float64],
    bottom: NDArray[np.float64],
    left: NDArray[np.float64],
    right: NDArray[np.float64],
    corners: NDArray[np.float64],
    u: NDArray[np.float64],
    v: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Coons patch of four edges: (V, U, 2), rows along ``v``.

    ``top`` and ``bottom`` are sampled at ``u`` (from the left edge to the right one), ``left``
    and ``right`` at ``v`` (from the top to the bottom); ``corners`` are the top-left, top-right,
    bottom-left, bottom-right.
    """
    uu = u[None, :, None]
    vv = v[:, None, None]
    c00, c10, c01, c11 = corners
    patch = (
        (1 - vv) * top[None, :] + vv * bottom[None, :]
        + (1 - uu) * left[:, None] + uu * right[:, None]
        - (1 - uu) * (1 - vv) * c00 - uu * (1 - vv) * c10
        - (1 - uu) * vv * c01 - uu * vv * c11
    )  # fmt: skip
    return np.asarray(patch)


def decode_bent_marker(
    grey: ArrayLike,
    contour: ArrayLike,
    dictionary: cv2.aruco.Dictionary,
    *,
    max_border_errors: int = 1,
    correction_rate: float = 0.0,
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]] | None:
    """Read one marker from the outline of its black square, bent or not (Sec. IV-A).

    Parameters
    ----------
    grey : (H, W) array_like of uint8
        The image.
    contour : (N, 2) array_like of float
        The square's outer outline [px], a closed curve (either direction), N >= 8.
    dictionary : cv2.aruco.Dictionary
        The printed dictionary (4 x 4 bits and one border cell: 6 x 6 cells).
    max_border_errors : int
        Light border cells tolerated (of 20).
    correction_rate : float
        Bit errors corrected, as a fraction of the dictionary's ``maxCorrectionBits`` (ArUco's
        ``errorCorrectionRate``), in [0, 1].

    Returns
    -------
    (id, corners, centre) or None
        The dictionary id, the (4, 2) corners in OpenCV order (the marker's top-left,
        top-right, bottom-right, bottom-left) and the (2,) centre of the patch, in pixels;
        None when the outline is no quadrilateral or its cells are no dictionary word.
    """
    g = _check_image_and_dictionary(grey, dictionary)
    c = as_array(contour, "contour")
    if c.ndim != 2 or c.shape[1] != 2 or len(c) < 8:
        raise InvalidInputError(f"contour: expected shape (N >= 8, 2), got {tuple(c.shape)}")
    max_border = as_int(max_border_errors, "max_border_errors", min=0)
    rate = _check_rate(correction_rate, "correction_rate")
    return _decode(g, c.astype(np.float64), dictionary, max_border, rate)


_S = (
    np.arange(6)[:, None] + np.linspace(_CELL_MARGIN, 1 - _CELL_MARGIN, _SAMPLES_PER_CELL)[None, :]
).ravel() / 6.0
# the cells' middle (1/2 of the square) at these fractions of the edges' arclength, along the
# top-bottom and the left-right edges: the straight parameterisation first, then a half of the
# square foreshortened (turned away across a fold) on either side
_BREAKS: tuple[tuple[float, float], ...] = tuple(
    (a, b) for a in (0.5, 0.38, 0.62) for b in (0.5, 0.38, 0.62)
)


def _broken(s: NDArray[np.float64], a: float) -> NDArray[np.float64]:
    """The parameters ``s`` in [0, 1] mapped piecewise linearly so that 1/2 goes to ``a``."""
    return np.where(s <= 0.5, 2 * a * s, a + (1 - a) * (2 * s - 1))


def _decode(
    g: NDArray[np.uint8],
    c: NDArray[np.float64],
    dic: cv2.aruco.Dictionary,
    max_border: int,
    correction: float,
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]] | None:
    ci = _corner_indices(c)
    if ci is None:
        return None
    a, b, d = c[ci[0]], c[ci[1]], c[ci[3]]
    if (b - a)[0] * (d - a)[1] - (b - a)[1] * (d - a)[0] < 0:  # counter-clockwise on screen
        c = c[::-1]
        ci = np.sort(len(c) - 1 - ci)
    # edge k runs from corner k to corner k + 1 (clockwise on screen); bottom and left reversed
    e = [_polyline(c, int(ci[k]), int(ci[(k + 1) % 4])) for k in range(4)]
    lengths = [x[1][-1] for x in e]
    if min(lengths) < 6.0 or min(lengths) < 0.3 * max(lengths):
        return None
    top, right, bottom, left = e[0], e[1], _reverse(e[2]), _reverse(e[3])
    quad = np.array([top[0][0], top[0][-1], bottom[0][0], bottom[0][-1]])
    n = _SAMPLES_PER_CELL
    for au, av in _BREAKS:
        u, v = _broken(_S, au), _broken(_S, av)
        patch = _coons(_at(top, u), _at(bottom, u), _at(left, v), _at(right, v), quad, u, v)
        patch = patch.astype(np.float32)
        vals = cv2.remap(g, patch[..., 0], patch[..., 1], cv2.INTER_LINEAR)
        cells = vals.reshape(6, n, 6, n).mean(axis=(1, 3))
        if cells.max() - cells.min() < _MIN_CONTRAST:
            return None
        thr, _ = cv2.threshold(vals, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        bits = (cells > thr).astype(np.uint8)
        border = int(bits[0].sum() + bits[5].sum() + bits[1:5, 0].sum() + bits[1:5, 5].sum())
        if border > max_border:
            continue
        ok, idx, rot = dic.identify(np.ascontiguousarray(bits[1:5, 1:5]), correction)
        if not ok:
            continue
        corners = np.roll(quad[[0, 1, 3, 2]], int(rot), axis=0)
        cu, cv_ = np.array([au]), np.array([av])
        mid = _coons(_at(top, cu), _at(bottom, cu), _at(left, cv_), _at(right, cv_), quad, cu, cv_)
        return int(idx), corners, mid[0, 0]
    return None


def find_bent_markers(
    grey: ArrayLike,
    dictionary: cv2.aruco.Dictionary,
    *,
    known_ids: ArrayLike | None = None,
    exclude: ArrayLike | None = None,
    threshold_windows: tuple[int, ...] = BENT_THRESHOLD_WINDOWS,
    threshold_constant: float = 7.0,
    min_perimeter_rate: float = 0.05,
    min_solidity: float = 0.75,
    max_border_errors: int = 1,
    correction_rate: float = 0.0,
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Markers bent on the cloth, one per id (module docstring; Sec. IV-A).

    Parameters
    ----------
    grey : (H, W) array_like of uint8
        The image.
    dictionary : cv2.aruco.Dictionary
        The printed dictionary (4 x 4 bits).
    known_ids : (K,) array_like of int, optional
        Only these ids are markers (the ids printed on the shirt); ``None``: every id.
    exclude : (E, 2) array_like of float, optional
        Pixels of markers found already (ArUco's centres): a blob around one is skipped.
    threshold_windows : tuple of int
        Adaptive-threshold windows [px at 640 px width; scaled with the image width].
    threshold_constant : float
        Subtracted from the local mean (``cv2.adaptiveThreshold``'s ``C``).
    min_perimeter_rate : float
        Outlines shorter than this fraction of the image's larger side are skipped
        (ArUco's ``minMarkerPerimeterRate``).
    min_solidity : float
        Blobs filling less of their convex hull are skipped (two markers or a marker and a
        shadow merged), in [0, 1].
    max_border_errors : int
        Light border cells tolerated (of 20).
    correction_rate : float
        Bit errors corrected, as a fraction of the dictionary's ``maxCorrectionBits``, in
        [0, 1].

    Returns
    -------
    ids : (M,) int64, sorted
    corners : (M, 4, 2) float64
        OpenCV order (the marker's top-left first, clockwise on screen) [px].
    centres : (M, 2) float64
        The centre of each marker's patch [px].
    """
    g = _check_image_and_dictionary(grey, dictionary)
    known = None if known_ids is None else {int(i) for i in np.ravel(np.asarray(known_ids))}
    ex = np.zeros((0, 2)) if exclude is None else as_array(exclude, "exclude")
    if ex.size == 0:
        ex = np.zeros((0, 2))
    if ex.ndim != 2 or ex.shape[1] != 2:
        raise InvalidInputError(f"exclude: expected shape (E, 2), got {tuple(ex.shape)}")
    if not isinstance(threshold_windows, tuple | list) or not threshold_windows:
        raise InvalidInputError(
            f"threshold_windows: expected a non-empty tuple of int >= 3, got {threshold_windows!r}"
        )
    wins = [as_int(w, "threshold_windows", min=3) for w in threshold_windows]
    check_positive(min_perimeter_rate, "min_perimeter_rate")
    solidity = _check_rate(min_solidity, "min_solidity")
    max_border = as_int(max_border_errors, "max_border_errors", min=0)
    rate = _check_rate(correction_rate, "correction_rate")
    H, W = g.shape
    scale = W / 640.0
    min_len = min_perimeter_rate * max(H, W)
    found: dict[int, tuple[NDArray[np.float64], NDArray[np.float64], float]] = {}
    pts = ex  # the centres a blob must not hold: ArUco's and those found here so far
    for w in wins:
        block = max(3, 2 * round(w * scale / 2) + 1)
        binary = cv2.adaptiveThreshold(
            g, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV, block, threshold_constant
        )
        contours, _ = cv2.findContours(binary, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
        for cnt in contours:
            if len(cnt) < min_len or len(cnt) > 4 * max(H, W):
                continue
            area = cv2.contourArea(cnt, oriented=True)
            if area >= 0:  # a hole's outline (a light bit inside a dark blob)
                continue
            x, y, bw, bh = cv2.boundingRect(cnt)
            if min(bw, bh) < 6 or x < 2 or y < 2 or x + bw > W - 2 or y + bh > H - 2:
                continue
            hull_area = cv2.contourArea(cv2.convexHull(cnt))
            if hull_area <= 0 or -area < solidity * hull_area:
                continue
            inside = (
                (pts[:, 0] >= x) & (pts[:, 0] <= x + bw) & (pts[:, 1] >= y) & (pts[:, 1] <= y + bh)
            )
            if inside.any() and any(
                cv2.pointPolygonTest(cnt, (float(p[0]), float(p[1])), False) >= 0
                for p in pts[inside]
            ):
                continue
            r = _decode(g, cnt.reshape(-1, 2).astype(np.float64), dictionary, max_border, rate)
            if r is None or (known is not None and r[0] not in known):
                continue
            if r[0] not in found or -area > found[r[0]][2]:
                found[r[0]] = (r[1], r[2], -area)
                done = np.array([v[1] for v in found.values()]).reshape(-1, 2)
                pts = np.concatenate([ex, done])
    ids = np.array(sorted(found), dtype=np.int64)
    corners = np.array([found[i][0] for i in ids], dtype=np.float64).reshape(-1, 4, 2)
    centres = np.array([found[i][1] for i in ids], dtype=np.float64).reshape(-1, 2)
    return ids, corners, centres
