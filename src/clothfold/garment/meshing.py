"""Triangulating the flat panels and measuring triangle quality (paper Sec. IV-A; an extension).

The paper meshes photographs of its shirt; clothfold triangulates each panel outline with its
boundary points fixed (so the seam points are shared by the front and back panels): a DistMesh
relaxation (Persson & Strang 2004) of a hexagonal lattice of interior points over scipy's Delaunay
triangulation. MuJoCo's flex turns sliver triangles into NaNs, so every mesh handed to the
simulator passes :func:`check_triangle_quality`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import Delaunay, cKDTree

from clothfold._validation import as_array, as_points, check_positive
from clothfold.errors import ClothfoldError, InvalidInputError

__all__ = [
    "DEFAULT_EDGE_LENGTH",
    "MIN_EDGE_LENGTH",
    "MAX_EDGE_LENGTH",
    "MIN_TRIANGLE_QUALITY",
    "triangle_quality",
    "check_triangle_quality",
    "sample_line",
    "sample_curve",
    "mesh_panel",
    "check_panel",
]

DEFAULT_EDGE_LENGTH = 0.043
"""Target triangle edge length of the default mesh [m]: a resolution the simulator affords
(vertex counts and simulation speeds in ``docs/garment.md``)."""

MIN_EDGE_LENGTH = 0.01
"""Smallest accepted ``edge_length`` [m]."""

MAX_EDGE_LENGTH = 0.08
"""Largest accepted ``edge_length`` [m]."""

MIN_TRIANGLE_QUALITY = 0.1
"""Smallest accepted triangle quality ``4√3·A / Σl²`` (1 for an equilateral triangle); MuJoCo's
flex turns slivers below it into NaNs."""


def triangle_quality(vertices: ArrayLike, faces: ArrayLike) -> NDArray[np.float64]:
    """Triangle quality ``4√3·A / (l1² + l2² + l3²)`` of every face.

    Parameters
    ----------
    vertices : (V, 3) or (V, 2) array_like of float
        Vertex positions.
    faces : (F, 3) array_like of int
        Vertex indices.

    Returns
    -------
    (F,) float64
        1 for an equilateral triangle, 0 for a degenerate one (also for coincident corners).

    Raises
    ------
    InvalidInputError
        On a wrong shape, NaN or infinite positions, no faces, or out-of-range indices.
    """
    v = as_array(vertices, "vertices")
    if v.ndim != 2 or v.shape[1] not in (2, 3):
        raise InvalidInputError(f"vertices: expected shape (N, 3) or (N, 2), got {v.shape}")
    v = as_points(v, "vertices", dim=v.shape[1])
    f = as_array(faces, "faces", (None, 3), dtype=np.int64, min_len=1)
    if f.min() < 0 or f.max() >= v.shape[0]:
        raise InvalidInputError(
            f"faces: expected indices in [0, {v.shape[0]}), got range "
            f"[{int(f.min())}, {int(f.max())}]"
        )
    if v.shape[1] == 2:
        v = np.column_stack([v, np.zeros(v.shape[0])])
    p = v[f]
    e = p[:, [1, 2, 0]] - p
    area2 = np.linalg.norm(np.cross(e[:, 0], -e[:, 2]), axis=1)  # 2A
    return 2.0 * math.sqrt(3.0) * area2 / np.maximum(np.sum(e * e, axis=(1, 2)), 1e-300)


def check_triangle_quality(
    vertices: ArrayLike,
    faces: ArrayLike,
    *,
    min_quality: float = MIN_TRIANGLE_QUALITY,
    name: str = "mesh",
) -> None:
    """Reject a mesh with sliver triangles (quality below ``min_quality``).

    MuJoCo compiles a flex with slivers but its state is NaN from the first step, so the
    simulator's scene calls this before compiling.

    Parameters
    ----------
    vertices : (V, 3) or (V, 2) array_like of float
        Vertex positions.
    faces : (F, 3) array_like of int
        Vertex indices.
    min_quality : float, optional
        Smallest accepted :func:`triangle_quality` (default :data:`MIN_TRIANGLE_QUALITY`).
    name : str, optional
        What the error message calls the mesh.

    Raises
    ------
    InvalidInputError
        If a triangle is worse than ``min_quality`` (naming how many and the worst), or on the
        input errors of :func:`triangle_quality`.
    """
    threshold = check_positive(min_quality, "min_quality")
    quality = triangle_quality(vertices, faces)
    bad = np.flatnonzero(quality < threshold)
    if bad.size:
        raise InvalidInputError(
            f"{name}: expected triangles of quality >= {threshold:g}, got {bad.size} sliver(s) "
            f"(worst {quality.min():.3g} at face {int(bad[np.argmin(quality[bad])])})"
        )


class _Polygon:
    """A simple polygon (M, 2), closed implicitly, with precomputed segment data and a KD-tree."""

    __slots__ = ("a", "ab", "ab2", "b", "tree")

    def __init__(self, poly: NDArray[np.float64]) -> None:
        self.a = poly
        self.b = np.roll(poly, -1, axis=0)
        self.ab = self.b - self.a
        self.ab2 = np.maximum(np.einsum("ij,ij->i", self.ab, self.ab), 1e-300)
        self.tree = cKDTree(poly)

    def inside(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Even-odd point-in-polygon test, exact."""
        a, b = self.a, self.b
        dy = np.where(b[:, 1] == a[:, 1], 1.0, b[:, 1] - a[:, 1])
        slope = (b[:, 0] - a[:, 0]) / dy
        out = np.empty(points.shape[0], dtype=bool)
        for s in range(0, points.shape[0], 2048):
            p = points[s : s + 2048]
            py = p[:, 1:2]
            crosses = (a[None, :, 1] > py) != (b[None, :, 1] > py)
            xint = a[None, :, 0] + (py - a[None, :, 1]) * slope[None]
            out[s : s + 2048] = (np.count_nonzero(crosses & (p[:, 0:1] < xint), axis=1) % 2) == 1
        return out

    def distance(
        self, points: NDArray[np.float64], k: int = 8, *, with_vertex_distance: bool = False
    ) -> Any:
        """Distance to the boundary and the closest boundary point.

        Exact for points whose nearest segment has an end among their ``k`` nearest polygon
        vertices (always the case near the boundary, which is where it is used). With
        ``with_vertex_distance`` also the distance to the nearest polygon vertex.
        """
        m = self.a.shape[0]
        k = min(k, m)
        vd, nn = self.tree.query(points, k=k)
        nn = np.asarray(nn).reshape(points.shape[0], k)
        vd = np.asarray(vd).reshape(points.shape[0], k)[:, 0]
        seg = np.concatenate([nn, (nn - 1) % m], axis=1)  # segments starting / ending at nn
        a, ab = self.a[seg], self.ab[seg]
        t = np.clip(np.einsum("nkj,nkj->nk", points[:, None, :] - a, ab) / self.ab2[seg], 0, 1)
        c = a + t[..., None] * ab
        d2 = np.sum((points[:, None, :] - c) ** 2, axis=2)
        j = np.argmin(d2, axis=1)
        rows = np.arange(points.shape[0])
        if with_vertex_distance:
            return np.sqrt(d2[rows, j]), c[rows, j], vd
        return np.sqrt(d2[rows, j]), c[rows, j]


def sample_line(a: ArrayLike, b: ArrayLike, h: float) -> NDArray[np.float64]:
    """Points strictly between ``a`` and ``b`` (2,), evenly spaced, spacing close to ``h`` [m].

    Returns an (n - 1, 2) array with ``n = max(1, round(|b - a| / h))``.
    """
    p, q = as_array(a, "a", (2,)), as_array(b, "b", (2,))
    check_positive(h, "h")
    n = max(1, round(float(np.linalg.norm(q - p)) / h))
    t = np.arange(1, n) / n
    return p[None] + t[:, None] * (q - p)[None]


def sample_curve(curve: ArrayLike, h: float) -> NDArray[np.float64]:
    """Points strictly between the ends of a dense (M, 2) polyline, evenly spaced by arc length.

    The spacing is close to ``h`` [m]; returns an (n - 1, 2) array, ``n`` as in
    :func:`sample_line` with the polyline's length.
    """
    c = as_points(curve, "curve", dim=2, min_len=2)
    check_positive(h, "h")
    seg = np.linalg.norm(np.diff(c, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(1, round(float(s[-1]) / h))
    t = s[-1] * np.arange(1, n) / n
    return np.column_stack([np.interp(t, s, c[:, 0]), np.interp(t, s, c[:, 1])])


def _hex_lattice(lo: NDArray[np.float64], hi: NDArray[np.float64], h: float) -> NDArray[np.float64]:
    dz = h * math.sqrt(3.0) / 2.0
    zs = np.arange(lo[1], hi[1] + dz, dz)
    xs = np.arange(lo[0], hi[0] + h, h)
    X, Z = np.meshgrid(xs, zs)
    X = X + 0.5 * h * (np.arange(zs.size)[:, None] % 2)
    return np.column_stack([X.ravel(), Z.ravel()])


def _delaunay_inside(
    pts: NDArray[np.float64], poly: _Polygon, n_fixed: int | None = None
) -> NDArray[np.int64]:
    """Delaunay triangles whose centroid lies inside the polygon, counter-clockwise.

    Flat triangles (collinear boundary points, quality below 1e-3) are dropped. With ``n_fixed``
    (the first ``n_fixed`` points are the polygon's vertices) only triangles touching the boundary
    are tested, which is what the relaxation steps need; the final triangulation tests all.
    """
    tri = Delaunay(pts).simplices.astype(np.int64)
    keep = triangle_quality(pts, tri) > 1e-3
    test = keep if n_fixed is None else keep & (tri.min(axis=1) < n_fixed)
    keep[test] = poly.inside(pts[tri[test]].mean(axis=1))
    tri = tri[keep]
    p = pts[tri]
    cross = (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 1, 1] - p[:, 0, 1]) * (
        p[:, 2, 0] - p[:, 0, 0]
    )
    tri[cross < 0] = tri[cross < 0][:, [0, 2, 1]]
    return tri


def mesh_panel(
    boundary: ArrayLike, h: float, n_iter: int = 60
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Triangulate a polygon with fixed boundary points and near-equilateral interior triangles.

    DistMesh (Persson & Strang 2004) with the boundary points fixed: a hexagonal lattice of
    interior points relaxed by repulsive edge springs, re-triangulated with Delaunay each step.

    Parameters
    ----------
    boundary : (B, 2) array_like of float
        The polygon's points, counter-clockwise, closed implicitly; all become mesh vertices [m].
    h : float
        Target edge length [m].
    n_iter : int, optional
        Relaxation steps.

    Returns
    -------
    interior : (N, 2) float64
        The interior points [m].
    triangles : (F, 3) int64
        Counter-clockwise triangles over ``vstack([boundary, interior])``.
    """
    bd = as_points(boundary, "boundary", dim=2, min_len=3)
    check_positive(h, "h")
    if isinstance(n_iter, bool) or not isinstance(n_iter, int) or n_iter < 0:
        raise InvalidInputError(f"n_iter: expected an integer >= 0, got {n_iter!r}")
    nb = bd.shape[0]
    poly = _Polygon(bd)
    half_seg = 0.5 * math.sqrt(float(poly.ab2.max()))
    cand = _hex_lattice(bd.min(axis=0), bd.max(axis=0), h)
    keep = poly.inside(cand)
    keep[keep] = poly.distance(cand[keep])[0] > 0.5 * h
    inner = cand[keep]
    clearance, max_step = 0.3 * h, 0.25 * h
    for _ in range(n_iter):
        pts = np.vstack([bd, inner])
        tri = _delaunay_inside(pts, poly, nb)
        n = pts.shape[0]
        e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
        key = np.unique(e[:, 0] * n + e[:, 1])
        e0, e1 = key // n, key % n
        vec = pts[e0] - pts[e1]
        length = np.sqrt(np.sum(vec * vec, axis=1))
        l0 = 1.2 * math.sqrt(float(np.mean(length * length)))
        fv = (np.maximum(l0 - length, 0.0) / length)[:, None] * vec
        ftot = np.column_stack(
            [
                np.bincount(e0, fv[:, 0], n) - np.bincount(e1, fv[:, 0], n),
                np.bincount(e0, fv[:, 1], n) - np.bincount(e1, fv[:, 1], n),
            ]
        )
        step = 0.2 * ftot[nb:]
        norm = np.sqrt(np.sum(step * step, axis=1, keepdims=True))
        step *= np.minimum(1.0, max_step / np.maximum(norm, 1e-300))
        moved = inner + step
        # Points that left the polygon go back; points too close to the bd are pushed in.
        # A point that moved at most max_step from inside and is farther than that from the
        # bd (lower bound: nearest bd vertex minus half the longest segment) is inside.
        dist, closest, vdist = poly.distance(moved, with_vertex_distance=True)
        unsure = vdist - half_seg <= max_step
        out = np.zeros(moved.shape[0], dtype=bool)
        out[unsure] = ~poly.inside(moved[unsure])
        if np.any(out):
            moved[out] = inner[out]
            dist[out], closest[out] = poly.distance(moved[out])
        near = dist < clearance
        if np.any(near):
            dirn = moved[near] - closest[near]
            dn = np.maximum(np.linalg.norm(dirn, axis=1, keepdims=True), 1e-300)
            moved[near] = closest[near] + dirn / dn * clearance
        inner = moved
    pts = np.vstack([bd, inner])
    return inner, _delaunay_inside(pts, poly)


def check_panel(tri: ArrayLike, nb: int, poly: ArrayLike, pts: ArrayLike, side: int) -> None:
    """Check a panel triangulation from :func:`mesh_panel`.

    Parameters
    ----------
    tri : (F, 3) array_like of int
        Triangles over ``pts``.
    nb : int
        Number of boundary points: ``pts[:nb]`` is the outline, in order.
    poly : (nb, 2) array_like of float
        The outline [m].
    pts : (N, 2) array_like of float
        Boundary then interior points [m].
    side : {0, 1}
        Front (0) or back (1) panel, for the message.

    Raises
    ------
    ClothfoldError
        Unless every boundary edge is present once, no edge has more than two triangles, the
        triangles cover the outline's area exactly once and none is worse than
        :data:`MIN_TRIANGLE_QUALITY` (an internal error: meshing failed).
    """
    pt = as_points(pts, "pts", dim=2, min_len=3)
    tr = as_array(tri, "tri", (None, 3), dtype=np.int64, min_len=1)
    pl = as_points(poly, "poly", dim=2, min_len=3)
    e = np.sort(np.concatenate([tr[:, [0, 1]], tr[:, [1, 2]], tr[:, [2, 0]]]), axis=1)
    uniq, counts = np.unique(e, axis=0, return_counts=True)
    loop_e = np.sort(np.column_stack([np.arange(nb), (np.arange(nb) + 1) % nb]), axis=1)
    single = {tuple(x) for x in uniq[counts == 1].tolist()}
    ok = single == {tuple(x) for x in loop_e.tolist()} and counts.max() <= 2
    x, z = pl[:, 0], pl[:, 1]
    poly_area = 0.5 * abs(float(np.dot(x, np.roll(z, -1)) - np.dot(z, np.roll(x, -1))))
    p = pt[tr]
    area = 0.5 * np.abs(
        (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
        - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])
    )
    ok = ok and abs(float(area.sum()) - poly_area) < 1e-9 * max(poly_area, 1.0)
    q = triangle_quality(pt, tr)
    if not ok or q.min() < MIN_TRIANGLE_QUALITY:
        raise ClothfoldError(
            f"meshing the {'front' if side == 0 else 'back'} panel failed (min quality "
            f"{q.min():.3f}); try another edge_length"
        )
