"""Geodesic distances on the garment mesh (paper Sec. IV-A).

The paper measures geodesic path lengths on a triangle mesh of the flat T-shirt with the fast
marching method of Kimmel & Sethian [11]; they drive the grasp-point estimate (Sec. V) and the
greedy choice of the next grasp point (Sec. III-B step 4). Two backends of potpourri3d are offered:

* ``method="fmm"`` — fast marching (:class:`potpourri3d.MeshFastMarchingDistanceSolver`), the
  paper's algorithm. Sensitive to jittered / obtuse flat triangulations; it rejects non-manifold
  meshes. It runs on the mesh glued to a mirrored copy of itself along its boundary, because
  potpourri3d's version relaxes boundary edges from one end only (see ``_close_boundary``).
* ``method="heat"`` (default) — the heat method (:class:`potpourri3d.MeshHeatMethodDistanceSolver`,
  intrinsic-Delaunay "robust" Laplacian). A deviation from the paper: it is faster per source, more
  forgiving of poor triangulations, and as accurate on meshes of a few hundred vertices or more
  (``benchmarks/bench_core.py`` compares both with the exact MMP algorithm). Its diffusion time is
  ``t_coef`` × (mean edge length)²; ``t_coef`` defaults to :data:`DEFAULT_T_COEF`.

Both are run, by default, on a copy of the mesh refined once by midpoint subdivision (every
triangle split into four; ``refine`` levels, :data:`DEFAULT_REFINE`) and read back at the original
vertices. This is an extension: the default T-shirt mesh is coarse, its panels joined at sharp
seams, and one refinement reduces the error of both backends for a few times the cost.
``docs/geodesics.md`` has the measured errors and times.

Both backends crash, return garbage or silently return fewer values than vertices on some
malformed meshes (disconnected parts give a finite constant, an unreferenced trailing vertex a
shorter array, a non-manifold edge a segfault in the exact oracle, an out-of-range source
undefined behaviour). :func:`check_mesh` is therefore run first and raises
:class:`~clothfold.errors.InvalidInputError` on each of those cases.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any, Literal

import numpy as np
import potpourri3d as pp3d
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ._validation import as_array, as_indices, as_int, check_bool, check_choice, check_positive
from .errors import InvalidInputError

__all__ = [
    "GeodesicMethod",
    "METHODS",
    "DEFAULT_T_COEF",
    "DEFAULT_REFINE",
    "check_mesh",
    "GeodesicSolver",
    "geodesic_distances",
    "mesh_geodesics",
    "geodesic_table",
    "clear_geodesic_cache",
]

GeodesicMethod = Literal["heat", "fmm"]
"""Name of a geodesic backend."""

METHODS: tuple[str, ...] = ("heat", "fmm")
"""The available geodesic backends."""

DEFAULT_T_COEF = 0.5
"""Default heat-method time coefficient (potpourri3d's own default is 1).

The value with the smallest error on the default T-shirt mesh refined once (``docs/geodesics.md``).
"""

DEFAULT_REFINE = 1
"""Default number of midpoint-subdivision levels the solvers work on (see the module docstring)."""

_DEGENERATE_REL_AREA = 1e-10


def check_mesh(
    vertices: ArrayLike, faces: ArrayLike, *, consistent_winding: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Validate a triangle mesh for geodesic computation.

    The checks are the preconditions of the geodesic backends: finite coordinates, face indices in
    range, no face repeating a vertex, no zero-area face, no duplicate face, every vertex
    referenced by a face, every edge shared by at most two faces (manifold edges; boundaries are
    allowed), the faces around each vertex forming a single fan (manifold vertices: no "bowtie"
    where two fans touch at one vertex, which fast marching refuses), and a single connected
    component.

    Parameters
    ----------
    vertices : (V, 3) array_like of float
        Vertex positions [m].
    faces : (F, 3) array_like of int
        Triangles as vertex indices into ``vertices``.
    consistent_winding : bool, optional
        Also require consistently oriented faces (no directed edge used twice). Fast marching
        needs it (its error grows on a mesh with flipped faces); the heat method does not.
        Default False.

    Returns
    -------
    vertices : (V, 3) ndarray of float64
        The converted, contiguous vertices.
    faces : (F, 3) ndarray of int64
        The converted, contiguous faces.

    Raises
    ------
    InvalidInputError
        Naming the argument and the first problem found.
    """
    consistent_winding = check_bool(consistent_winding, "consistent_winding")
    V = np.ascontiguousarray(as_array(vertices, "vertices", (None, 3), min_len=3))
    F = np.ascontiguousarray(as_array(faces, "faces", (None, 3), dtype=np.int64, min_len=1))
    n = V.shape[0]
    if F.min() < 0 or F.max() >= n:
        bad = int(F.min()) if F.min() < 0 else int(F.max())
        raise InvalidInputError(f"faces: expected vertex indices in [0, {n}), got {bad}")
    repeated = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2])
    if repeated.any():
        i = int(np.flatnonzero(repeated)[0])
        raise InvalidInputError(
            f"faces: expected three distinct vertices per face, face {i} is {F[i].tolist()}"
        )
    with np.errstate(over="ignore", invalid="ignore"):
        e1 = V[F[:, 1]] - V[F[:, 0]]
        e2 = V[F[:, 2]] - V[F[:, 0]]
        area2 = np.linalg.norm(np.cross(e1, e2), axis=1)
        scale = max(float(np.mean(np.sum(e1 * e1, axis=1))), np.finfo(float).tiny)
    if not (np.isfinite(scale) and np.all(np.isfinite(area2))):
        raise InvalidInputError(
            "vertices: coordinates too large (the face areas overflow), "
            f"max |coordinate| = {float(np.abs(V).max()):.3g}"
        )
    degenerate = area2 <= _DEGENERATE_REL_AREA * scale
    if degenerate.any():
        i = int(np.flatnonzero(degenerate)[0])
        raise InvalidInputError(
            f"faces: {int(degenerate.sum())} degenerate (zero-area) face(s), "
            f"first is face {i} = {F[i].tolist()}"
        )
    sorted_faces = np.sort(F, axis=1)
    if np.unique(sorted_faces, axis=0).shape[0] != F.shape[0]:
        raise InvalidInputError("faces: contains duplicate faces (same three vertices)")
    referenced = np.zeros(n, dtype=bool)
    referenced[F.ravel()] = True
    if not referenced.all():
        missing = np.flatnonzero(~referenced)
        raise InvalidInputError(
            f"vertices: {missing.size} vertex(es) not referenced by any face, "
            f"first is vertex {int(missing[0])}; remove them before computing geodesics"
        )
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    uniq, counts = np.unique(edges, axis=0, return_counts=True)
    if counts.max() > 2:
        i = int(np.argmax(counts))
        raise InvalidInputError(
            f"faces: non-manifold edge {uniq[i].tolist()} is shared by {int(counts[i])} faces "
            "(expected at most 2)"
        )
    fans = _fans_per_vertex(F, n)
    if fans.max() > 1:
        v = int(np.argmax(fans))
        raise InvalidInputError(
            f"faces: non-manifold vertex {v} (its faces form {int(fans[v])} separate fans that "
            "meet only at the vertex; expected one)"
        )
    if consistent_winding:
        directed = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
        if np.unique(directed, axis=0).shape[0] != directed.shape[0]:
            raise InvalidInputError(
                "faces: inconsistent winding (a directed edge is used by two faces); reorient "
                "the faces (e.g. trimesh.repair.fix_winding) or use method='heat'"
            )
    graph = coo_matrix((np.ones(len(uniq)), (uniq[:, 0], uniq[:, 1])), shape=(n, n))
    n_parts, _ = connected_components(graph, directed=False)
    if n_parts != 1:
        raise InvalidInputError(
            f"faces: expected one connected mesh, got {n_parts} disconnected parts"
        )
    return V, F


def _fans_per_vertex(F: NDArray[np.int64], n: int) -> NDArray[np.int64]:
    """(n,) number of fans (corner sets joined across shared edges) around each vertex.

    Expects manifold edges (each shared by at most two faces). A manifold vertex has one fan.
    """
    nf = F.shape[0]
    k = np.arange(3)
    # half-edge (f, k) runs from corner 3f + k to corner 3f + (k + 1) % 3
    start = (3 * np.arange(nf)[:, None] + k).ravel()
    end = (3 * np.arange(nf)[:, None] + (k + 1) % 3).ravel()
    a, b = F.ravel()[start], F.ravel()[end]
    key = np.minimum(a, b) * n + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    pair = np.flatnonzero(ks[1:] == ks[:-1])  # interior edges: two half-edges with one key
    h1, h2 = order[pair], order[pair + 1]
    same = a[h1] == a[h2]  # inconsistently wound neighbours run the same way
    # join the corners of the same vertex on either side of each interior edge
    u = np.concatenate([start[h1], end[h1]])
    w = np.concatenate([np.where(same, start[h2], end[h2]), np.where(same, end[h2], start[h2])])
    graph = coo_matrix((np.ones(u.size), (u, w)), shape=(3 * nf, 3 * nf))
    _, label = connected_components(graph, directed=False)
    corner_vertex = F.ravel()
    uniq = np.unique(corner_vertex.astype(np.int64) * (3 * nf) + label)
    return np.bincount(uniq // (3 * nf), minlength=n).astype(np.int64)


def _close_boundary(
    vertices: NDArray[np.float64], faces: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The mesh glued along its boundary to a mirrored copy of itself (for fast marching).

    potpourri3d's fast marching relaxes a boundary edge from one end only, so on a mesh with a
    boundary it misses straight paths along it (a unit edge of a single triangle came out as
    1 + √2). On the closed double cover every edge is relaxed from both ends; its geodesics
    between original vertices are those of the original surface (a path through the copy has a
    mirror image of the same length). Interior edges with both ends on the boundary are split at
    their midpoints first (the surface is unchanged), else they would be shared by four faces.
    The original vertices keep their indices.
    """
    V, F = vertices, faces
    n = V.shape[0]
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    uniq, counts = np.unique(edges, axis=0, return_counts=True)
    boundary = np.zeros(n, dtype=bool)
    boundary[uniq[counts == 1].ravel()] = True
    if not boundary.any():
        return V, F
    chords = uniq[(counts == 2) & boundary[uniq[:, 0]] & boundary[uniq[:, 1]]]
    new_vertices = [V]
    for a, b in chords:
        m = n + sum(len(x) for x in new_vertices[1:])
        new_vertices.append(0.5 * (V[a] + V[b])[None])
        parts = []
        hit = np.zeros(len(F), dtype=bool)
        for k in range(3):
            p, q, r = F[:, k], F[:, (k + 1) % 3], F[:, (k + 2) % 3]
            on = ((p == a) & (q == b)) | ((p == b) & (q == a))
            hit |= on
            mm = np.full(int(on.sum()), m)
            parts += [np.stack([p[on], mm, r[on]], 1), np.stack([mm, q[on], r[on]], 1)]
        F = np.concatenate([F[~hit], *parts])
    V = np.concatenate(new_vertices)
    n_all = V.shape[0]
    mirror = np.arange(n_all)
    inner = np.flatnonzero(~np.concatenate([boundary, np.zeros(n_all - n, dtype=bool)]))
    mirror[inner] = n_all + np.arange(inner.size)
    return np.concatenate([V, V[inner]]), np.concatenate([F, mirror[F][:, ::-1]])


def _subdivide(
    vertices: NDArray[np.float64], faces: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """One level of midpoint subdivision; the original vertices keep their indices."""
    n = vertices.shape[0]
    half = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges, inverse = np.unique(np.sort(half, axis=1), axis=0, return_inverse=True)
    mid = n + inverse.reshape(3, -1).T  # (F, 3): midpoints of edges 01, 12, 20
    a, b, c = faces.T
    ab, bc, ca = mid.T
    new_faces = np.concatenate(
        [
            np.stack([a, ab, ca], 1),
            np.stack([ab, b, bc], 1),
            np.stack([ca, bc, c], 1),
            np.stack([ab, bc, ca], 1),
        ]
    )
    new_vertices = np.concatenate([vertices, 0.5 * (vertices[edges[:, 0]] + vertices[edges[:, 1]])])
    return new_vertices, new_faces


class GeodesicSolver:
    """Geodesic distance fields on one mesh, factorised once, queried many times.

    Parameters
    ----------
    vertices : (V, 3) array_like of float
        Vertex positions [m].
    faces : (F, 3) array_like of int
        Triangles; validated with :func:`check_mesh` (``"fmm"`` also requires consistent
        winding).
    method : {"heat", "fmm"}, optional
        Backend: heat method (default) or fast marching (the paper's [11]).
    t_coef : float, optional
        Heat-method diffusion time coefficient (ignored by ``"fmm"``); default
        :data:`DEFAULT_T_COEF`.
    refine : int, optional
        Solve on a copy of the mesh subdivided this many times (each level splits every triangle
        into four at its edge midpoints, 0–3); distances are returned at the original vertices
        only. Default :data:`DEFAULT_REFINE`.

    Examples
    --------
    >>> import trimesh
    >>> m = trimesh.creation.icosphere(2)
    >>> solver = GeodesicSolver(m.vertices, m.faces, method="fmm")
    >>> solver.distances([0, 5]).shape
    (2, 162)
    """

    def __init__(
        self,
        vertices: ArrayLike,
        faces: ArrayLike,
        method: GeodesicMethod = "heat",
        *,
        t_coef: float = DEFAULT_T_COEF,
        refine: int = DEFAULT_REFINE,
    ) -> None:
        check_choice(method, "method", METHODS)
        self.t_coef = check_positive(t_coef, "t_coef")
        self.refine = as_int(refine, "refine", min=0, max=3)
        self.vertices, self.faces = check_mesh(
            vertices, faces, consistent_winding=(method == "fmm")
        )
        self.method: str = method
        V, F = self.vertices, self.faces
        for _ in range(self.refine):
            V, F = _subdivide(V, F)
        if method == "heat":
            self._solver: Any = pp3d.MeshHeatMethodDistanceSolver(
                V, F, t_coef=self.t_coef, use_robust=True
            )
        else:
            V, F = _close_boundary(V, F)
            self._solver = pp3d.MeshFastMarchingDistanceSolver(V, F)
        self._n_solver_vertices = V.shape[0]

    @property
    def n_vertices(self) -> int:
        """Number of mesh vertices ``V``."""
        return int(self.vertices.shape[0])

    def distances(self, sources: ArrayLike) -> NDArray[np.float64]:
        """Geodesic distance from each source vertex to every vertex.

        Parameters
        ----------
        sources : (S,) array_like of int
            Source vertex indices in ``[0, V)``; at least one.

        Returns
        -------
        (S, V) ndarray of float64
            ``out[s, v]`` = geodesic distance [m] from ``sources[s]`` to vertex ``v``.

        Raises
        ------
        InvalidInputError
            If a source is out of range, or the backend returns a malformed field.
        """
        src = as_array(sources, "sources", dtype=np.int64)
        src = as_indices(np.atleast_1d(src), "sources", self.n_vertices, min_len=1)
        out = np.zeros((src.size, self.n_vertices), dtype=np.float64)
        for row, s in enumerate(src):
            if self.method == "heat":
                d = self._solver.compute_distance(int(s))
            else:
                d = self._solver.compute_distance([[(int(s), [])]])
            d = np.asarray(d, dtype=np.float64)
            if d.shape != (self._n_solver_vertices,):
                raise InvalidInputError(
                    f"geodesic backend {self.method!r} returned shape {d.shape}, "
                    f"expected ({self._n_solver_vertices},): the mesh is malformed"
                )
            d = d[: self.n_vertices]
            if not np.all(np.isfinite(d)):
                raise InvalidInputError(
                    f"geodesic backend {self.method!r} returned non-finite distances "
                    f"from source {int(s)}: the mesh is malformed"
                )
            out[row] = d
        # The heat method can return tiny negative values next to the source.
        np.maximum(out, 0.0, out=out)
        out[np.arange(src.size), src] = 0.0
        return out


def geodesic_distances(
    vertices: ArrayLike,
    faces: ArrayLike,
    sources: ArrayLike,
    method: GeodesicMethod = "heat",
    *,
    t_coef: float = DEFAULT_T_COEF,
    refine: int = DEFAULT_REFINE,
) -> NDArray[np.float64]:
    """Geodesic distances from source vertices to all vertices (paper Sec. IV-A, [11]).

    One-off convenience around :class:`GeodesicSolver`; build the solver once yourself to
    answer many queries on the same mesh.

    Parameters
    ----------
    vertices : (V, 3) array_like of float
        Vertex positions [m].
    faces : (F, 3) array_like of int
        Triangles; validated with :func:`check_mesh`.
    sources : (S,) array_like of int
        Source vertex indices.
    method : {"heat", "fmm"}, optional
        Backend; see the module docstring.
    t_coef : float, optional
        Heat-method time coefficient.
    refine : int, optional
        Midpoint-subdivision levels to solve on (see :class:`GeodesicSolver`).

    Returns
    -------
    (S, V) ndarray of float64
        Geodesic distances [m].

    Examples
    --------
    >>> import trimesh
    >>> m = trimesh.creation.icosphere(3)
    >>> d = geodesic_distances(m.vertices, m.faces, [0])
    >>> round(float(d.max()), 1)  # the antipode of a unit sphere is π away
    3.1
    """
    return GeodesicSolver(vertices, faces, method, t_coef=t_coef, refine=refine).distances(sources)


_CACHE: OrderedDict[tuple[Any, ...], tuple[Any, NDArray[np.float64]]] = OrderedDict()
_CACHE_SIZE = 8


def mesh_geodesics(
    mesh: Any,
    method: GeodesicMethod = "heat",
    *,
    t_coef: float = DEFAULT_T_COEF,
    refine: int = DEFAULT_REFINE,
    symmetric: bool = True,
) -> NDArray[np.float64]:
    """The full (V, V) geodesic distance table of a mesh, computed once and cached.

    The folding procedure needs distances from arbitrary vertices (the held vertex, the shoulders,
    every marker vertex), so the whole table is computed (``8 V²`` bytes). The result is cached by
    the identity of ``mesh`` (the last 8 meshes are kept, and kept alive); it is read-only. The
    cache assumes the mesh is not modified in place (:class:`~clothfold.garment.TshirtMesh` is
    frozen; call :func:`clear_geodesic_cache` after editing a mutable mesh such as a
    ``trimesh.Trimesh``).

    Parameters
    ----------
    mesh : object with ``vertices`` (V, 3) and ``faces`` (F, 3)
        Typically a :class:`clothfold.garment.TshirtMesh` (any such object works).
    method : {"heat", "fmm"}, optional
        Backend.
    t_coef : float, optional
        Heat-method time coefficient.
    refine : int, optional
        Midpoint-subdivision levels to solve on (see :class:`GeodesicSolver`).
    symmetric : bool, optional
        Return ``(D + D.T) / 2``. Geodesic distance is symmetric, its numerical approximations are
        not quite; averaging the two directions is an extension (not in the paper) that reduces
        the error slightly. Default True.

    Returns
    -------
    (V, V) ndarray of float64, read-only
        ``D[u, v]`` = geodesic distance [m] between vertices ``u`` and ``v``; zero diagonal.
    """
    if not (hasattr(mesh, "vertices") and hasattr(mesh, "faces")):
        raise InvalidInputError(
            f"mesh: expected an object with 'vertices' and 'faces', got {type(mesh).__name__}"
        )
    check_choice(method, "method", METHODS)
    t_coef = check_positive(t_coef, "t_coef")
    refine = as_int(refine, "refine", min=0, max=3)
    symmetric = check_bool(symmetric, "symmetric")
    key = (id(mesh), method, t_coef, refine, symmetric)
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is mesh:
        _CACHE.move_to_end(key)
        return hit[1]
    solver = GeodesicSolver(mesh.vertices, mesh.faces, method, t_coef=t_coef, refine=refine)
    table = solver.distances(np.arange(solver.n_vertices))
    if symmetric:
        table = 0.5 * (table + table.T)
    table.setflags(write=False)
    _CACHE[key] = (mesh, table)  # keeping the mesh alive keeps id(mesh) unique
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return table


def geodesic_table(geodesics_or_mesh: Any, name: str = "geodesics") -> NDArray[np.float64]:
    """A full (V, V) geodesic table, given one or a mesh.

    Parameters
    ----------
    geodesics_or_mesh : (V, V) array_like of float, or a mesh
        A square table of geodesic distances [m] (checked: finite, >= 0), or an object with
        ``vertices`` and ``faces``, whose cached :func:`mesh_geodesics` table (heat method) is
        returned.
    name : str, optional
        Argument name for error messages.

    Returns
    -------
    (V, V) ndarray of float64
    """
    if hasattr(geodesics_or_mesh, "vertices") and hasattr(geodesics_or_mesh, "faces"):
        return mesh_geodesics(geodesics_or_mesh)
    table = as_array(geodesics_or_mesh, name, (None, None), min_len=1)
    if table.shape[0] != table.shape[1]:
        raise InvalidInputError(
            f"{name}: expected a square (V, V) geodesic table or a mesh, got shape {table.shape}"
        )
    if table.min() < 0:
        raise InvalidInputError(f"{name}: expected distances >= 0, got {float(table.min())}")
    return table


def clear_geodesic_cache() -> None:
    """Forget every table cached by :func:`mesh_geodesics`."""
    _CACHE.clear()
