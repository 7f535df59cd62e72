"""Cut the point cloud at the two fold lines nearest to the grasp point (paper Sec. VI-A).

Given the desired grasp point ``p_g``, the cloud ``P = {p_i}`` and 3D fold lines
``l_j = a_j + t b_j``, the perpendicular from a point ``p`` to ``l_j`` is::

    r_j(p) = a_j - p + ((p - a_j)ᵀ b_j / b_jᵀ b_j) b_j

``l_k`` is the line with the shortest perpendicular from ``p_g``; ``l_m`` the line with the
shortest perpendicular among those with ``r_k(p_g)ᵀ r_m(p_g) < 0`` (opposite side), if any. A
point ``p_i`` belongs to the grasped cloth part when ``r_k(p_i)ᵀ r_k(p_g) >= 0`` and (if ``l_m``
exists) ``r_m(p_i)ᵀ r_m(p_g) >= 0`` and it lies within the search radius of ``p_g``. Each test
cuts the cloud along the plane through the line whose normal points towards ``p_g`` (Fig. 3(c)).

Points, grasp points and the line rows ``a_j``, ``b_j`` are metres within ``±MAX_COORDINATE``
(:data:`clothfold._validation.MAX_COORDINATE`, 1e6 m); larger values are refused.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import MAX_COORDINATE, as_array, as_points, as_vector, check_positive
from clothfold.errors import InvalidInputError

__all__ = ["CutLines", "as_lines3d", "perpendiculars", "select_cut_lines", "segment_by_fold_lines"]


def as_lines3d(lines3d: Any, name: str = "lines3d") -> NDArray[np.float64]:
    """Convert fold lines to an (L, 2, 3) array of ``(a_j, b_j)`` rows.

    Parameters
    ----------
    lines3d : (L, 2, 3) array_like of float, or sequence of objects with ``.a`` and ``.b``
        Point ``a_j`` on each line and its direction ``b_j`` (any non-zero length) [m], all
        coordinates within ``±MAX_COORDINATE``.
    name : str
        Argument name for error messages.

    Returns
    -------
    (L, 2, 3) ndarray of float64
    """
    if isinstance(lines3d, Sequence) and len(lines3d) and hasattr(lines3d[0], "a"):
        rows = []
        for j, line in enumerate(lines3d):
            if not (hasattr(line, "a") and hasattr(line, "b")):
                raise InvalidInputError(
                    f"{name}[{j}]: expected an object with .a and .b, got {type(line).__name__}"
                )
            a = as_vector(line.a, f"{name}[{j}].a", max_abs=MAX_COORDINATE)
            b = as_vector(line.b, f"{name}[{j}].b", max_abs=MAX_COORDINATE)
            rows.append([a, b])
        arr = np.asarray(rows, dtype=np.float64)
    else:
        arr = as_array(lines3d, name, max_abs=MAX_COORDINATE)
        if arr.size == 0:
            return np.zeros((0, 2, 3))
        if arr.ndim != 3 or arr.shape[1:] != (2, 3):
            raise InvalidInputError(f"{name}: expected shape (L, 2, 3), got {tuple(arr.shape)}")
    bb = np.einsum("ij,ij->i", arr[:, 1], arr[:, 1])
    if np.any(bb <= 1e-24):
        j = int(np.flatnonzero(bb <= 1e-24)[0])
        raise InvalidInputError(f"{name}[{j}]: direction b must be non-zero, got {arr[j, 1]}")
    return arr


def perpendiculars(points: ArrayLike, lines3d: Any) -> NDArray[np.float64]:
    """The perpendiculars ``r_j(p_i)`` from points to lines (Sec. VI-A).

    Parameters
    ----------
    points : (N, 3) array_like of float
        Points [m], within ``±MAX_COORDINATE``.
    lines3d : (L, 2, 3) array_like or sequence of lines
        As :func:`as_lines3d`.

    Returns
    -------
    (N, L, 3) ndarray of float64
        ``r_j(p_i) = a_j - p_i + ((p_i - a_j)·b_j / b_j·b_j) b_j`` [m].
    """
    P = as_points(points, "points", min_len=0, max_abs=MAX_COORDINATE)
    L = as_lines3d(lines3d)
    a, b = L[:, 0], L[:, 1]
    d = P[:, None, :] - a[None]  # (N, L, 3)
    s = np.einsum("nlk,lk->nl", d, b) / np.einsum("lk,lk->l", b, b)
    return -d + s[..., None] * b[None]


class CutLines(NamedTuple):
    """The lines chosen by :func:`select_cut_lines`."""

    k: int
    """Index of the line nearest to the grasp point (-1 when there are no lines)."""
    m: int
    """Index of the nearest line on the opposite side (-1 when there is none)."""


def select_cut_lines(grasp_point: ArrayLike, lines3d: Any) -> CutLines:
    """Pick ``l_k`` and ``l_m`` for a grasp point (Sec. VI-A).

    Parameters
    ----------
    grasp_point : (3,) array_like of float
        ``p_g`` [m], within ``±MAX_COORDINATE``.
    lines3d : (L, 2, 3) array_like or sequence of lines
        As :func:`as_lines3d`.

    Returns
    -------
    CutLines
        ``k`` minimises ``|r_k(p_g)|``; ``m`` minimises ``|r_m(p_g)|`` subject to
        ``r_k(p_g)·r_m(p_g) < 0``.
    """
    pg = as_vector(grasp_point, "grasp_point", max_abs=MAX_COORDINATE)
    L = as_lines3d(lines3d)
    if len(L) == 0:
        return CutLines(-1, -1)
    r = perpendiculars(pg[None], L)[0]  # (L, 3)
    dist = np.linalg.norm(r, axis=1)
    k = int(np.argmin(dist))
    opposite = r @ r[k] < 0
    if not opposite.any():
        return CutLines(k, -1)
    m = int(np.flatnonzero(opposite)[np.argmin(dist[opposite])])
    return CutLines(k, m)


def segment_by_fold_lines(
    points: ArrayLike,
    grasp_point: ArrayLike,
    lines3d: Any,
    *,
    radius: float | None = 0.15,
) -> NDArray[np.bool_]:
    """The cloud points on the grasped cloth part, cut at the two nearest fold lines (Sec. VI-A).

    Parameters
    ----------
    points : (N, 3) array_like of float
        Point cloud ``P`` [m], same frame as the lines, within ``±MAX_COORDINATE``.
    grasp_point : (3,) array_like of float
        Desired grasp point ``p_g`` [m], within ``±MAX_COORDINATE``.
    lines3d : (L, 2, 3) array_like of ``(a_j, b_j)`` rows, or sequence of objects with ``.a``/``.b``
        The 3D fold lines (e.g. :class:`clothfold.perception.FoldLine3D`); may be empty.
    radius : float or None
        Search radius around ``p_g`` [m] (the paper limits the search to feasible grasp poses);
        ``None`` keeps points at any distance (so does any radius beyond the coordinates' reach).

    Returns
    -------
    (N,) ndarray of bool
        ``True`` for the points of the cloth part where ``p_g`` lies. Without lines: every point
        within the radius.

    Notes
    -----
    As the paper says, the rule can fail when a neighbouring part wraps around the grasped part
    (fold angle below 90°: the cut plane does not separate them).
    """
    P = as_points(points, "points", min_len=0, max_abs=MAX_COORDINATE)
    pg = as_vector(grasp_point, "grasp_point", max_abs=MAX_COORDINATE)
    L = as_lines3d(lines3d)
    keep = np.ones(len(P), dtype=bool)
    if radius is not None:
        # Points are within ±MAX_COORDINATE: a larger radius keeps them all, and capping it
        # keeps its square finite.
        r2 = min(check_positive(radius, "radius"), 1e3 * MAX_COORDINATE) ** 2
        diff = P - pg
        keep &= np.einsum("ij,ij->i", diff, diff) <= r2
    k, m = select_cut_lines(pg, L)
    for j in (k, m):
        if j < 0:
            continue
        a, b = L[j]
        rg = perpendiculars(pg[None], L[j : j + 1])[0, 0]
        # r_j(p_i)·r_j(p_g) = (a - p_i)·rg + s_i (b·rg), and b·rg = 0 up to rounding; the
        # full expression is kept to follow the paper exactly.
        d = a - P
        s = -(d @ b) / (b @ b)
        keep &= d @ rg + s * (b @ rg) >= 0
    return keep
