"""A smooth render surface for the mesh: Loop subdivision as fixed linear weights.

The physics mesh is coarse (a few centimetres per edge); rendered as flat triangles, a printed
marker (Sec. IV-A, Fig. 2) kinks along the triangle edges wherever the cloth bends, which real
fabric does not do. Loop subdivision (Loop 1987; the rules of
:func:`trimesh.remesh.subdivide_loop`, boundary rules included) is linear in the vertex
positions, so every vertex of the subdivided surface is a fixed convex combination of the mesh
vertices: ``positions = weights @ vertices`` follows the deforming mesh at the cost of one sparse
product, and a renderer can apply the same weights natively (the simulator binds them as a MuJoCo
skin, ``clothfold.sim``). Texture coordinates are subdivided by the same rules on the UV mesh, so
wherever the texture is an affine image of the rest shape (the flat panels) the printed squares
stay undistorted squares; a vertex on a texture seam is one render vertex per side (same
weights, different UV).

An extension of the paper (its cameras saw a real shirt); used only for rendering.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from clothfold._validation import as_array
from clothfold.errors import InvalidInputError

__all__ = ["MAX_SUBDIVISION_LEVELS", "SubdivisionSurface", "loop_subdivision"]

MAX_SUBDIVISION_LEVELS = 4
"""Most levels :func:`loop_subdivision` accepts (each multiplies the face count by 4)."""


@dataclass(frozen=True, slots=True, eq=False)
class SubdivisionSurface:
    """A subdivided render surface whose vertices are fixed combinations of mesh vertices.

    Render vertices are the distinct (position, texture coordinate) pairs of the subdivided
    faces' corners.
    """

    weights: sp.csr_array
    """(N, V) non-negative weights, rows summing to 1: render vertex ``i`` is
    ``weights[i] @ mesh_vertices``."""
    faces: NDArray[np.int64]
    """(G, 3) render-vertex indices, oriented as the mesh faces they subdivide."""
    uv: NDArray[np.float64]
    """(N, 2) texture coordinate of each render vertex."""
    parent_face: NDArray[np.int64]
    """(G,) the mesh face each render face lies in."""
    face_uv: NDArray[np.float64]
    """(F, 3, 2) texture coordinates of the mesh faces' corners."""
    levels: int
    """Subdivision levels applied."""

    @property
    def n_mesh_vertices(self) -> int:
        """Number of mesh vertices the weights combine (``V``)."""
        return int(self.weights.shape[1])

    def _locate_uv(
        self, uv: NDArray[np.float64], k: int = 24
    ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Render-vertex triples (K, 3) and barycentric weights of texture points ``uv``."""
        tri_uv = self.uv[self.faces]  # (G, 3, 2)
        k = min(k, len(self.faces))
        _, near = cKDTree(tri_uv.mean(axis=1)).query(uv, k=k)
        near = np.asarray(near).reshape(len(uv), k)
        a, b, c = (tri_uv[near, i] for i in range(3))  # (K, k, 2)
        v0, v1, w = b - a, c - a, uv[:, None, :] - a
        den = v0[..., 0] * v1[..., 1] - v0[..., 1] * v1[..., 0]
        den = np.where(np.abs(den) > 0, den, np.inf)
        l1 = (w[..., 0] * v1[..., 1] - w[..., 1] * v1[..., 0]) / den
        l2 = (v0[..., 0] * w[..., 1] - v0[..., 1] * w[..., 0]) / den
        bary = np.stack([1.0 - l1 - l2, l1, l2], axis=-1)  # (K, k, 3)
        best = np.argmax(bary.min(axis=-1), axis=1)
        rows = np.arange(len(uv))
        if np.any(bary[rows, best].min(axis=-1) < -1e-6):
            raise InvalidInputError(
                "faces, barycentric: a point's texture coordinate is on no face"
            )
        return self.faces[near[rows, best]], np.clip(bary[rows, best], 0.0, 1.0)

    def positions(self, vertices: ArrayLike) -> NDArray[np.float64]:
        """(N, 3) render-vertex positions for mesh vertex positions ``vertices`` (V, 3)."""
        X = as_array(vertices, "vertices", (self.n_mesh_vertices, 3))
        return np.asarray(self.weights @ X)

    def point_weights(self, faces: ArrayLike, barycentric: ArrayLike) -> sp.csr_array:
        """Weights (K, V) of surface points given on the mesh as (face, barycentric) pairs.

        A point is found by its texture coordinate among the render faces, so the result is its
        place on the smooth surface, where the texture printed there is rendered (e.g. a marker
        centre, :attr:`clothfold.garment.TshirtMesh.marker_faces`).

        Parameters
        ----------
        faces : (K,) array_like of int
            Mesh face of each point.
        barycentric : (K, 3) array_like of float
            Barycentric coordinates in that face (non-negative, summing to 1).

        Returns
        -------
        scipy.sparse.csr_array
            (K, V): point ``k`` is ``result[k] @ mesh_vertices``.
        """
        f = as_array(faces, "faces", (None,), dtype=np.int64)
        b = as_array(barycentric, "barycentric", (len(f), 3))
        n_faces = len(self.face_uv)
        if f.size and (f.min() < 0 or f.max() >= n_faces):
            bad = f[(f < 0) | (f >= n_faces)][0]
            raise InvalidInputError(f"faces: expected indices in [0, {n_faces}), got {bad}")
        if b.size and (b.min() < -1e-9 or np.abs(b.sum(axis=1) - 1).max() > 1e-6):
            raise InvalidInputError(
                "barycentric: expected non-negative rows summing to 1, got min "
                f"{b.min():.3g}, row sums {b.sum(axis=1).min():.6g}..{b.sum(axis=1).max():.6g}"
            )
        if not f.size:
            return sp.csr_array((0, self.n_mesh_vertices))
        uv = np.einsum("kc,kcd->kd", b, self.face_uv[f])
        cols, vals = self._locate_uv(uv)
        rows = np.repeat(np.arange(len(f)), 3)
        sel = sp.csr_array((vals.ravel(), (rows, cols.ravel())), shape=(len(f), len(self.uv)))
        return sp.csr_array(sel @ self.weights)


def _loop_level(F: NDArray[np.int64], n: int) -> tuple[sp.csr_array, NDArray[np.int64]]:
    """One Loop step: (n + E, n) weights of the new vertices and the (4F, 3) new faces."""
    m = len(F)
    he = np.stack([F, np.roll(F, -1, axis=1)], axis=-1).reshape(-1, 2)  # edge k: (F_k, F_k+1)
    E, inv = np.unique(np.sort(he, axis=1), axis=0, return_inverse=True)
    inv = inv.ravel()
    ne = len(E)
    count = np.bincount(inv, minlength=ne)
    if count.max() > 2:
        raise InvalidInputError("faces: expected a manifold mesh, got an edge in 3+ faces")
    interior = count == 2
    opp = F[:, [2, 0, 1]].reshape(-1)  # the vertex opposite each half-edge in its face
    # odd vertices: 3/8 endpoints + 1/8 opposite (interior), 1/2 endpoints (boundary)
    w_end = np.where(interior, 3 / 8, 1 / 2)
    r_odd = np.concatenate([n + np.arange(ne), n + np.arange(ne), n + inv])
    c_odd = np.concatenate([E[:, 0], E[:, 1], opp])
    v_odd = np.concatenate([w_end, w_end, np.where(interior[inv], 1 / 8, 0.0)])
    # even vertices: boundary 3/4 self + 1/8 per boundary neighbour; interior Loop's beta
    bnd_e = E[~interior]
    on_bnd = np.zeros(n, dtype=bool)
    on_bnd[bnd_e.ravel()] = True
    if np.bincount(bnd_e.ravel(), minlength=n).max(initial=0) > 2:
        raise InvalidInputError("faces: expected a manifold mesh, got a boundary bowtie vertex")
    valence = np.bincount(E.ravel(), minlength=n).astype(np.float64)
    k = np.maximum(valence, 1)
    beta = (40.0 - (3.0 + 2.0 * np.cos(2 * np.pi / k)) ** 2) / (64.0 * k)
    beta[valence == 0] = 0.0
    self_w = np.where(on_bnd, 3 / 4, 1.0 - valence * beta)
    a, b = np.concatenate([E[:, 0], E[:, 1]]), np.concatenate([E[:, 1], E[:, 0]])
    bnd_pair = np.concatenate([~interior, ~interior])
    w_nb = np.where(on_bnd[a], np.where(bnd_pair, 1 / 8, 0.0), beta[a])
    rows = np.concatenate([r_odd, np.arange(n), a])
    cols = np.concatenate([c_odd, np.arange(n), b])
    vals = np.concatenate([v_odd, self_w, w_nb])
    S = sp.csr_array((vals, (rows, cols)), shape=(n + ne, n))
    S.eliminate_zeros()
    e = (n + inv).reshape(m, 3)  # new vertex on edge (a,b), (b,c), (c,a) of each face
    fa, fb, fc = F[:, 0], F[:, 1], F[:, 2]
    eab, ebc, eca = e[:, 0], e[:, 1], e[:, 2]
    new = np.stack(
        [
            np.stack([fa, eab, eca], 1),
            np.stack([eab, fb, ebc], 1),
            np.stack([eca, ebc, fc], 1),
            np.stack([eab, ebc, eca], 1),
        ],
        axis=1,
    ).reshape(-1, 3)
    return S, new


def loop_subdivision(
    faces: ArrayLike, n_vertices: int, face_uv: ArrayLike, uv: ArrayLike, levels: int = 2
) -> SubdivisionSurface:
    """Loop-subdivide a textured triangle mesh ``levels`` times, as weights on its vertices.

    Parameters
    ----------
    faces : (F, 3) array_like of int
        Triangles (a manifold mesh, boundaries allowed).
    n_vertices : int
        Number of mesh vertices ``V`` (every vertex referenced by a face).
    face_uv : (F, 3) array_like of int
        Row of ``uv`` for each face corner.
    uv : (T, 2) array_like of float
        Texture coordinates.
    levels : int, optional
        Subdivision steps, 1 .. :data:`MAX_SUBDIVISION_LEVELS` (default 2: edges a quarter as
        long, 16 render faces per mesh face).

    Returns
    -------
    SubdivisionSurface
        Its ``weights @ vertices`` equal ``trimesh.remesh.subdivide_loop(vertices, faces,
        levels)``'s vertices (as a set; duplicated on texture seams).

    Raises
    ------
    InvalidInputError
        Bad shapes or indices, a non-manifold mesh, ``levels`` out of range.
    """
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)):
        raise InvalidInputError(f"levels: expected an integer, got {levels!r}")
    if not 1 <= levels <= MAX_SUBDIVISION_LEVELS:
        raise InvalidInputError(f"levels: expected 1 .. {MAX_SUBDIVISION_LEVELS}, got {levels}")
    if isinstance(n_vertices, bool) or not isinstance(n_vertices, (int, np.integer)):
        raise InvalidInputError(f"n_vertices: expected an integer, got {n_vertices!r}")
    n = int(n_vertices)
    F = as_array(faces, "faces", (None, 3), dtype=np.int64, min_len=1)
    if F.min() < 0 or F.max() >= n:
        raise InvalidInputError(f"faces: expected indices in [0, {n}), got {F.min()} .. {F.max()}")
    if np.unique(F).size != n:
        raise InvalidInputError(
            f"n_vertices: expected every vertex in a face, got {np.unique(F).size} of {n} used"
        )
    T = as_array(uv, "uv", (None, 2), min_len=1)
    FU = as_array(face_uv, "face_uv", (len(F), 3), dtype=np.int64)
    if FU.min() < 0 or FU.max() >= len(T):
        raise InvalidInputError(
            f"face_uv: expected indices in [0, {len(T)}), got {FU.min()} .. {FU.max()}"
        )
    parent_uv = T[FU]
    W = sp.csr_array(sp.identity(n, format="csr"))
    Fp, Fu, Tu, parent = F, FU, T, np.arange(len(F))
    for _ in range(levels):
        S, Fp_new = _loop_level(Fp, W.shape[0])
        W = sp.csr_array(S @ W)
        # texture coordinates: the same rules on the UV mesh (seams are its boundaries), so that
        # where the texture is an affine map of the rest shape it stays one (undistorted)
        Su, Fu = _loop_level(Fu, len(Tu))
        Tu = np.asarray(Su @ Tu)
        Fp, parent = Fp_new, np.repeat(parent, 4)
    pairs = np.stack([Fp.ravel(), Fu.ravel()], axis=1)
    uniq, corner = np.unique(pairs, axis=0, return_inverse=True)
    W = sp.csr_array(W[uniq[:, 0]])
    W.eliminate_zeros()
    return SubdivisionSurface(
        weights=W,
        faces=corner.reshape(-1, 3).astype(np.int64),
        uv=np.ascontiguousarray(Tu[uniq[:, 1]]),
        parent_face=parent.astype(np.int64),
        face_uv=parent_uv,
        levels=int(levels),
    )
