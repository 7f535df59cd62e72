"""Building the sewn two-panel T-shirt mesh (paper Sec. IV-A, Fig. 2; an extension).

The paper builds its mesh from photographs of the flat shirt and annotates the openings by hand;
clothfold generates it: two flat panels, front and back, cut from the same outline (except for the
neckline, which is deeper on the front), sewn together at the side, underarm, sleeve-top and
shoulder seams and left open at the neck, the hem and the two cuffs. The result is one connected,
manifold, consistently wound surface with four boundary loops, ready for MuJoCo's
``flexcomp type="mesh" dim="2"``.

Rest frame (``docs/conventions.md``): the shirt stands upright in the x–z plane, z up (neck at the
top, hem at ``z = 0``), x across with the wearer's left at +x; the front panel lies at
``y = -panel_gap / 2``, the back panel at ``y = +panel_gap / 2`` and the seam vertices at ``y = 0``.
Face normals point out of the shirt (front faces towards −y, back faces towards +y).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from clothfold._validation import check_positive
from clothfold.errors import ClothfoldError, InvalidInputError

from .markers import (
    MARKER_DICTIONARY,
    MARKER_SIZE,
    locate_in_faces,
    marker_corner_pixels,
    marker_layout,
    render_texture,
)
from .mesh import TshirtMesh, readonly
from .meshing import (
    DEFAULT_EDGE_LENGTH,
    MAX_EDGE_LENGTH,
    MIN_EDGE_LENGTH,
    check_panel,
    mesh_panel,
    sample_curve,
    sample_line,
)
from .shape import (
    DEFAULT_SIZE,
    OUTLINE_CHAINS,
    SHOULDER_GRASP_OFFSET,
    check_size,
    neck_curve,
    outline_corners,
    tshirt_dimensions,
)

__all__ = ["PANEL_GAP", "build_tshirt_mesh"]

PANEL_GAP = 0.016
"""Distance between the flat front and back panels [m]: front at ``y = -0.008``, back at
``y = +0.008``, more than two flex radii (2 × 4 mm) so nothing self-collides at rest."""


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
        default :data:`DEFAULT_EDGE_LENGTH`.

    Returns
    -------
    TshirtMesh
        The flat shirt in its rest frame (module docstring). Deterministic (no randomness): the
        same arguments give a bit-identical mesh.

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
    check_size(size)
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
    corners = outline_corners(dims)
    necks = (neck_curve(dims, dims.front_neck_drop), neck_curve(dims, dims.back_neck_drop))

    # ---- boundary points: corners and seam samples shared, opening samples per panel
    pts2d: list[NDArray[np.float64]] = [corners]
    n_pts = corners.shape[0]
    chain_ids: list[list[NDArray[np.int64]]] = [[], []]  # per side, per chain: interior sample ids
    seam_samples: dict[str, NDArray[np.int64]] = {}
    for side in (0, 1):
        for ci, (name, kind) in enumerate(OUTLINE_CHAINS):
            a, b = corners[ci], corners[(ci + 1) % len(corners)]
            if kind == "seam" and side == 1:
                chain_ids[1].append(seam_samples[name])
                continue
            s = sample_curve(necks[side], h) if name == "neck" else sample_line(a, b, h)
            sample_ids = np.arange(n_pts, n_pts + s.shape[0], dtype=np.int64)
            pts2d.append(s)
            n_pts += s.shape[0]
            chain_ids[side].append(sample_ids)
            if kind == "seam":
                seam_samples[name] = sample_ids
    boundary_pts = np.vstack(pts2d)

    loops: list[NDArray[np.int64]] = []
    for side in (0, 1):
        loop = []
        for ci in range(len(OUTLINE_CHAINS)):
            loop.append(np.array([ci], dtype=np.int64))
            loop.append(chain_ids[side][ci])
        loops.append(np.concatenate(loop))

    # ---- triangulate each panel with the boundary fixed
    interiors, panel_faces = [], []
    for side in (0, 1):
        poly = boundary_pts[loops[side]]
        inner, tri = mesh_panel(poly, h)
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
        check_panel(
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
    atlas, centres, ids = marker_layout(size)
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
    texture = render_texture(atlas, centres, ids)
    m_ids, m_faces, m_bary, m_pos, m_corners, m_verts = [], [], [], [], [], []
    for side in (0, 1):
        fidx = np.flatnonzero(face_side == side)
        c_xz = atlas.to_metric(centres[side], side)
        j, bary = locate_in_faces(c_xz, all2d, faces[fidx])
        fsel = fidx[j]
        pos = np.einsum("kj,kjd->kd", bary, vertices[faces[fsel]])
        cpix = marker_corner_pixels(centres[side])
        jc, bc = locate_in_faces(atlas.to_metric(cpix, side), all2d, faces[fidx])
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
        start, end = ci, (ci + 1) % len(OUTLINE_CHAINS)
        ring = np.concatenate([[start], chain_ids[0][ci], [end], chain_ids[1][ci][::-1]]).astype(
            np.int64
        )
        openings[name] = readonly(ring)

    return TshirtMesh(
        vertices=readonly(vertices),
        faces=readonly(faces),
        uv=readonly(uv),
        face_uv=readonly(face_uv),
        texture=readonly(texture),
        face_side=readonly(face_side),
        marker_ids=readonly(np.array(m_ids, dtype=np.int64)),
        marker_vertices={int(i): int(v) for i, v in zip(m_ids, marker_vertices_arr, strict=True)},
        marker_faces=readonly(np.concatenate(m_faces).astype(np.int64)[by_id]),
        marker_barycentric=readonly(np.vstack(m_bary)[by_id]),
        marker_positions=readonly(np.vstack(m_pos)[by_id]),
        marker_corners=readonly(np.concatenate(m_corners)[by_id]),
        marker_size=float(MARKER_SIZE),
        marker_dictionary=MARKER_DICTIONARY,
        shoulder_vertices=(shoulders[0], shoulders[1]),
        openings=openings,
        size=size,
        edge_length=h,
        panel_gap=PANEL_GAP,
    )
