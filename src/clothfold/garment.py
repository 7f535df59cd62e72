"""The T-shirt model: a two-panel sewn triangle mesh with an ArUco marker texture.

Bersch et al. (2011), Sec. IV-A and Fig. 2: a regular adult T-shirt printed with fiducial markers,
and "a triangle mesh representation" of it on which geodesic distances are computed (Sec. III-B
step 4, Sec. V). The paper builds that mesh from photographs of the flat shirt and annotates the
openings by hand; here it is generated procedurally (an extension): two flat panels, front and
back, cut from the same outline (except for the neckline, which is deeper on the front), sewn
together at the side, underarm, sleeve-top and shoulder seams and left open at the neck, the hem and
the two cuffs. The result is one connected, manifold, consistently wound surface with four boundary
loops, ready for MuJoCo's ``flexcomp type="mesh" dim="2"`` (see ``notes/mujoco-flex.md`` §1–2).

Frame of the flat rest shape: the shirt stands upright in the x–z plane, z up (neck at the top,
hem at ``z = 0``), x across with the **wearer's left at +x**; the front panel lies at
``y = -panel_gap / 2``, the back panel at ``y = +panel_gap / 2`` and the seam vertices at ``y = 0``.
Face normals point out of the shirt (front faces towards −y, back faces towards +y).

Markers are ArUco markers from OpenCV's ``DICT_4X4_100`` (the paper used ARToolKitPlus markers
[9, 10]; ArUco is the OpenCV equivalent), printed with a white quiet zone on a light cloth colour,
front ids from 0 and back ids from 50. The texture atlas holds the front panel in ``u ∈ [0, 0.5]``
and the back panel, mirrored in x so that its markers read correctly from behind, in
``u ∈ [0.5, 1]``; image row 0 is ``v = 1`` (pixel ``y = (1 − v) · H``).

The packaged default (size M, edge length 0.043 m) has 525 vertices and 1004 triangles (minimum
quality 0.78), 50 front and 50 back markers of 5.25 cm and a 1452 × 622 px texture (8 px/cm).
MuJoCo 4.0.1 loads its OBJ with ``flexcomp type="mesh"`` keeping the vertex order, and a 640 × 480
camera 1 m in front of (behind) the flat shirt detects all 50 front (back) markers.

Regenerate the packaged default (``data/tshirt_mesh/``) with::

    python -m clothfold.garment --out data/tshirt_mesh [--size M] [--edge-length 0.043]

The build is deterministic (no randomness): a rebuild with the same arguments is bit-identical.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import Delaunay, cKDTree

from ._resources import data_dirs
from ._validation import as_array, as_points, check_choice, check_positive
from .errors import ClothfoldError, InvalidInputError

__all__ = [
    "SIZE_CHART",
    "TshirtDimensions",
    "TSHIRT_SIZES",
    "DEFAULT_SIZE",
    "DEFAULT_EDGE_LENGTH",
    "MIN_EDGE_LENGTH",
    "MAX_EDGE_LENGTH",
    "PANEL_GAP",
    "MIN_TRIANGLE_QUALITY",
    "MARKER_DICTIONARY",
    "MARKER_SIZE",
    "MARKER_QUIET_ZONE",
    "BACK_MARKER_ID_OFFSET",
    "TEXTURE_RESOLUTION",
    "CLOTH_COLOR",
    "SHOULDER_GRASP_OFFSET",
    "SHOULDER_MARKER_IDS",
    "FORMAT_VERSION",
    "OBJ_FILENAME",
    "TEXTURE_FILENAME",
    "METADATA_FILENAME",
    "TshirtMesh",
    "tshirt_dimensions",
    "build_tshirt_mesh",
    "triangle_quality",
    "write_tshirt_mesh",
    "read_tshirt_mesh",
    "tshirt_mesh_path",
    "load_tshirt_mesh",
]

# --------------------------------------------------------------------------------------------
# Constants
# --------------------------------------------------------------------------------------------

SIZE_CHART: dict[str, tuple[float, float, float]] = {
    "S": (0.457, 0.711, 0.419),
    "M": (0.508, 0.737, 0.457),
    "L": (0.559, 0.762, 0.495),
    "XL": (0.610, 0.787, 0.533),
}
"""Adult unisex T-shirt chart (Gildan classic fit, measured flat) [m]: chest width pit to pit,
body length from the shoulder high point to the hem, sleeve length from the centre-back neck to
the sleeve hem (``notes/evaluation-and-anchors.md`` §4)."""

TSHIRT_SIZES: tuple[str, ...] = tuple(SIZE_CHART)
"""The known sizes, smallest first."""

DEFAULT_SIZE = "M"
"""Size of the packaged default mesh."""

DEFAULT_EDGE_LENGTH = 0.043
"""Target triangle edge length of the default mesh [m]: about 500 vertices for size M, what the
simulator affords (~0.24x real time at 400 vertices, ~0.12x at 800; ``notes/mujoco-flex.md`` §1)."""

MIN_EDGE_LENGTH = 0.01
"""Smallest accepted ``edge_length`` [m] (about 9,700 vertices for size M)."""

MAX_EDGE_LENGTH = 0.08
"""Largest accepted ``edge_length`` [m] (about 160 vertices for size M)."""

PANEL_GAP = 0.016
"""Distance between the flat front and back panels [m]: front at ``y = -0.008``, back at
``y = +0.008``, more than two flex radii (2 × 4 mm) so nothing self-collides at rest."""

MIN_TRIANGLE_QUALITY = 0.1
"""Smallest accepted triangle quality ``4√3·A / Σl²`` (1 for an equilateral triangle); MuJoCo
turns slivers below it into NaNs (``notes/mujoco-flex.md`` §1)."""

MARKER_DICTIONARY = "DICT_4X4_250"
"""OpenCV ArUco dictionary of the printed markers (``cv2.aruco.DICT_4X4_250``; its first 100
markers are those of ``DICT_4X4_100``, which the grid uses)."""

TEXTURE_RESOLUTION = 800.0
"""Texture atlas resolution [px/m] (8 px per cm of cloth)."""

_MARKER_CELL_PX = 7  # one ArUco cell (1/6 of the black square) in texture pixels
_MARKER_PX = 6 * _MARKER_CELL_PX  # 4x4 bits + 1-cell border on each side
_QUIET_PX = _MARKER_CELL_PX  # white margin on each side of the black square
_ATLAS_MARGIN_PX = 16  # cloth-coloured margin around each panel in the atlas

MARKER_SIZE = _MARKER_PX / TEXTURE_RESOLUTION
"""Printed side length of a marker's black square [m] (0.0525)."""

MARKER_QUIET_ZONE = _QUIET_PX / TEXTURE_RESOLUTION
"""Width of the white margin printed around each marker [m]."""

BACK_MARKER_ID_OFFSET = 50
"""Grid markers: front ids ``0 .. 49``, back ids ``50 .. 99``."""

SHOULDER_MARKER_IDS: tuple[int, int, int, int] = (100, 101, 102, 103)
"""Ids of the four shoulder markers: front-left, front-right, back-left, back-right (wearer's left
at +x). Each is printed as close to its shoulder grasp point as it fits (see
:func:`build_tshirt_mesh`): without them the grid leaves the shoulder parts bare (the nearest grid
marker is ~12 cm from a shoulder on the default shirt) and no grasp point near a shoulder can be
identified."""

CLOTH_COLOR: tuple[int, int, int] = (188, 206, 230)
"""RGB colour of the cloth between the markers: a light blue, distinguishable from the white quiet
zones and the table, light enough that the markers keep their contrast."""

SHOULDER_GRASP_OFFSET = 0.04
"""Distance along the shoulder seam from the neck opening to the shoulder grasp point [m] (the
points "on the shoulder parts next to the collar" where the robot holds the shirt, Sec. VIII)."""

_MARKER_EDGE_CLEARANCE = 0.01  # printed quiet zone at least this far inside the outline [m]
_MARKER_GAP = 0.01  # cloth-coloured gap between neighbouring quiet zones [m]
_SHOULDER_MARKER_CLEARANCE = 0.002  # shoulder markers: quiet zone this far inside the outline [m]
_SHOULDER_MARKER_SEARCH = 0.12  # shoulder markers: search radius around the grasp point [m]

FORMAT_VERSION = 1
"""Version of the on-disk format written by :func:`write_tshirt_mesh`."""

OBJ_FILENAME = "tshirt.obj"
"""Mesh file: ``v`` vertices, ``vt`` per-corner UVs, ``f v/vt`` faces (1-based, as OBJ)."""

TEXTURE_FILENAME = "tshirt_texture.png"
"""Texture atlas file (RGB PNG)."""

METADATA_FILENAME = "tshirt.json"
"""Metadata file: markers, landmarks, openings, size, edge length, format version."""


# --------------------------------------------------------------------------------------------
# Dimensions
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class TshirtDimensions:
    """Dimensions of the flat T-shirt outline [m] (extension: the paper gives none).

    The chart gives ``chest_width``, ``body_length`` and the centre-back sleeve length; the other
    dimensions are typical values for size M scaled by the chest width.
    """

    chest_width: float
    """Armpit to armpit, measured flat."""
    body_length: float
    """Shoulder high point (where the shoulder seam meets the neck) to hem."""
    sleeve_length: float
    """Along the sleeve top, from the shoulder seam to the cuff."""
    hem_width: float
    """Width of the body at the hem."""
    shoulder_width: float
    """Shoulder point to shoulder point (ends of the shoulder seams)."""
    shoulder_drop: float
    """How far the shoulder point lies below the shoulder high point."""
    neck_width: float
    """Shoulder high point to shoulder high point."""
    front_neck_drop: float
    """Depth of the front neckline below the shoulder high points."""
    back_neck_drop: float
    """Depth of the back neckline below the shoulder high points."""
    armhole_depth: float
    """Vertical distance from the shoulder point down to the armpit."""
    sleeve_opening: float
    """Width of the flat cuff."""
    sleeve_angle: float
    """Angle of the sleeve top below the horizontal [rad]."""


def _check_size(size: Any) -> str:
    if not isinstance(size, str):
        raise InvalidInputError(
            f"size: expected one of {list(TSHIRT_SIZES)}, got {type(size).__name__} {size!r}"
        )
    return check_choice(size, "size", TSHIRT_SIZES)


def tshirt_dimensions(size: str = DEFAULT_SIZE) -> TshirtDimensions:
    """The outline dimensions of a T-shirt size.

    Parameters
    ----------
    size : {"S", "M", "L", "XL"}
        Size from :data:`SIZE_CHART`.

    Returns
    -------
    TshirtDimensions
        Chest width and body length from the chart; the sleeve length from the shoulder seam is the
        chart's centre-back sleeve length minus the path from the centre-back neck along the back
        neckline and the shoulder seam; everything else is scaled from size M by chest width.
    """
    _check_size(size)
    chest, length, sleeve_cb = SIZE_CHART[size]
    k = chest / SIZE_CHART["M"][0]
    neck_w, back_drop = 0.17 * k, 0.02 * k
    shoulder_w, shoulder_drop = 0.46 * k, 0.04 * k
    # Centre-back neck -> shoulder high point (quarter ellipse) -> shoulder point (straight).
    t = np.linspace(0.0, 0.5 * math.pi, 257)
    arc = np.stack([0.5 * neck_w * np.sin(t), -back_drop * np.cos(t)], axis=1)
    neck_path = float(np.sum(np.linalg.norm(np.diff(arc, axis=0), axis=1)))
    seam = math.hypot(0.5 * (shoulder_w - neck_w), shoulder_drop)
    return TshirtDimensions(
        chest_width=chest,
        body_length=length,
        sleeve_length=sleeve_cb - neck_path - seam,
        hem_width=chest,
        shoulder_width=shoulder_w,
        shoulder_drop=shoulder_drop,
        neck_width=neck_w,
        front_neck_drop=0.08 * k,
        back_neck_drop=back_drop,
        armhole_depth=0.21 * k,
        sleeve_opening=0.17 * k,
        sleeve_angle=math.radians(20.0),
    )


# --------------------------------------------------------------------------------------------
# The mesh dataclass
# --------------------------------------------------------------------------------------------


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
        object.__setattr__(self, "_marker_vertex_table", _readonly(table))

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


# --------------------------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------------------------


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


def _sample_line(a: NDArray[np.float64], b: NDArray[np.float64], h: float) -> NDArray[np.float64]:
    """Points strictly between a and b, evenly spaced, spacing close to h."""
    n = max(1, round(float(np.linalg.norm(b - a)) / h))
    t = np.arange(1, n) / n
    return a[None] + t[:, None] * (b - a)[None]


def _sample_curve(curve: NDArray[np.float64], h: float) -> NDArray[np.float64]:
    """Points strictly between the ends of a dense polyline, evenly spaced by arc length."""
    seg = np.linalg.norm(np.diff(curve, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(1, round(float(s[-1]) / h))
    t = s[-1] * np.arange(1, n) / n
    return np.column_stack([np.interp(t, s, curve[:, 0]), np.interp(t, s, curve[:, 1])])


def _neck_curve(dims: TshirtDimensions, drop: float, n: int = 257) -> NDArray[np.float64]:
    """Dense neckline from the left shoulder high point (+x) to the right one (−x)."""
    a, top = 0.5 * dims.neck_width, dims.body_length
    t = np.linspace(0.5 * math.pi, -0.5 * math.pi, n)
    pts = np.column_stack([a * np.sin(t), top - drop * np.cos(t)])
    pts[0] = (a, top)
    pts[-1] = (-a, top)
    return pts


def _corners(dims: TshirtDimensions) -> NDArray[np.float64]:
    """The 12 outline corners (x, z), counter-clockwise from the left hem corner (+x)."""
    hw, cw = 0.5 * dims.hem_width, 0.5 * dims.chest_width
    top = dims.body_length
    sx, sz = 0.5 * dims.shoulder_width, top - dims.shoulder_drop
    ca, sa = math.cos(dims.sleeve_angle), math.sin(dims.sleeve_angle)
    cuff_top = (sx + dims.sleeve_length * ca, sz - dims.sleeve_length * sa)
    cuff_bot = (cuff_top[0] - dims.sleeve_opening * sa, cuff_top[1] - dims.sleeve_opening * ca)
    pit = (cw, sz - dims.armhole_depth)
    left = [(hw, 0.0), pit, cuff_bot, cuff_top, (sx, sz), (0.5 * dims.neck_width, top)]
    right = [(-x, z) for x, z in reversed(left)]
    return np.array(left + right, dtype=np.float64)


# Chains between consecutive corners (corner i -> corner i+1), counter-clockwise.
# kind: "seam" (shared by both panels) or an opening name (panel-specific vertices).
_CHAINS: tuple[tuple[str, str], ...] = (
    ("left_side", "seam"),
    ("left_underarm", "seam"),
    ("left_cuff", "left_sleeve"),
    ("left_sleeve_top", "seam"),
    ("left_shoulder", "seam"),
    ("neck", "neck"),
    ("right_shoulder", "seam"),
    ("right_sleeve_top", "seam"),
    ("right_cuff", "right_sleeve"),
    ("right_underarm", "seam"),
    ("right_side", "seam"),
    ("hem", "hem"),
)


# --------------------------------------------------------------------------------------------
# Meshing (a DistMesh-style smoothing over scipy's Delaunay, fixed boundary points)
# --------------------------------------------------------------------------------------------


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


def _mesh_panel(
    boundary: NDArray[np.float64], h: float, n_iter: int = 60
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Triangulate a polygon with fixed boundary points and near-equilateral interior triangles.

    DistMesh (Persson & Strang 2004) with the boundary points fixed: a hexagonal lattice of
    interior points relaxed by repulsive edge springs, re-triangulated with Delaunay each step.

    Returns the interior points (N, 2) and triangles (F, 3) over ``vstack([boundary, interior])``.
    """
    nb = boundary.shape[0]
    poly = _Polygon(boundary)
    half_seg = 0.5 * math.sqrt(float(poly.ab2.max()))
    cand = _hex_lattice(boundary.min(axis=0), boundary.max(axis=0), h)
    keep = poly.inside(cand)
    keep[keep] = poly.distance(cand[keep])[0] > 0.5 * h
    inner = cand[keep]
    clearance, max_step = 0.3 * h, 0.25 * h
    for _ in range(n_iter):
        pts = np.vstack([boundary, inner])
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
        # Points that left the polygon go back; points too close to the boundary are pushed in.
        # A point that moved at most max_step from inside and is farther than that from the
        # boundary (lower bound: nearest boundary vertex minus half the longest segment) is inside.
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
    pts = np.vstack([boundary, inner])
    return inner, _delaunay_inside(pts, poly)


# --------------------------------------------------------------------------------------------
# Markers and texture
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Atlas:
    """Pixel layout of the texture atlas (continuous pixel coordinates, (0, 0) = image corner)."""

    half_px: int  # panel half-width in px (bbox symmetric about x = 0)
    top_px: int  # panel height in px
    margin: int

    @property
    def panel_w(self) -> int:
        return 2 * self.half_px + 2 * self.margin

    @property
    def width(self) -> int:
        return 2 * self.panel_w

    @property
    def height(self) -> int:
        return self.top_px + 2 * self.margin

    def to_pixel(self, xz: NDArray[np.float64], side: int) -> NDArray[np.float64]:
        r = TEXTURE_RESOLUTION
        px = self.margin + self.half_px + xz[:, 0] * r
        if side == 1:
            px = self.panel_w + self.margin + self.half_px - xz[:, 0] * r
        py = self.margin + self.top_px - xz[:, 1] * r
        return np.column_stack([px, py])

    def to_metric(self, pix: NDArray[np.float64], side: int) -> NDArray[np.float64]:
        r = TEXTURE_RESOLUTION
        x = (pix[:, 0] - self.margin - self.half_px) / r
        if side == 1:
            x = (self.panel_w + self.margin + self.half_px - pix[:, 0]) / r
        z = (self.margin + self.top_px - pix[:, 1]) / r
        return np.column_stack([x, z])

    def to_uv(self, xz: NDArray[np.float64], side: int) -> NDArray[np.float64]:
        p = self.to_pixel(xz, side)
        return np.column_stack([p[:, 0] / self.width, 1.0 - p[:, 1] / self.height])


def _outline(dims: TshirtDimensions, side: int) -> NDArray[np.float64]:
    """The exact panel outline (x, z), counter-clockwise, with a dense neckline."""
    corners = _corners(dims)
    neck = _neck_curve(dims, dims.front_neck_drop if side == 0 else dims.back_neck_drop)
    return np.vstack([corners[:6], neck[1:-1], corners[6:]])


def _fit_mask(
    atlas: _Atlas,
    outline: NDArray[np.float64],
    side: int,
    clearance: float = _MARKER_EDGE_CLEARANCE,
) -> NDArray[np.int64]:
    """Integral image of the atlas pixels where no marker may be printed.

    Pixels outside the panel outline or closer than ``clearance`` [m] to it.
    """
    mask = np.zeros((atlas.height, atlas.width), dtype=np.uint8)
    shift = 4
    poly = np.round((atlas.to_pixel(outline, side) - 0.5) * (1 << shift)).astype(np.int32)
    cv2.fillPoly(mask, [poly], 255, lineType=cv2.LINE_8, shift=shift)
    dist = cv2.distanceTransform(mask, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    bad = (dist < clearance * TEXTURE_RESOLUTION).astype(np.uint8)
    return cv2.integral(bad, sdepth=cv2.CV_32S).astype(np.int64)


def _square_fits(tl: NDArray[np.int64], integral: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Whether the quiet-zone squares with top-left pixels ``tl`` (N, 2) avoid every bad pixel."""
    q = _MARKER_PX + 2 * _QUIET_PX
    h, w = integral.shape[0] - 1, integral.shape[1] - 1
    x0, y0 = tl[:, 0], tl[:, 1]
    inb = (x0 >= 0) & (y0 >= 0) & (x0 + q <= w) & (y0 + q <= h)
    x0, y0 = np.clip(x0, 0, w - q), np.clip(y0, 0, h - q)
    total = (
        integral[y0 + q, x0 + q] - integral[y0, x0 + q] - integral[y0 + q, x0] + integral[y0, x0]
    )
    return inb & (total == 0)


@functools.lru_cache(maxsize=8)
def _marker_layout(
    size: str,
) -> tuple[_Atlas, tuple[NDArray[np.float64], NDArray[np.float64]], tuple[list[int], list[int]]]:
    """Texture atlas layout, marker centres (atlas pixels) and ids of the front and back panels.

    A regular square grid, symmetric about the centre line, at the densest pitch (quiet zone +
    ``_MARKER_GAP``) that keeps at most 50 markers per side; of the candidate grid offsets the one
    with the most markers wins. Markers are placed only where the whole quiet zone lies at least
    ``_MARKER_EDGE_CLEARANCE`` inside the exact outline, so the layout does not depend on the mesh
    resolution. Centres sit on integer pixels, so every cell of the printed marker is whole pixels.

    Then one shoulder marker per shoulder and side (:data:`SHOULDER_MARKER_IDS`): the integer
    centre nearest to the shoulder grasp point (:func:`_shoulder_points`) whose quiet zone lies
    ``_SHOULDER_MARKER_CLEARANCE`` inside the outline and does not overlap any grid marker's
    quiet zone (quiet zones may touch: each keeps its own one-cell margin); where the grid leaves
    no room near the shoulder, the grid markers in the way are dropped (:func:`_shoulder_centre`).
    """
    dims = tshirt_dimensions(size)
    corners = _corners(dims)
    half_px = math.ceil(float(np.max(np.abs(corners[:, 0]))) * TEXTURE_RESOLUTION)
    top_px = math.ceil(dims.body_length * TEXTURE_RESOLUTION)
    atlas = _Atlas(half_px=half_px, top_px=top_px, margin=_ATLAS_MARGIN_PX)
    integrals = [_fit_mask(atlas, _outline(dims, side), side) for side in (0, 1)]
    half_q = _MARKER_PX // 2 + _QUIET_PX
    pitch = round((2 * MARKER_QUIET_ZONE + MARKER_SIZE + _MARKER_GAP) * TEXTURE_RESOLUTION)
    cx = atlas.margin + atlas.half_px  # atlas column of x = 0 on the front
    bottom = atlas.margin + atlas.top_px  # atlas row of z = 0
    best: tuple[NDArray[np.int64], ...] | None = None
    while best is None:
        options = []
        for x_shift in (0, pitch // 2):
            for z_shift in range(half_q, half_q + pitch, max(1, pitch // 16)):
                ncols = atlas.half_px // pitch + 2
                cols = cx + x_shift + pitch * np.arange(-ncols, ncols + 1)
                rows = bottom - z_shift - pitch * np.arange(atlas.top_px // pitch + 2)
                C, R = np.meshgrid(cols, rows)
                front = np.column_stack([C.ravel(), R.ravel()]).astype(np.int64)
                back = front.copy()
                back[:, 0] = 2 * cx + atlas.panel_w - front[:, 0]  # the same x on the back
                per_side = tuple(
                    c[_square_fits(c - half_q, integrals[side])]
                    for side, c in ((0, front), (1, back))
                )
                options.append(per_side)
        feasible = [o for o in options if max(len(o[0]), len(o[1])) <= BACK_MARKER_ID_OFFSET]
        if feasible:
            best = max(feasible, key=lambda o: len(o[0]) + len(o[1]))
        else:
            pitch += 1
    out, ids = [], []
    shoulders = _shoulder_points(dims)
    for side, cand in enumerate(best):
        order = np.lexsort((cand[:, 0], cand[:, 1]))  # rows top to bottom, then left to right
        grid = cand[order]
        strict = _fit_mask(atlas, _outline(dims, side), side, _SHOULDER_MARKER_CLEARANCE)
        extra = []
        for p in shoulders:
            centre, keep = _shoulder_centre(atlas, p, side, strict, grid)
            grid = grid[keep]
            extra.append(centre[None])
        out.append(_readonly(np.vstack([grid, *extra]).astype(np.float64)))
        first = 0 if side == 0 else BACK_MARKER_ID_OFFSET
        ids.append(
            list(range(first, first + len(grid))) + list(SHOULDER_MARKER_IDS[2 * side :][:2])
        )
    return atlas, (out[0], out[1]), (ids[0], ids[1])


def _shoulder_points(dims: TshirtDimensions) -> NDArray[np.float64]:
    """(2, 2) the (left, right) shoulder grasp points (x, z).

    On each shoulder seam, :data:`SHOULDER_GRASP_OFFSET` from the neck opening.
    """
    c = _corners(dims)
    pts = []
    for neck, shoulder in ((5, 4), (6, 7)):
        d = c[shoulder] - c[neck]
        pts.append(c[neck] + SHOULDER_GRASP_OFFSET * d / np.linalg.norm(d))
    return np.array(pts)


def _shoulder_centre(
    atlas: _Atlas,
    point: NDArray[np.float64],
    side: int,
    integral: NDArray[np.int64],
    grid: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """Integer centre (2,) of the shoulder marker for ``point`` and the grid markers it keeps.

    The nearest centre whose quiet zone fits inside the outline and leaves every grid quiet zone
    whole, unless one that only fits the outline is more than ``_MARKER_GAP`` nearer: then that
    one, and the grid markers it overlaps are dropped (returned mask False).
    """
    half_q = _MARKER_PX // 2 + _QUIET_PX
    target = atlas.to_pixel(point[None], side)[0]
    r = math.ceil(_SHOULDER_MARKER_SEARCH * TEXTURE_RESOLUTION)
    ys, xs = np.mgrid[-r : r + 1, -r : r + 1]
    c = np.column_stack([xs.ravel(), ys.ravel()]) + np.round(target).astype(np.int64)
    c = c[_square_fits(c - half_q, integral)]
    if c.shape[0] == 0:
        raise ClothfoldError("no shoulder marker fits near a shoulder (internal error)")
    d = np.sqrt(np.sum((c - target) ** 2, axis=1))
    free = np.ones(c.shape[0], dtype=bool)
    if grid.size:
        free = np.all(np.abs(c[:, None, :] - grid[None, :, :]).max(axis=2) >= 2 * half_q, axis=1)
    best = c[np.argmin(d)]
    if np.any(free) and d[free].min() <= d.min() + _MARKER_GAP * TEXTURE_RESOLUTION:
        best = c[free][np.argmin(d[free])]
    keep = np.abs(grid - best[None]).max(axis=1) >= 2 * half_q if grid.size else free[:0]
    return best.astype(np.int64), keep


def _render_texture(
    atlas: _Atlas, centres: tuple[NDArray[np.float64], ...], ids: list[list[int]]
) -> NDArray[np.uint8]:
    """The RGB atlas: cloth colour, white quiet zones, black ArUco markers."""
    img = np.empty((atlas.height, atlas.width, 3), dtype=np.uint8)
    img[:] = np.array(CLOTH_COLOR, dtype=np.uint8)
    dic = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, MARKER_DICTIONARY))
    half_q = _MARKER_PX // 2 + _QUIET_PX
    for side in (0, 1):
        for c, mid in zip(centres[side], ids[side], strict=True):
            x0, y0 = round(c[0]) - half_q, round(c[1]) - half_q
            img[y0 : y0 + 2 * half_q, x0 : x0 + 2 * half_q] = 255
            mk = cv2.aruco.generateImageMarker(dic, int(mid), _MARKER_PX, borderBits=1)
            xs, ys = x0 + _QUIET_PX, y0 + _QUIET_PX
            img[ys : ys + _MARKER_PX, xs : xs + _MARKER_PX] = mk[:, :, None]
    return img


def _locate(
    points: NDArray[np.float64], verts2d: NDArray[np.float64], faces: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Face containing each 2D point (among ``faces``) and its barycentric coordinates."""
    p = verts2d[faces]  # (F, 3, 2)
    a, b, c = p[:, 0], p[:, 1], p[:, 2]
    v0, v1 = b - a, c - a
    den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]  # (F,)
    w = points[:, None, :] - a[None]  # (K, F, 2)
    l1 = (w[..., 0] * v1[None, :, 1] - w[..., 1] * v1[None, :, 0]) / den
    l2 = (v0[None, :, 0] * w[..., 1] - v0[None, :, 1] * w[..., 0]) / den
    bary = np.stack([1.0 - l1 - l2, l1, l2], axis=-1)  # (K, F, 3)
    score = bary.min(axis=-1)
    j = np.argmax(score, axis=1)
    rows = np.arange(points.shape[0])
    if np.any(score[rows, j] < -1e-9):
        raise ClothfoldError("a marker point lies outside its panel (internal error)")
    return j.astype(np.int64), bary[rows, j]


# --------------------------------------------------------------------------------------------
# Build
# --------------------------------------------------------------------------------------------


def _readonly(a: NDArray[Any]) -> NDArray[Any]:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def build_tshirt_mesh(
    size: str = DEFAULT_SIZE, edge_length: float = DEFAULT_EDGE_LENGTH
) -> TshirtMesh:
    """Build the sewn two-panel T-shirt mesh with its marker texture (paper Sec. IV-A, Fig. 2).

    Parameters
    ----------
    size : {"S", "M", "L", "XL"}, optional
        T-shirt size (:data:`SIZE_CHART`); default "M".
    edge_length : float, optional
        Target triangle edge length [m], in [:data:`MIN_EDGE_LENGTH`, :data:`MAX_EDGE_LENGTH`];
        the default (:data:`DEFAULT_EDGE_LENGTH`) gives about 500 vertices for size M.

    Returns
    -------
    TshirtMesh
        The flat shirt (see the module docstring for the frame), deterministic: the same arguments
        give a bit-identical mesh.

    Raises
    ------
    InvalidInputError
        If ``size`` is unknown or ``edge_length`` is out of range.

    Notes
    -----
    Extension of the paper, which meshed photographs of its shirt: the outline comes from a size
    chart, each panel is triangulated with fixed, shared seam points (DistMesh relaxation over
    scipy's Delaunay), and the marker layout is generated rather than measured.
    """
    _check_size(size)
    if isinstance(edge_length, bool) or not isinstance(edge_length, int | float | np.number):
        raise InvalidInputError(
            f"edge_length: expected a number in [{MIN_EDGE_LENGTH}, {MAX_EDGE_LENGTH}] m, "
            f"got {type(edge_length).__name__}"
        )
    h = check_positive(edge_length, "edge_length")
    if not MIN_EDGE_LENGTH <= h <= MAX_EDGE_LENGTH:
        raise InvalidInputError(
            f"edge_length: expected a value in [{MIN_EDGE_LENGTH}, {MAX_EDGE_LENGTH}] m, "
            f"got {edge_length!r}"
        )
    dims = tshirt_dimensions(size)
    corners = _corners(dims)
    necks = (_neck_curve(dims, dims.front_neck_drop), _neck_curve(dims, dims.back_neck_drop))

    # ---- boundary points: corners and seam samples shared, opening samples per panel
    pts2d: list[NDArray[np.float64]] = [corners]
    n_pts = corners.shape[0]
    chain_ids: list[list[NDArray[np.int64]]] = [[], []]  # per side, per chain: interior sample ids
    seam_samples: dict[str, NDArray[np.int64]] = {}
    for side in (0, 1):
        for ci, (name, kind) in enumerate(_CHAINS):
            a, b = corners[ci], corners[(ci + 1) % len(corners)]
            if kind == "seam" and side == 1:
                chain_ids[1].append(seam_samples[name])
                continue
            s = _sample_curve(necks[side], h) if name == "neck" else _sample_line(a, b, h)
            ids = np.arange(n_pts, n_pts + s.shape[0], dtype=np.int64)
            pts2d.append(s)
            n_pts += s.shape[0]
            chain_ids[side].append(ids)
            if kind == "seam":
                seam_samples[name] = ids
    boundary_pts = np.vstack(pts2d)

    loops: list[NDArray[np.int64]] = []
    for side in (0, 1):
        loop = []
        for ci in range(len(_CHAINS)):
            loop.append(np.array([ci], dtype=np.int64))
            loop.append(chain_ids[side][ci])
        loops.append(np.concatenate(loop))

    # ---- triangulate each panel with the boundary fixed
    interiors, panel_faces = [], []
    for side in (0, 1):
        poly = boundary_pts[loops[side]]
        inner, tri = _mesh_panel(poly, h)
        interiors.append(inner)
        panel_faces.append(tri)
    all2d = np.vstack([boundary_pts, *interiors])
    faces_list, sides = [], []
    offset = boundary_pts.shape[0]
    for side in (0, 1):
        nb = loops[side].shape[0]
        local_to_global = np.concatenate(
            [loops[side], offset + np.arange(interiors[side].shape[0], dtype=np.int64)]
        )
        offset += interiors[side].shape[0]
        f = local_to_global[panel_faces[side]]
        if side == 1:
            f = f[:, [0, 2, 1]]  # back faces wound the other way: normals towards +y
        faces_list.append(f)
        sides.append(np.full(f.shape[0], side, dtype=np.int8))
        _check_panel(
            panel_faces[side],
            nb,
            boundary_pts[loops[side]],
            np.vstack([boundary_pts[loops[side]], interiors[side]]),
            side,
        )
    faces = np.vstack(faces_list).astype(np.int64)
    face_side = np.concatenate(sides)

    # ---- 3D: seam vertices at y = 0, the rest at -gap/2 (front) or +gap/2 (back)
    y = np.zeros(all2d.shape[0])
    for side in (0, 1):
        used = np.unique(faces[face_side == side])
        y[used] += (-0.5 if side == 0 else 0.5) * PANEL_GAP
    vertices = np.column_stack([all2d[:, 0], y, all2d[:, 1]])

    # ---- texture atlas, UVs
    atlas, centres, ids = _marker_layout(size)
    uv_list, face_uv = [], np.empty_like(faces)
    t_off = 0
    for side in (0, 1):
        sel = face_side == side
        used = np.unique(faces[sel])
        uv_list.append(atlas.to_uv(all2d[used], side))
        remap = np.full(all2d.shape[0], -1, dtype=np.int64)
        remap[used] = t_off + np.arange(used.size)
        face_uv[sel] = remap[faces[sel]]
        t_off += used.size
    uv = np.vstack(uv_list)

    # ---- markers
    if len(centres[0]) == 0 or len(centres[1]) == 0:
        raise ClothfoldError("no marker fits on a panel (internal error)")
    texture = _render_texture(atlas, centres, ids)
    m_ids, m_faces, m_bary, m_pos, m_corners, m_verts = [], [], [], [], [], []
    half_m = 0.5 * _MARKER_PX
    corner_offsets = np.array(
        [[-half_m, -half_m], [half_m, -half_m], [half_m, half_m], [-half_m, half_m]]
    )
    for side in (0, 1):
        fidx = np.flatnonzero(face_side == side)
        c_xz = atlas.to_metric(centres[side], side)
        j, bary = _locate(c_xz, all2d, faces[fidx])
        fsel = fidx[j]
        pos = np.einsum("kj,kjd->kd", bary, vertices[faces[fsel]])
        cpix = (centres[side][:, None, :] + corner_offsets[None]).reshape(-1, 2)
        jc, bc = _locate(atlas.to_metric(cpix, side), all2d, faces[fidx])
        cpos = np.einsum("kj,kjd->kd", bc, vertices[faces[fidx[jc]]]).reshape(-1, 4, 3)
        side_verts = np.unique(faces[fidx])
        _, nn = cKDTree(vertices[side_verts]).query(pos)
        m_ids.extend(ids[side])
        m_faces.append(fsel)
        m_bary.append(bary)
        m_pos.append(pos)
        m_corners.append(cpos)
        m_verts.append(side_verts[nn])
    by_id = np.argsort(np.array(m_ids, dtype=np.int64), kind="stable")  # ascending ids
    m_ids = [m_ids[i] for i in by_id]
    marker_vertices_arr = np.concatenate(m_verts).astype(np.int64)[by_id]

    # ---- landmarks and openings
    shoulders = []
    for name, hps in (("left_shoulder", 5), ("right_shoulder", 6)):
        cand = seam_samples[name]
        if cand.size == 0:  # very coarse mesh: the shoulder point itself
            cand = np.array([4 if hps == 5 else 7], dtype=np.int64)
        d = np.linalg.norm(all2d[cand] - corners[hps], axis=1)
        shoulders.append(int(cand[np.argmin(np.abs(d - SHOULDER_GRASP_OFFSET))]))
    openings = {}
    for name, ci in (("neck", 5), ("hem", 11), ("left_sleeve", 2), ("right_sleeve", 8)):
        start, end = ci, (ci + 1) % len(_CHAINS)
        loop = np.concatenate([[start], chain_ids[0][ci], [end], chain_ids[1][ci][::-1]]).astype(
            np.int64
        )
        openings[name] = _readonly(loop)

    return TshirtMesh(
        vertices=_readonly(vertices),
        faces=_readonly(faces),
        uv=_readonly(uv),
        face_uv=_readonly(face_uv),
        texture=_readonly(texture),
        face_side=_readonly(face_side),
        marker_ids=_readonly(np.array(m_ids, dtype=np.int64)),
        marker_vertices={int(i): int(v) for i, v in zip(m_ids, marker_vertices_arr, strict=True)},
        marker_faces=_readonly(np.concatenate(m_faces).astype(np.int64)[by_id]),
        marker_barycentric=_readonly(np.vstack(m_bary)[by_id]),
        marker_positions=_readonly(np.vstack(m_pos)[by_id]),
        marker_corners=_readonly(np.concatenate(m_corners)[by_id]),
        marker_size=float(MARKER_SIZE),
        marker_dictionary=MARKER_DICTIONARY,
        shoulder_vertices=(shoulders[0], shoulders[1]),
        openings=openings,
        size=size,
        edge_length=h,
        panel_gap=PANEL_GAP,
    )


def _check_panel(
    tri: NDArray[np.int64], nb: int, poly: NDArray[np.float64], pts: NDArray[np.float64], side: int
) -> None:
    """Every boundary edge present once, no hole, no overlap, no sliver; else an internal error."""
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    uniq, counts = np.unique(e, axis=0, return_counts=True)
    loop_e = np.sort(np.column_stack([np.arange(nb), (np.arange(nb) + 1) % nb]), axis=1)
    single = {tuple(x) for x in uniq[counts == 1].tolist()}
    ok = single == {tuple(x) for x in loop_e.tolist()} and counts.max() <= 2
    x, z = poly[:, 0], poly[:, 1]
    poly_area = 0.5 * abs(float(np.dot(x, np.roll(z, -1)) - np.dot(z, np.roll(x, -1))))
    p = pts[tri]
    area = 0.5 * np.abs(
        (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
        - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])
    )
    ok = ok and abs(float(area.sum()) - poly_area) < 1e-9 * max(poly_area, 1.0)
    q = triangle_quality(pts, tri)
    if not ok or q.min() < MIN_TRIANGLE_QUALITY:
        raise ClothfoldError(
            f"meshing the {'front' if side == 0 else 'back'} panel failed (min quality "
            f"{q.min():.3f}); try another edge_length"
        )


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------


def write_tshirt_mesh(mesh: TshirtMesh, directory: str | Path) -> Path:
    """Write the mesh as OBJ (with ``vt`` and ``f v/vt``), texture PNG and metadata JSON.

    Parameters
    ----------
    mesh : TshirtMesh
        The mesh to write.
    directory : str or Path
        Output directory (created if needed). Files: :data:`OBJ_FILENAME`,
        :data:`TEXTURE_FILENAME`, :data:`METADATA_FILENAME`.

    Returns
    -------
    Path
        The directory.

    Raises
    ------
    InvalidInputError
        If ``mesh`` is not a :class:`TshirtMesh` or ``directory`` is not a path to a directory.
    """
    if not isinstance(mesh, TshirtMesh):
        raise InvalidInputError(f"mesh: expected a TshirtMesh, got {type(mesh).__name__}")
    if not isinstance(directory, str | PathLike):
        raise InvalidInputError(
            f"directory: expected a str or path, got {type(directory).__name__}"
        )
    out = Path(directory)
    if out.exists() and not out.is_dir():
        raise InvalidInputError(f"directory: expected a directory, got the file {str(out)!r}")
    out.mkdir(parents=True, exist_ok=True)
    lines = [
        f"# clothfold T-shirt, size {mesh.size}, edge length {mesh.edge_length!r} m, "
        f"format {FORMAT_VERSION}",
        f"# {mesh.n_vertices} vertices, {mesh.n_faces} faces; texture {TEXTURE_FILENAME}",
    ]
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in mesh.vertices.tolist()]
    lines += [f"vt {u!r} {v!r}" for u, v in mesh.uv.tolist()]
    f1, t1 = (mesh.faces + 1).tolist(), (mesh.face_uv + 1).tolist()
    lines += [
        f"f {a}/{ta} {b}/{tb} {c}/{tc}" for (a, b, c), (ta, tb, tc) in zip(f1, t1, strict=True)
    ]
    (out / OBJ_FILENAME).write_text("\n".join(lines) + "\n", encoding="ascii")
    bgr = cv2.cvtColor(np.ascontiguousarray(mesh.texture), cv2.COLOR_RGB2BGR)
    if not cv2.imwrite(str(out / TEXTURE_FILENAME), bgr, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise ClothfoldError(f"could not write {out / TEXTURE_FILENAME}")
    meta = {
        "format_version": FORMAT_VERSION,
        "generator": "python -m clothfold.garment",
        "size": mesh.size,
        "edge_length": mesh.edge_length,
        "panel_gap": mesh.panel_gap,
        "n_vertices": mesh.n_vertices,
        "n_faces": mesh.n_faces,
        "frame": "upright in x-z, z up, wearer's left at +x, front panel at y < 0",
        "texture": {
            "file": TEXTURE_FILENAME,
            "width": int(mesh.texture.shape[1]),
            "height": int(mesh.texture.shape[0]),
            "resolution_px_per_m": TEXTURE_RESOLUTION,
            "layout": "front u in [0, 0.5], back u in [0.5, 1] mirrored in x; pixel y = (1-v)*H",
        },
        "marker_dictionary": mesh.marker_dictionary,
        "marker_size": mesh.marker_size,
        "markers": [
            {
                "id": int(mid),
                "side": int(mesh.face_side[f]),
                "vertex": int(mesh.marker_vertices[int(mid)]),
                "face": int(f),
                "barycentric": b,
                "position": p,
                "corners": c,
            }
            for mid, f, b, p, c in zip(
                mesh.marker_ids.tolist(),
                mesh.marker_faces.tolist(),
                mesh.marker_barycentric.tolist(),
                mesh.marker_positions.tolist(),
                mesh.marker_corners.tolist(),
                strict=True,
            )
        ],
        "shoulder_vertices": list(mesh.shoulder_vertices),
        "openings": {k: v.tolist() for k, v in mesh.openings.items()},
        "face_side": mesh.face_side.tolist(),
    }
    (out / METADATA_FILENAME).write_text(json.dumps(meta, indent=1) + "\n", encoding="ascii")
    return out


def _parse_obj(
    text: str,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]]:
    v, vt, f, ft = [], [], [], []
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            v.append([float(x) for x in parts[1:4]])
        elif parts[0] == "vt":
            vt.append([float(x) for x in parts[1:3]])
        elif parts[0] == "f":
            if len(parts) != 4:
                raise InvalidInputError(
                    f"OBJ: expected triangles, got a face with {len(parts) - 1} corners"
                )
            corner = [p.split("/") for p in parts[1:]]
            f.append([int(c[0]) - 1 for c in corner])
            ft.append([int(c[1]) - 1 if len(c) > 1 and c[1] else -1 for c in corner])
    return (
        np.array(v, dtype=np.float64).reshape(-1, 3),
        np.array(vt, dtype=np.float64).reshape(-1, 2),
        np.array(f, dtype=np.int64).reshape(-1, 3),
        np.array(ft, dtype=np.int64).reshape(-1, 3),
    )


def read_tshirt_mesh(directory: str | Path | Any) -> TshirtMesh:
    """Read a mesh written by :func:`write_tshirt_mesh`.

    Parameters
    ----------
    directory : str, Path or importlib Traversable
        Directory holding :data:`OBJ_FILENAME`, :data:`TEXTURE_FILENAME` and
        :data:`METADATA_FILENAME`.

    Returns
    -------
    TshirtMesh
        The mesh, vertex order as in the OBJ.

    Raises
    ------
    InvalidInputError
        If a file is missing, has another format version or is inconsistent.
    """
    if isinstance(directory, str | PathLike):
        d: Any = Path(directory)
    elif hasattr(directory, "joinpath") and hasattr(directory, "is_file"):
        d = directory
    else:
        raise InvalidInputError(
            f"directory: expected a str, path or Traversable, got {type(directory).__name__}"
        )
    files = {n: d.joinpath(n) for n in (OBJ_FILENAME, TEXTURE_FILENAME, METADATA_FILENAME)}
    missing = [n for n, p in files.items() if not p.is_file()]
    if missing:
        raise InvalidInputError(
            f"directory: expected the files {sorted(files)} in {str(d)!r}, missing {missing}"
        )
    meta = json.loads(files[METADATA_FILENAME].read_text(encoding="ascii"))
    if meta.get("format_version") != FORMAT_VERSION:
        raise InvalidInputError(
            f"directory: expected format_version {FORMAT_VERSION}, "
            f"got {meta.get('format_version')!r}"
        )
    v, vt, f, ft = _parse_obj(files[OBJ_FILENAME].read_text(encoding="ascii"))
    if f.size == 0 or np.any(ft < 0) or f.min() < 0 or f.max() >= len(v) or ft.max() >= len(vt):
        raise InvalidInputError(
            f"directory: {OBJ_FILENAME} needs triangles with v/vt indices in range, got "
            f"{len(f)} faces over {len(v)} vertices and {len(vt)} texture coordinates"
        )
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(vt))):
        raise InvalidInputError(f"directory: {OBJ_FILENAME} contains NaN or infinite values")
    png = np.frombuffer(files[TEXTURE_FILENAME].read_bytes(), dtype=np.uint8)
    bgr = cv2.imdecode(png, cv2.IMREAD_COLOR)
    if bgr is None:
        raise InvalidInputError(f"directory: cannot decode {TEXTURE_FILENAME}")
    texture = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    markers = meta["markers"]
    face_side = np.array(meta["face_side"], dtype=np.int8)
    if face_side.shape != (len(f),):
        raise InvalidInputError(
            f"directory: face_side has {face_side.size} entries for {len(f)} faces"
        )
    ids = np.array([m["id"] for m in markers], dtype=np.int64)
    refs = {
        "marker vertex": ([m["vertex"] for m in markers], len(v)),
        "marker face": ([m["face"] for m in markers], len(f)),
        "shoulder vertex": (meta["shoulder_vertices"], len(v)),
        **{f"opening {k!r}": (val, len(v)) for k, val in meta["openings"].items()},
    }
    for what, (idx, upper) in refs.items():
        arr = np.asarray(idx, dtype=np.int64)
        if arr.size and (arr.min() < 0 or arr.max() >= upper):
            raise InvalidInputError(
                f"directory: {METADATA_FILENAME}: {what} index out of range [0, {upper}), "
                f"got [{int(arr.min())}, {int(arr.max())}]"
            )
    if np.any(np.diff(ids) <= 0):
        raise InvalidInputError(f"directory: {METADATA_FILENAME}: marker ids must be ascending")
    return TshirtMesh(
        vertices=_readonly(v),
        faces=_readonly(f),
        uv=_readonly(vt),
        face_uv=_readonly(ft),
        texture=_readonly(texture),
        face_side=_readonly(face_side),
        marker_ids=_readonly(ids),
        marker_vertices={int(m["id"]): int(m["vertex"]) for m in markers},
        marker_faces=_readonly(np.array([m["face"] for m in markers], dtype=np.int64)),
        marker_barycentric=_readonly(
            np.array([m["barycentric"] for m in markers], dtype=np.float64).reshape(-1, 3)
        ),
        marker_positions=_readonly(
            np.array([m["position"] for m in markers], dtype=np.float64).reshape(-1, 3)
        ),
        marker_corners=_readonly(
            np.array([m["corners"] for m in markers], dtype=np.float64).reshape(-1, 4, 3)
        ),
        marker_size=float(meta["marker_size"]),
        marker_dictionary=str(meta["marker_dictionary"]),
        shoulder_vertices=(int(meta["shoulder_vertices"][0]), int(meta["shoulder_vertices"][1])),
        openings={
            k: _readonly(np.array(val, dtype=np.int64)) for k, val in meta["openings"].items()
        },
        size=str(meta["size"]),
        edge_length=float(meta["edge_length"]),
        panel_gap=float(meta["panel_gap"]),
    )


def tshirt_mesh_path() -> Path:
    """Directory of the packaged default mesh (OBJ, PNG, JSON), for handing to MuJoCo.

    Looks for the wheel's package data ``clothfold/data/tshirt_mesh`` first, then for the
    repository's ``data/tshirt_mesh`` (editable install or source checkout).

    Raises
    ------
    ClothfoldError
        If neither exists.
    """
    candidates = [d / "tshirt_mesh" for d in data_dirs()]
    for c in candidates:
        if (c / OBJ_FILENAME).is_file() and (c / METADATA_FILENAME).is_file():
            return c
    raise ClothfoldError(
        "packaged T-shirt mesh not found (looked in "
        + ", ".join(str(c) for c in candidates)
        + "); regenerate it with `python -m clothfold.garment --out data/tshirt_mesh`"
    )


@functools.lru_cache(maxsize=1)
def load_tshirt_mesh() -> TshirtMesh:
    """The packaged default T-shirt (size M, :data:`DEFAULT_EDGE_LENGTH`), cached.

    Returns
    -------
    TshirtMesh
        The same (immutable) object on every call.
    """
    return read_tshirt_mesh(tshirt_mesh_path())


def _main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m clothfold.garment",
        description="Generate the T-shirt mesh, texture and metadata (clothfold.garment).",
    )
    parser.add_argument("--out", required=True, help="output directory, e.g. data/tshirt_mesh")
    parser.add_argument("--size", default=DEFAULT_SIZE, choices=TSHIRT_SIZES)
    parser.add_argument("--edge-length", type=float, default=DEFAULT_EDGE_LENGTH, help="[m]")
    args = parser.parse_args(argv)
    mesh = build_tshirt_mesh(args.size, args.edge_length)
    out = write_tshirt_mesh(mesh, args.out)
    sides = mesh.marker_sides
    print(
        json.dumps(
            {
                "out": str(out),
                "size": mesh.size,
                "edge_length": mesh.edge_length,
                "n_vertices": mesh.n_vertices,
                "n_faces": mesh.n_faces,
                "markers_front": int(np.sum(sides == 0)),
                "markers_back": int(np.sum(sides == 1)),
                "marker_size": mesh.marker_size,
                "texture": list(mesh.texture.shape),
                "min_quality": float(triangle_quality(mesh.vertices, mesh.faces).min()),
            }
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
