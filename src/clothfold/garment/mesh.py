"""The T-shirt mesh type: geometry, texture, markers, landmarks and openings (paper Sec. IV-A).

The mesh on which geodesic distances are measured (Sec. III-B step 4, Sec. V) and the positions
of the printed fiducial markers on it (Fig. 2), in the mesh rest frame of ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from clothfold._validation import as_array, as_indices
from clothfold.errors import InvalidInputError

__all__ = ["TshirtMesh", "readonly"]


def readonly(a: ArrayLike) -> NDArray[Any]:
    """``a`` as a C-contiguous array with the writeable flag cleared (no copy if it already is)."""
    arr = np.ascontiguousarray(a)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, slots=True, eq=False)
class TshirtMesh:
    """A sewn two-panel T-shirt mesh in its flat rest shape, with its marker texture.

    Paper Sec. IV-A / Fig. 2: the mesh on which geodesic distances are measured and the positions
    of the printed fiducial markers on it. All arrays are read-only.
    """

    vertices: NDArray[np.float64]
    """(V, 3) flat rest positions [m]; upright in x–z, wearer's left at +x, front at y < 0."""
    faces: NDArray[np.int64]
    """(F, 3) vertex indices, counter-clockwise seen from outside (outward normals)."""
    uv: NDArray[np.float64]
    """(T, 2) texture coordinates in [0, 1]; a seam vertex has one UV per side."""
    face_uv: NDArray[np.int64]
    """(F, 3) row of :attr:`uv` for each face corner."""
    texture: NDArray[np.uint8]
    """(H, W, 3) RGB texture atlas; row 0 is v = 1."""
    face_side: NDArray[np.int8]
    """(F,) 0 for a front-panel face, 1 for a back-panel face."""
    marker_ids: NDArray[np.int64]
    """(K,) printed marker ids, ascending: grid front ``0 .. 49``, grid back ``50 .. 99``, then the
    shoulder markers :data:`SHOULDER_MARKER_IDS`; :attr:`marker_sides` tells the side."""
    marker_vertices: dict[int, int]
    """Marker id -> mesh vertex nearest to the marker centre (among the vertices of its side)."""
    marker_faces: NDArray[np.int64]
    """(K,) face containing each marker centre."""
    marker_barycentric: NDArray[np.float64]
    """(K, 3) barycentric coordinates of each marker centre in its face."""
    marker_positions: NDArray[np.float64]
    """(K, 3) marker centres on the flat rest shape [m]."""
    marker_corners: NDArray[np.float64]
    """(K, 4, 3) corners of each marker's black square on the rest shape [m], in OpenCV ArUco order
    (top-left, top-right, bottom-right, bottom-left as the printed marker reads)."""
    marker_size: float
    """Side length of a marker's black square [m]."""
    marker_dictionary: str
    """OpenCV ArUco dictionary name (``"DICT_4X4_250"``)."""
    shoulder_vertices: tuple[int, int]
    """(left, right) shoulder grasp vertices: on the shoulder seams, next to the neck opening
    (:data:`SHOULDER_GRASP_OFFSET` from it), left at +x."""
    openings: dict[str, NDArray[np.int64]]
    """Ordered vertex loops of the four boundary loops, keys ``"neck"``, ``"hem"``,
    ``"left_sleeve"``, ``"right_sleeve"``; each runs along the faces' boundary half-edges,
    front part first, and starts at a seam vertex."""
    size: str
    """T-shirt size ("S", "M", "L" or "XL")."""
    edge_length: float
    """Target edge length the mesh was built with [m]."""
    panel_gap: float
    """Distance between the flat front and back panels [m] (front at ``-panel_gap / 2``)."""
    _marker_vertex_table: NDArray[np.int64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        ids = np.asarray(self.marker_ids)
        if set(self.marker_vertices) != set(ids.tolist()) or np.any(np.diff(ids) <= 0):
            raise InvalidInputError(
                "marker_vertices: expected one vertex for each of the ascending marker_ids"
            )
        table = np.array([self.marker_vertices[int(i)] for i in ids], dtype=np.int64)
        object.__setattr__(self, "_marker_vertex_table", readonly(table))

    @property
    def n_vertices(self) -> int:
        """Number of mesh vertices V."""
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        """Number of faces F."""
        return int(self.faces.shape[0])

    @property
    def marker_sides(self) -> NDArray[np.int8]:
        """(K,) 0 for a front marker, 1 for a back marker."""
        return self.face_side[self.marker_faces]

    @property
    def marker_pitch(self) -> float:
        """Centre-to-centre spacing of the printed marker grid [m].

        The median nearest-neighbour distance between marker centres of the same side, in the flat
        x–z plane (Sec. VI-A filters fold lines by gaps at this spacing).
        """
        nn = []
        for side in (0, 1):
            xz = self.marker_positions[self.marker_sides == side][:, [0, 2]]
            if len(xz) > 1:
                nn.append(cKDTree(xz).query(xz, k=2)[0][:, 1])
        return float(np.median(np.concatenate(nn))) if nn else float("nan")

    def marker_frame_coordinates(self, vertices: ArrayLike) -> NDArray[np.float64]:
        """Where ``vertices`` lie in each marker's printed frame, on the rest shape [m].

        A marker's frame has its origin at the marker's centre, ``u`` along its top edge
        (top-left to top-right corner) and ``v`` down its left edge (top-left to bottom-left), as
        the printed marker reads; a vertex's coordinates are the projections of its rest position
        minus the centre onto ``u`` and ``v``. With a marker's corners as seen on the hanging
        shirt (:func:`clothfold.perception.marker_corners_3d`,
        :func:`clothfold.perception.point_in_marker_frame`) they locate a point next to the
        marker (``ProcedureConfig.aim_shift``; an extension of the paper, which uses the marker
        centres only).

        Parameters
        ----------
        vertices : (n,) array_like of int
            Mesh vertices.

        Returns
        -------
        (K, n, 2) float64
            ``(u, v)`` of each vertex in the frame of each marker, in the order of
            :attr:`marker_ids`.

        Examples
        --------
        >>> from clothfold.garment import load_tshirt_mesh
        >>> mesh = load_tshirt_mesh()
        >>> mesh.marker_frame_coordinates(mesh.shoulder_vertices).shape[1:]
        (2, 2)
        """
        v = as_indices(vertices, "vertices", self.n_vertices)
        C = np.asarray(self.marker_corners, dtype=float)
        u = (C[:, 1] - C[:, 0]) + (C[:, 2] - C[:, 3])
        w = (C[:, 3] - C[:, 0]) + (C[:, 2] - C[:, 1])
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        w /= np.linalg.norm(w, axis=1, keepdims=True)
        d = np.asarray(self.vertices, dtype=float)[v][None, :, :] - self.marker_positions[:, None]
        return np.stack([np.einsum("knj,kj->kn", d, u), np.einsum("knj,kj->kn", d, w)], axis=2)

    @property
    def marker_vertex_ids(self) -> NDArray[np.int64]:
        """(K,) mesh vertex of each marker, in the order of :attr:`marker_ids`."""
        return self.marker_vertex_array(self.marker_ids)

    def marker_vertex_array(self, ids: ArrayLike) -> NDArray[np.int64]:
        """Vectorised lookup of :attr:`marker_vertices`.

        Parameters
        ----------
        ids : (K,) array_like of int
            Marker ids.

        Returns
        -------
        (K,) int64
            The mesh vertex of each marker.

        Raises
        ------
        InvalidInputError
            If an id is not printed on this shirt.
        """
        q = as_array(ids, "ids", (None,), dtype=np.int64)
        known = self.marker_ids
        pos = np.searchsorted(known, q)
        pos_c = np.minimum(pos, known.size - 1)
        bad = (pos >= known.size) | (known[pos_c] != q)
        if np.any(bad):
            unknown = np.unique(q[bad])[:10].tolist()
            raise InvalidInputError(
                f"ids: expected printed marker ids ({_id_ranges(known)}), "
                f"got unknown id(s) {unknown}"
            )
        return self._marker_vertex_table[pos_c]

    def to_trimesh(self) -> trimesh.Trimesh:
        """The geometry as a :class:`trimesh.Trimesh` (vertex order kept, no processing)."""
        return trimesh.Trimesh(
            vertices=np.array(self.vertices), faces=np.array(self.faces), process=False
        )


def _id_ranges(ids: NDArray[np.int64]) -> str:
    """Sorted ids as contiguous runs, e.g. ``"0..47, 50..97, 100..103"``."""
    if ids.size == 0:
        return "none"
    ids = np.sort(ids)
    breaks = np.flatnonzero(np.diff(ids) != 1) + 1
    runs = np.split(ids, breaks)
    return ", ".join(f"{int(r[0])}..{int(r[-1])}" if r.size > 1 else str(int(r[0])) for r in runs)
