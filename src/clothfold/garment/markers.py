"""The printed markers and the texture atlas of the T-shirt (paper Sec. IV-A, Fig. 2).

The paper prints ARToolKitPlus markers [9, 10] on its shirt; clothfold prints their OpenCV
equivalent, ArUco markers of :data:`MARKER_DICTIONARY`, with a white quiet zone on a light cloth
colour: a regular grid per panel (front ids from 0, back ids from :data:`BACK_MARKER_ID_OFFSET`)
and one marker next to each shoulder grasp point, front and back (:data:`SHOULDER_MARKER_IDS`).

The texture atlas holds the front panel in ``u ∈ [0, 0.5]`` and the back panel, mirrored in x so
that its markers read correctly from behind, in ``u ∈ [0.5, 1]``; image row 0 is ``v = 1`` (pixel
``y = (1 − v) · H``). The layout is computed from the exact outline, not from the mesh, so it does
not depend on the mesh resolution.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import as_array, as_points
from clothfold.errors import ClothfoldError, InvalidInputError

from .mesh import TshirtMesh, readonly
from .shape import outline_corners, panel_outline, shoulder_points, tshirt_dimensions

__all__ = [
    "MARKER_DICTIONARY",
    "TEXTURE_RESOLUTION",
    "MARKER_SIZE",
    "MARKER_QUIET_ZONE",
    "BACK_MARKER_ID_OFFSET",
    "SHOULDER_MARKER_IDS",
    "CLOTH_COLOR",
    "TextureAtlas",
    "marker_layout",
    "marker_corner_pixels",
    "render_texture",
    "locate_in_faces",
    "marker_square_points",
]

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
:func:`marker_layout`): the grid leaves the shoulder parts bare, and without them no grasp point
near a shoulder could be identified (distances in ``docs/garment.md``)."""

CLOTH_COLOR: tuple[int, int, int] = (188, 206, 230)
"""RGB colour of the cloth between the markers: a light blue, distinguishable from the white quiet
zones and the table, light enough that the markers keep their contrast."""

_MARKER_EDGE_CLEARANCE = 0.01  # printed quiet zone at least this far inside the outline [m]
_MARKER_GAP = 0.01  # cloth-coloured gap between neighbouring quiet zones [m]
_SHOULDER_MARKER_CLEARANCE = 0.002  # shoulder markers: quiet zone this far inside the outline [m]
_SHOULDER_MARKER_SEARCH = 0.12  # shoulder markers: search radius around the grasp point [m]


@dataclass(frozen=True, slots=True)
class TextureAtlas:
    """Pixel layout of the texture atlas (continuous pixel coordinates, (0, 0) = image corner).

    The front panel fills the left half, the back panel (mirrored in x) the right half; each
    panel's bounding box is symmetric about ``x = 0`` and has ``margin`` pixels of cloth colour
    around it. Scale: :data:`TEXTURE_RESOLUTION`.
    """

    half_px: int
    """Half-width of a panel's bounding box [px]."""
    top_px: int
    """Height of a panel's bounding box [px]."""
    margin: int
    """Cloth-coloured margin around each panel [px]."""

    @property
    def panel_w(self) -> int:
        """Width of one panel's half of the atlas [px]."""
        return 2 * self.half_px + 2 * self.margin

    @property
    def width(self) -> int:
        """Atlas width [px]."""
        return 2 * self.panel_w

    @property
    def height(self) -> int:
        """Atlas height [px]."""
        return self.top_px + 2 * self.margin

    def to_pixel(self, xz: NDArray[np.float64], side: int) -> NDArray[np.float64]:
        """Atlas pixels (N, 2) of rest-shape points ``xz`` (N, 2) [m] on panel ``side``."""
        r = TEXTURE_RESOLUTION
        px = self.margin + self.half_px + xz[:, 0] * r
        if side == 1:
            px = self.panel_w + self.margin + self.half_px - xz[:, 0] * r
        py = self.margin + self.top_px - xz[:, 1] * r
        return np.column_stack([px, py])

    def to_metric(self, pix: NDArray[np.float64], side: int) -> NDArray[np.float64]:
        """Rest-shape points (x, z) [m] of atlas pixels ``pix`` (N, 2) on panel ``side``."""
        r = TEXTURE_RESOLUTION
        x = (pix[:, 0] - self.margin - self.half_px) / r
        if side == 1:
            x = (self.panel_w + self.margin + self.half_px - pix[:, 0]) / r
        z = (self.margin + self.top_px - pix[:, 1]) / r
        return np.column_stack([x, z])

    def to_uv(self, xz: NDArray[np.float64], side: int) -> NDArray[np.float64]:
        """Texture coordinates (N, 2) of rest-shape points ``xz`` (N, 2) [m] on panel ``side``."""
        p = self.to_pixel(xz, side)
        return np.column_stack([p[:, 0] / self.width, 1.0 - p[:, 1] / self.height])


def _fit_mask(
    atlas: TextureAtlas,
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
def marker_layout(
    size: str,
) -> tuple[
    TextureAtlas, tuple[NDArray[np.float64], NDArray[np.float64]], tuple[list[int], list[int]]
]:
    """Texture atlas layout, marker centres (atlas pixels) and ids of the front and back panels.

    A regular square grid, symmetric about the centre line, at the densest pitch (quiet zone +
    ``_MARKER_GAP``) that keeps at most 50 markers per side; of the candidate grid offsets the one
    with the most markers wins. Markers are placed only where the whole quiet zone lies at least
    ``_MARKER_EDGE_CLEARANCE`` inside the exact outline, so the layout does not depend on the mesh
    resolution. Centres sit on integer pixels, so every cell of the printed marker is whole pixels.

    Then one shoulder marker per shoulder and side (:data:`SHOULDER_MARKER_IDS`): the integer
    centre nearest to the shoulder grasp point (:func:`shoulder_points`) whose quiet zone lies
    ``_SHOULDER_MARKER_CLEARANCE`` inside the outline and does not overlap any grid marker's
    quiet zone (quiet zones may touch: each keeps its own one-cell margin); where the grid leaves
    no room near the shoulder, the grid markers in the way are dropped (:func:`_shoulder_centre`).

    Parameters
    ----------
    size : {"S", "M", "L", "XL"}
        T-shirt size.

    Returns
    -------
    atlas : TextureAtlas
        The atlas layout.
    centres : tuple of two (K_side, 2) float64
        Front and back marker centres [atlas px], read-only; cached per size.
    ids : tuple of two list of int
        The markers' ids, in the order of ``centres``.
    """
    dims = tshirt_dimensions(size)
    corners = outline_corners(dims)
    half_px = math.ceil(float(np.max(np.abs(corners[:, 0]))) * TEXTURE_RESOLUTION)
    top_px = math.ceil(dims.body_length * TEXTURE_RESOLUTION)
    atlas = TextureAtlas(half_px=half_px, top_px=top_px, margin=_ATLAS_MARGIN_PX)
    integrals = [_fit_mask(atlas, panel_outline(dims, side), side) for side in (0, 1)]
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
    shoulders = shoulder_points(dims)
    for side, cand in enumerate(best):
        order = np.lexsort((cand[:, 0], cand[:, 1]))  # rows top to bottom, then left to right
        grid = cand[order]
        strict = _fit_mask(atlas, panel_outline(dims, side), side, _SHOULDER_MARKER_CLEARANCE)
        extra = []
        for p in shoulders:
            centre, keep = _shoulder_centre(atlas, p, side, strict, grid)
            grid = grid[keep]
            extra.append(centre[None])
        out.append(readonly(np.vstack([grid, *extra]).astype(np.float64)))
        first = 0 if side == 0 else BACK_MARKER_ID_OFFSET
        ids.append(
            list(range(first, first + len(grid))) + list(SHOULDER_MARKER_IDS[2 * side :][:2])
        )
    return atlas, (out[0], out[1]), (ids[0], ids[1])


def _shoulder_centre(
    atlas: TextureAtlas,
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


def marker_corner_pixels(centres: ArrayLike) -> NDArray[np.float64]:
    """Atlas pixels of the black-square corners of markers centred at ``centres`` (K, 2).

    Returns a (4 K, 2) array, four rows per marker in OpenCV ArUco order (top-left, top-right,
    bottom-right, bottom-left as the printed marker reads in the atlas).
    """
    c = as_points(centres, "centres", dim=2, min_len=0)
    half_m = 0.5 * _MARKER_PX
    corner_offsets = np.array(
        [[-half_m, -half_m], [half_m, -half_m], [half_m, half_m], [-half_m, half_m]]
    )
    return (c[:, None, :] + corner_offsets[None]).reshape(-1, 2)


def render_texture(
    atlas: TextureAtlas,
    centres: Sequence[NDArray[np.float64]],
    ids: Sequence[Sequence[int]],
) -> NDArray[np.uint8]:
    """The RGB atlas: cloth colour, white quiet zones, black ArUco markers.

    Parameters
    ----------
    atlas : TextureAtlas
        The layout.
    centres : tuple of two (K_side, 2) array of float
        Front and back marker centres [atlas px] (integers, see :func:`marker_layout`).
    ids : two sequences of int
        The markers' ids, in the order of ``centres``.

    Returns
    -------
    (H, W, 3) uint8
        The RGB texture; row 0 is ``v = 1``.
    """
    if not isinstance(atlas, TextureAtlas):
        raise InvalidInputError(f"atlas: expected a TextureAtlas, got {type(atlas).__name__}")
    if len(centres) != 2 or len(ids) != 2:
        raise InvalidInputError(
            f"centres, ids: expected one entry per side (2), got {len(centres)} and {len(ids)}"
        )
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


def locate_in_faces(
    points: ArrayLike, verts2d: ArrayLike, faces: ArrayLike
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Face containing each 2D point (among ``faces``) and its barycentric coordinates.

    Parameters
    ----------
    points : (K, 2) array_like of float
        Points in the plane of ``verts2d`` [m].
    verts2d : (V, 2) array_like of float
        Vertex positions [m].
    faces : (F, 3) array_like of int
        Candidate triangles.

    Returns
    -------
    face : (K,) int64
        Row of ``faces`` containing each point (the one it lies deepest inside).
    barycentric : (K, 3) float64
        The point's barycentric coordinates in that face.

    Raises
    ------
    ClothfoldError
        If a point lies outside every face (an internal error of the marker layout).
    """
    pts = as_points(points, "points", dim=2, min_len=0)
    v2 = as_points(verts2d, "verts2d", dim=2, min_len=3)
    fc = as_array(faces, "faces", (None, 3), dtype=np.int64, min_len=1)
    if fc.min() < 0 or fc.max() >= v2.shape[0]:
        raise InvalidInputError(f"faces: expected indices in [0, {v2.shape[0]}), got {fc.max()}")
    p = v2[fc]  # (F, 3, 2)
    a, b, c = p[:, 0], p[:, 1], p[:, 2]
    v0, v1 = b - a, c - a
    den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]  # (F,)
    w = pts[:, None, :] - a[None]  # (K, F, 2)
    l1 = (w[..., 0] * v1[None, :, 1] - w[..., 1] * v1[None, :, 0]) / den
    l2 = (v0[None, :, 0] * w[..., 1] - v0[None, :, 1] * w[..., 0]) / den
    bary = np.stack([1.0 - l1 - l2, l1, l2], axis=-1)  # (K, F, 3)
    score = bary.min(axis=-1)
    j = np.argmax(score, axis=1)
    rows = np.arange(pts.shape[0])
    if np.any(score[rows, j] < -1e-9):
        raise ClothfoldError("a marker point lies outside its panel (internal error)")
    return j.astype(np.int64), bary[rows, j]


def marker_square_points(mesh: TshirtMesh) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Nine points of every printed marker square as (face, barycentric) on ``mesh``.

    Per marker, in the order of :attr:`TshirtMesh.marker_ids`: the corners, the edge midpoints
    and the centre of its black square (row by row, ``z`` then ``x`` ascending in the flat panel),
    each located among the faces of the marker's side. The squares are axis-aligned in the
    panels' x–z plane, :data:`MARKER_SIZE` wide.

    Returns
    -------
    faces : (9 K,) int64
        Face of each point.
    barycentric : (9 K, 3) float64
        Its barycentric coordinates.
    """
    if not isinstance(mesh, TshirtMesh):
        raise InvalidInputError(f"mesh: expected a TshirtMesh, got {type(mesh).__name__}")
    h = 0.5 * float(mesh.marker_size)
    offs = np.array([(dx, dz) for dz in (-h, 0.0, h) for dx in (-h, 0.0, h)])  # (9, 2)
    V = np.asarray(mesh.vertices)[:, [0, 2]]
    F = np.asarray(mesh.faces)
    side_of_face = np.asarray(mesh.face_side)
    centres = np.asarray(mesh.marker_positions)[:, [0, 2]]
    sides = side_of_face[np.asarray(mesh.marker_faces)]
    faces = np.empty(len(centres) * 9, dtype=np.int64)
    bary = np.empty((len(centres) * 9, 3))
    for side in np.unique(sides):
        cand = np.flatnonzero(side_of_face == side)
        rows = np.flatnonzero(sides == side)
        pts = (centres[rows, None, :] + offs[None]).reshape(-1, 2)
        j, b = locate_in_faces(pts, V, F[cand])
        out = (rows[:, None] * 9 + np.arange(9)).ravel()
        faces[out], bary[out] = cand[j], b
    return faces, bary
