import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from clothfold.errors import InvalidInputError
from clothfold.garment import (
    BACK_MARKER_ID_OFFSET,
    CLOTH_COLOR,
    DEFAULT_EDGE_LENGTH,
    FORMAT_VERSION,
    MARKER_DICTIONARY,
    METADATA_FILENAME,
    MIN_TRIANGLE_QUALITY,
    OBJ_FILENAME,
    PANEL_GAP,
    SHOULDER_GRASP_OFFSET,
    SHOULDER_MARKER_IDS,
    SIZE_CHART,
    TEXTURE_FILENAME,
    TEXTURE_RESOLUTION,
    TshirtMesh,
    build_tshirt_mesh,
    load_tshirt_mesh,
    read_tshirt_mesh,
    triangle_quality,
    tshirt_dimensions,
    tshirt_mesh_path,
    write_tshirt_mesh,
)

FLEX_RADIUS = 0.004


@pytest.fixture(scope="module")
def mesh() -> TshirtMesh:
    return build_tshirt_mesh()


@pytest.fixture(scope="module")
def fine() -> TshirtMesh:
    return build_tshirt_mesh("M", 0.02)


# ---------------------------------------------------------------- helpers (independent of garment)


def boundary_loops(faces):
    """Boundary loops as vertex sequences following the faces' boundary half-edges."""
    he = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    pairs = {tuple(e) for e in he.tolist()}
    nxt = {}
    for a, b in he.tolist():
        if (b, a) not in pairs:
            assert a not in nxt, "boundary vertex with two outgoing boundary edges"
            nxt[a] = b
    loops, seen = [], set()
    for start in sorted(nxt):
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen:
            seen.add(v)
            loop.append(v)
            v = nxt[v]
        assert v == start
        loops.append(loop)
    return loops


def same_cycle(a, b):
    a, b = list(a), list(b)
    if len(a) != len(b) or b[0] not in a:
        return False
    i = a.index(b[0])
    return a[i:] + a[:i] == b


def check_topology(m: TshirtMesh):
    V, F = m.vertices, m.faces
    assert V.dtype == np.float64 and V.shape[1] == 3
    assert F.dtype == np.int64 and F.shape[1] == 3
    assert np.array_equal(np.unique(F), np.arange(len(V))), "every vertex is used"
    # one connected component
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    adj = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(len(V), len(V)))
    assert connected_components(adj, directed=False)[0] == 1
    # manifold edges, consistent winding: each directed half-edge once, each edge <= 2 faces
    assert len({tuple(x) for x in e.tolist()}) == len(e)
    und, counts = np.unique(np.sort(e, axis=1), axis=0, return_counts=True)
    assert counts.max() == 2
    assert m.to_trimesh().is_winding_consistent
    # genus 0 with 4 holes: Euler characteristic 2 - 4
    assert len(V) - len(und) + len(F) == -2
    # outward normals: front towards -y, back towards +y
    p = V[F]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert np.all(n[m.face_side == 0, 1] < 0) and np.all(n[m.face_side == 1, 1] > 0)
    # exactly four boundary loops, equal to the openings (same cyclic order)
    loops = boundary_loops(F)
    assert len(loops) == 4
    assert sorted(m.openings) == ["hem", "left_sleeve", "neck", "right_sleeve"]
    for name, opening in m.openings.items():
        assert sum(same_cycle(lp, opening.tolist()) for lp in loops) == 1, name
    # quality, near-uniform edges
    q = triangle_quality(V, F)
    assert q.min() >= MIN_TRIANGLE_QUALITY
    assert q.min() > 0.5
    lengths = np.linalg.norm(V[und[:, 0]] - V[und[:, 1]], axis=1)
    assert abs(np.median(lengths) / m.edge_length - 1) < 0.2


# ---------------------------------------------------------------- packaged default


def test_fresh_build_equals_packaged_files(mesh):
    pkg = load_tshirt_mesh()
    assert pkg.vertices.shape == mesh.vertices.shape
    np.testing.assert_allclose(pkg.vertices, mesh.vertices, rtol=0, atol=1e-9)
    assert np.array_equal(pkg.faces, mesh.faces)
    np.testing.assert_allclose(pkg.uv, mesh.uv, rtol=0, atol=1e-12)
    assert np.array_equal(pkg.face_uv, mesh.face_uv)
    assert np.array_equal(pkg.texture, mesh.texture)
    assert np.array_equal(pkg.face_side, mesh.face_side)
    assert np.array_equal(pkg.marker_ids, mesh.marker_ids)
    assert pkg.marker_vertices == mesh.marker_vertices
    assert np.array_equal(pkg.marker_faces, mesh.marker_faces)
    np.testing.assert_allclose(pkg.marker_barycentric, mesh.marker_barycentric, atol=1e-12)
    np.testing.assert_allclose(pkg.marker_positions, mesh.marker_positions, atol=1e-9)
    np.testing.assert_allclose(pkg.marker_corners, mesh.marker_corners, atol=1e-9)
    assert pkg.shoulder_vertices == mesh.shoulder_vertices
    assert pkg.openings.keys() == mesh.openings.keys()
    for k in mesh.openings:
        assert np.array_equal(pkg.openings[k], mesh.openings[k])
    assert (pkg.size, pkg.edge_length, pkg.panel_gap) == ("M", DEFAULT_EDGE_LENGTH, PANEL_GAP)
    assert (pkg.marker_size, pkg.marker_dictionary) == (mesh.marker_size, mesh.marker_dictionary)
    meta = json.loads((tshirt_mesh_path() / METADATA_FILENAME).read_text())
    assert meta["format_version"] == FORMAT_VERSION
    assert meta["n_vertices"] == mesh.n_vertices and meta["n_faces"] == mesh.n_faces


def test_default_resolution_fits_the_simulator(mesh):
    assert 450 <= mesh.n_vertices <= 550


def test_build_is_deterministic(mesh):
    again = build_tshirt_mesh()
    assert np.array_equal(again.vertices, mesh.vertices)
    assert np.array_equal(again.faces, mesh.faces)
    assert np.array_equal(again.uv, mesh.uv)
    assert np.array_equal(again.texture, mesh.texture)


def test_load_is_cached_and_immutable():
    a = load_tshirt_mesh()
    assert a is load_tshirt_mesh()
    with pytest.raises(ValueError, match="read-only"):
        a.vertices[0, 0] = 1.0
    with pytest.raises(AttributeError):
        a.size = "L"  # type: ignore[misc]


def test_packaged_directory_holds_the_three_files():
    d = tshirt_mesh_path()
    for name in (OBJ_FILENAME, TEXTURE_FILENAME, METADATA_FILENAME):
        assert (d / name).is_file()


def test_obj_round_trip_keeps_vertex_order(mesh):
    # A minimal OBJ parser, independent of the module's reader.
    text = (tshirt_mesh_path() / OBJ_FILENAME).read_text()
    v = [list(map(float, ln.split()[1:])) for ln in text.splitlines() if ln.startswith("v ")]
    vt = [list(map(float, ln.split()[1:])) for ln in text.splitlines() if ln.startswith("vt ")]
    f = [ln.split()[1:] for ln in text.splitlines() if ln.startswith("f ")]
    fv = np.array([[int(c.split("/")[0]) - 1 for c in row] for row in f])
    ft = np.array([[int(c.split("/")[1]) - 1 for c in row] for row in f])
    assert np.array_equal(np.array(v), mesh.vertices)  # bit-exact, same order
    assert np.array_equal(np.array(vt), mesh.uv)
    assert np.array_equal(fv, mesh.faces) and np.array_equal(ft, mesh.face_uv)


def test_write_read_round_trip(tmp_path):
    m = build_tshirt_mesh("S", 0.07)
    write_tshirt_mesh(m, tmp_path / "s")
    r = read_tshirt_mesh(tmp_path / "s")
    assert np.array_equal(r.vertices, m.vertices) and np.array_equal(r.faces, m.faces)
    assert np.array_equal(r.uv, m.uv) and np.array_equal(r.face_uv, m.face_uv)
    assert np.array_equal(r.texture, m.texture)
    assert np.array_equal(r.marker_corners, m.marker_corners)
    assert r.marker_vertices == m.marker_vertices and r.shoulder_vertices == m.shoulder_vertices
    assert (r.size, r.edge_length) == ("S", 0.07)


def test_read_rejects_missing_files_and_other_versions(tmp_path):
    with pytest.raises(InvalidInputError, match=r"directory: expected the files .* missing"):
        read_tshirt_mesh(tmp_path)
    write_tshirt_mesh(build_tshirt_mesh("M", 0.08), tmp_path)
    meta = json.loads((tmp_path / METADATA_FILENAME).read_text())
    meta["format_version"] = 999
    (tmp_path / METADATA_FILENAME).write_text(json.dumps(meta))
    with pytest.raises(InvalidInputError, match="format_version 1, got 999"):
        read_tshirt_mesh(tmp_path)
    with pytest.raises(InvalidInputError, match="mesh: expected a TshirtMesh"):
        write_tshirt_mesh("not a mesh", tmp_path)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="directory: expected a str or path, got int"):
        write_tshirt_mesh(load_tshirt_mesh(), 3)  # type: ignore[arg-type]
    (tmp_path / "file").write_text("x")
    with pytest.raises(InvalidInputError, match="directory: expected a directory"):
        write_tshirt_mesh(load_tshirt_mesh(), tmp_path / "file")


# ---------------------------------------------------------------- geometry and topology


def test_topology(mesh):
    check_topology(mesh)


def test_finer_mesh_is_valid_and_has_more_vertices(mesh, fine):
    check_topology(fine)
    assert fine.n_vertices > 3 * mesh.n_vertices
    # The marker layout does not depend on the resolution.
    assert np.array_equal(fine.marker_ids, mesh.marker_ids)
    np.testing.assert_allclose(
        fine.marker_positions[:, [0, 2]], mesh.marker_positions[:, [0, 2]], atol=1e-12
    )
    assert np.array_equal(fine.texture, mesh.texture)


def test_panel_gap_and_seams(mesh):
    assert mesh.panel_gap > 2 * FLEX_RADIUS
    y, F, side = mesh.vertices[:, 1], mesh.faces, mesh.face_side
    front, back = np.unique(F[side == 0]), np.unique(F[side == 1])
    seam = np.intersect1d(front, back)
    assert np.all(y[seam] == 0.0)
    assert np.allclose(y[np.setdiff1d(front, seam)], -mesh.panel_gap / 2)
    assert np.allclose(y[np.setdiff1d(back, seam)], mesh.panel_gap / 2)
    # The openings are the only places where the panels are not sewn together.
    opening_vertices = np.concatenate(list(mesh.openings.values()))
    assert len(np.setdiff1d(np.setdiff1d(front, seam), opening_vertices)) > 0
    boundary = np.unique(np.concatenate(boundary_loops(F)))
    assert np.array_equal(boundary, np.unique(opening_vertices))


def test_dimensions_size_m(mesh):
    V = mesh.vertices
    d = tshirt_dimensions("M")
    # body length: shoulder high point (the top) to hem
    assert abs(V[:, 2].max() - V[:, 2].min() - 0.737) < 0.002
    # chest width pit to pit: body width below the armpit (and below the cuffs)
    pit_z = 0.737 - d.shoulder_drop - d.armhole_depth
    assert np.any(np.isclose(V[:, 2], pit_z, atol=1e-9) & np.isclose(V[:, 0], 0.254, atol=1e-9))
    body = V[V[:, 2] < 0.4]
    assert abs(2 * np.abs(body[:, 0]).max() - 0.508) < 0.002
    # sleeve: from the shoulder seam's outer end to the top of the cuff
    shoulder_point = np.array([d.shoulder_width / 2, 0.0, 0.737 - d.shoulder_drop])
    assert np.linalg.norm(V - shoulder_point, axis=1).min() < 1e-9
    cuff = V[mesh.openings["left_sleeve"]]
    cuff_top = cuff[np.argmax(cuff[:, 2])]
    assert 0.19 < np.linalg.norm(cuff_top - shoulder_point) < 0.23
    assert abs(np.linalg.norm(cuff_top - shoulder_point) - d.sleeve_length) < 1e-9
    # the left sleeve is at +x, the cuffs mirror each other
    assert np.all(cuff[:, 0] > 0.3)
    right = V[mesh.openings["right_sleeve"]]
    assert np.allclose(np.sort(-right[:, 0]), np.sort(cuff[:, 0]), atol=1e-9)


@pytest.mark.parametrize("size", ["S", "L", "XL"])
def test_other_sizes_follow_the_chart(size):
    m = build_tshirt_mesh(size, 0.08)
    chest, length, _ = SIZE_CHART[size]
    V = m.vertices
    assert abs(V[:, 2].max() - length) < 1e-9
    assert abs(2 * np.abs(V[V[:, 2] < 0.3, 0]).max() - chest) < 1e-9
    check_topology(m)


def test_sleeve_lengths_grow_with_size():
    lengths = [tshirt_dimensions(s).sleeve_length for s in ("S", "M", "L", "XL")]
    assert np.all(np.diff(lengths) > 0) and 0.19 < lengths[1] < 0.23


def test_triangle_quality_known_values():
    V = np.array([[0, 0], [1, 0], [0.5, math.sqrt(3) / 2], [2, 0], [1, 1e-9]])
    q = triangle_quality(V, [[0, 1, 2], [0, 3, 4]])
    np.testing.assert_allclose(q, [1.0, 0.0], atol=1e-8)
    with pytest.raises(InvalidInputError, match=r"faces: expected indices in \[0, 5\)"):
        triangle_quality(V, [[0, 1, 5]])
    with pytest.raises(InvalidInputError, match="NaN"):
        triangle_quality([[0, 0], [1, 0], [np.nan, 1]], [[0, 1, 2]])
    with pytest.raises(InvalidInputError, match="faces: expected at least 1"):
        triangle_quality(V, np.zeros((0, 3), dtype=int))
    with pytest.raises(InvalidInputError, match=r"vertices: expected shape \(N, 3\) or \(N, 2\)"):
        triangle_quality(np.zeros((4, 4)), [[0, 1, 2]])
    with pytest.raises(InvalidInputError, match="vertices: expected a real-valued array"):
        triangle_quality([["a", "b"]] * 3, [[0, 1, 2]])
    # coincident corners: quality 0, no division warning
    assert triangle_quality(np.zeros((3, 3)), [[0, 1, 2]])[0] == 0.0
    # invariant under rotation, translation and uniform scaling
    rng = np.random.default_rng(0)
    P = rng.normal(size=(30, 3))
    T = rng.integers(0, 30, size=(40, 3))
    T = T[(T[:, 0] != T[:, 1]) & (T[:, 1] != T[:, 2]) & (T[:, 0] != T[:, 2])]
    R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    np.testing.assert_allclose(
        triangle_quality(3.0 * P @ R.T + 1.0, T), triangle_quality(P, T), atol=1e-10
    )


# ---------------------------------------------------------------- landmarks


def test_shoulder_vertices_next_to_the_collar(mesh):
    V = mesh.vertices
    left, right = mesh.shoulder_vertices
    assert V[left, 0] > 0 > V[right, 0]
    assert abs(V[left, 0] + V[right, 0]) < 1e-9 and abs(V[left, 2] - V[right, 2]) < 1e-9
    d = tshirt_dimensions("M")
    neck = V[mesh.openings["neck"]]
    for v in (left, right):
        assert V[v, 1] == 0.0  # on a seam
        assert v not in mesh.openings["neck"]
        # on the shoulder seam (between the neck and the shoulder point, above the armpit)
        assert d.neck_width / 2 < abs(V[v, 0]) < d.shoulder_width / 2
        assert V[v, 2] > 0.737 - d.shoulder_drop - 1e-9
        # on the neck side of the seam, about SHOULDER_GRASP_OFFSET from the neck opening
        hps = neck[np.argmin(np.linalg.norm(neck - V[v], axis=1))]
        dist = np.linalg.norm(V[v] - hps)
        assert abs(dist - SHOULDER_GRASP_OFFSET) <= mesh.edge_length / 2
        assert dist < (d.shoulder_width - d.neck_width) / 4


# ---------------------------------------------------------------- markers and texture


def test_marker_ids_and_sides(mesh):
    ids = mesh.marker_ids
    assert len(np.unique(ids)) == len(ids) and np.all(np.diff(ids) > 0)
    sides = mesh.marker_sides
    front, back = ids[sides == 0], ids[sides == 1]
    assert len(front) >= 30 and len(back) >= 30
    grid_f, grid_b = front[front < 100], back[back < 100]
    assert np.all(grid_f < BACK_MARKER_ID_OFFSET) and np.all(grid_b >= BACK_MARKER_ID_OFFSET)
    assert front[-2:].tolist() == list(SHOULDER_MARKER_IDS[:2])
    assert back[-2:].tolist() == list(SHOULDER_MARKER_IDS[2:])
    assert mesh.marker_dictionary == MARKER_DICTIONARY == "DICT_4X4_250"
    assert 0.05 <= mesh.marker_size <= 0.06
    # dense grid: quiet zones (one cell each side) 1 cm apart
    assert abs(mesh.marker_pitch - (mesh.marker_size * 8 / 6 + 0.01)) < 1e-9
    assert set(mesh.marker_vertices) == set(ids.tolist())


@pytest.mark.parametrize("size", ["S", "M", "XL"])
def test_shoulder_markers_sit_next_to_the_shoulders(size):
    m = build_tshirt_mesh(size, 0.05)
    pos = {int(i): m.marker_positions[k] for k, i in enumerate(m.marker_ids)}
    side = {int(i): int(m.marker_sides[k]) for k, i in enumerate(m.marker_ids)}
    q = m.marker_size * 8 / 6  # quiet-zone square
    for n, mid in enumerate(SHOULDER_MARKER_IDS):
        shoulder = m.vertices[m.shoulder_vertices[n % 2]]
        assert side[mid] == n // 2  # front-left, front-right, back-left, back-right
        d = np.linalg.norm(pos[mid][[0, 2]] - shoulder[[0, 2]])
        assert d < 0.055, (size, mid, d)  # its centre lies ~4.5 cm below the shoulder seam
        # the grid's nearest marker is much farther: the shoulder marker is what makes the
        # shoulder part identifiable
        grid = [i for i in pos if i < 100 and side[i] == side[mid]]
        far = min(np.linalg.norm(pos[i][[0, 2]] - shoulder[[0, 2]]) for i in grid)
        assert far > d + 0.04
        # quiet zones do not overlap any other marker's on the same side
        for i in pos:
            if i != mid and side[i] == side[mid]:
                cheb = np.max(np.abs(pos[i][[0, 2]] - pos[mid][[0, 2]]))
                assert cheb >= q - 1e-9


def test_marker_vertex_is_nearest_on_its_side(mesh):
    V, F = mesh.vertices, mesh.faces
    for k, mid in enumerate(mesh.marker_ids):
        side = mesh.marker_sides[k]
        cand = np.unique(F[mesh.face_side == side])
        dist = np.linalg.norm(V[cand] - mesh.marker_positions[k], axis=1)
        assert mesh.marker_vertices[int(mid)] == cand[np.argmin(dist)]
        # centre = barycentric point of its face, which lies on the marker's side
        face = mesh.marker_faces[k]
        b = mesh.marker_barycentric[k]
        assert mesh.face_side[face] == side and np.all(b >= -1e-12) and abs(b.sum() - 1) < 1e-12
        np.testing.assert_allclose(b @ V[F[face]], mesh.marker_positions[k], atol=1e-12)
        assert np.sign(mesh.marker_positions[k, 1]) in (0.0, -1.0 if side == 0 else 1.0)


def test_marker_corners_square_and_oriented(mesh):
    c = mesh.marker_corners[:, :, [0, 2]]  # (K, 4, 2) in x-z
    sides = np.linalg.norm(np.roll(c, -1, axis=1) - c, axis=2)
    np.testing.assert_allclose(sides, mesh.marker_size, atol=1e-9)
    np.testing.assert_allclose(c.mean(axis=1), mesh.marker_positions[:, [0, 2]], atol=1e-9)
    # top-left, top-right, bottom-right, bottom-left as the marker reads from outside:
    # from the front the top edge runs towards +x, from behind (back) towards -x.
    dx = c[:, 1, 0] - c[:, 0, 0]
    assert np.all(dx[mesh.marker_sides == 0] > 0) and np.all(dx[mesh.marker_sides == 1] < 0)
    assert np.all(c[:, 0, 1] > c[:, 3, 1])


def test_markers_lie_inside_their_panel(mesh):
    # Every quiet zone fits the panel: all its corners project onto faces of the marker's side.
    V2 = mesh.vertices[:, [0, 2]]
    for side in (0, 1):
        F = mesh.faces[mesh.face_side == side]
        tri = V2[F]
        c = mesh.marker_corners[mesh.marker_sides == side][:, :, [0, 2]]
        centre = c.mean(axis=1, keepdims=True)
        quiet = centre + (c - centre) * (1 + 2 * (1 / 6))  # the quiet zone is one cell wide
        pts = quiet.reshape(-1, 2)
        v0, v1 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
        w = pts[:, None] - tri[None, :, 0]
        l1 = (w[..., 0] * v1[:, 1] - w[..., 1] * v1[:, 0]) / den
        l2 = (v0[:, 0] * w[..., 1] - v0[:, 1] * w[..., 0]) / den
        inside = (l1 >= -1e-9) & (l2 >= -1e-9) & (l1 + l2 <= 1 + 1e-9)
        assert np.all(inside.any(axis=1))


def test_texture_cloth_colour_and_resolution(mesh):
    tex = mesh.texture
    assert tex.dtype == np.uint8 and tex.ndim == 3 and tex.shape[2] == 3
    cloth = np.all(tex == np.array(CLOTH_COLOR, dtype=np.uint8), axis=2)
    white = np.all(tex == 255, axis=2)
    assert cloth.mean() > 0.4 and white.any()
    assert tuple(CLOTH_COLOR) != (255, 255, 255) and min(CLOTH_COLOR) > 150
    assert 400 <= TEXTURE_RESOLUTION <= 800
    # the atlas spans front + back side by side, at TEXTURE_RESOLUTION px/m
    span = np.ptp(mesh.vertices[:, 0])
    assert 2 * span * TEXTURE_RESOLUTION < tex.shape[1] < 2 * span * TEXTURE_RESOLUTION + 100
    assert (tshirt_mesh_path() / TEXTURE_FILENAME).stat().st_size < 3_000_000


def test_uv_layout_front_left_back_right_mirrored(mesh):
    for side in (0, 1):
        sel = mesh.face_side == side
        uv = mesh.uv[mesh.face_uv[sel]].reshape(-1, 2)
        xz = mesh.vertices[mesh.faces[sel]][:, :, [0, 2]].reshape(-1, 2)
        lo, hi = (0.0, 0.5) if side == 0 else (0.5, 1.0)
        assert np.all((uv[:, 0] > lo) & (uv[:, 0] < hi)) and np.all((uv > 0) & (uv < 1))
        # exactly affine: u along +x on the front, along -x on the back; v along +z
        A = np.column_stack([xz, np.ones(len(xz))])
        coef, *_ = np.linalg.lstsq(A, uv, rcond=None)
        np.testing.assert_allclose(A @ coef, uv, atol=1e-12)
        assert (coef[0, 0] > 0) == (side == 0) and coef[1, 1] > 0
        assert abs(coef[1, 0]) < 1e-12 and abs(coef[0, 1]) < 1e-12
    # seam vertices carry one UV per side
    seam = np.intersect1d(mesh.faces[mesh.face_side == 0], mesh.faces[mesh.face_side == 1])
    assert len(np.unique(mesh.face_uv)) == mesh.n_vertices + len(seam) == len(mesh.uv)


def test_aruco_round_trip_on_the_atlas(mesh):
    gray = cv2.cvtColor(np.ascontiguousarray(mesh.texture), cv2.COLOR_RGB2GRAY)
    dic = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, mesh.marker_dictionary))
    corners, ids, _ = cv2.aruco.ArucoDetector(dic, cv2.aruco.DetectorParameters()).detectMarkers(
        gray
    )
    assert ids is not None
    found = dict(zip(ids.ravel().tolist(), corners, strict=True))
    assert sorted(found) == mesh.marker_ids.tolist()  # every marker, nothing else
    H, W = gray.shape
    for k, mid in enumerate(mesh.marker_ids.tolist()):
        face, b = mesh.marker_faces[k], mesh.marker_barycentric[k]
        u, v = b @ mesh.uv[mesh.face_uv[face]]
        expected = np.array([u * W, (1 - v) * H]) - 0.5  # OpenCV: pixel centres at integers
        detected = found[mid].reshape(4, 2)
        assert np.linalg.norm(detected.mean(axis=0) - expected) < 0.5, mid
        # the detected corner order maps back to the stored marker corners
        sel = mesh.face_side == mesh.face_side[face]
        uv_all = mesh.uv[mesh.face_uv[sel]].reshape(-1, 2)
        xz_all = mesh.vertices[mesh.faces[sel]][:, :, [0, 2]].reshape(-1, 2)
        A = np.column_stack([uv_all, np.ones(len(uv_all))])
        coef, *_ = np.linalg.lstsq(A, xz_all, rcond=None)
        duv = np.column_stack([(detected[:, 0] + 0.5) / W, 1 - (detected[:, 1] + 0.5) / H])
        xz = np.column_stack([duv, np.ones(4)]) @ coef
        np.testing.assert_allclose(xz, mesh.marker_corners[k][:, [0, 2]], atol=0.002)


def test_marker_vertex_array(mesh):
    ids = mesh.marker_ids[::-3]
    expected = [mesh.marker_vertices[int(i)] for i in ids]
    got = mesh.marker_vertex_array(ids)
    assert got.dtype == np.int64 and np.array_equal(got, expected)
    assert np.array_equal(mesh.marker_vertex_array([]), np.zeros(0, dtype=np.int64))
    with pytest.raises(InvalidInputError, match=r"ids: expected printed marker ids .*\[104\]"):
        mesh.marker_vertex_array([0, 104])
    with pytest.raises(InvalidInputError, match=r"\(0\.\.103\)"):
        mesh.marker_vertex_array([-1])
    with pytest.raises(InvalidInputError, match="ids: expected integer indices"):
        mesh.marker_vertex_array([1.5])
    with pytest.raises(InvalidInputError, match="ids: expected shape"):
        mesh.marker_vertex_array([[1, 2]])


# ---------------------------------------------------------------- argument checks


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"size": "XXL"}, r"size: expected one of \['S', 'M', 'L', 'XL'\], got 'XXL'"),
        ({"size": 3}, "size: expected one of"),
        ({"edge_length": 0.0}, "edge_length: expected a finite value > 0, got 0.0"),
        ({"edge_length": -0.03}, "edge_length: expected a finite value > 0"),
        ({"edge_length": float("nan")}, "edge_length: expected a finite value > 0, got nan"),
        ({"edge_length": float("inf")}, "edge_length: expected a finite value > 0"),
        ({"edge_length": 0.005}, r"edge_length: expected a value in \[0.01, 0.08\] m, got 0.005"),
        ({"edge_length": 0.2}, r"edge_length: expected a value in \[0.01, 0.08\]"),
        ({"edge_length": "0.03"}, "edge_length: expected a number"),
        ({"edge_length": True}, "edge_length: expected a number"),
    ],
)
def test_bad_arguments(kwargs, pattern):
    with pytest.raises(InvalidInputError, match=pattern):
        build_tshirt_mesh(**kwargs)


def test_bad_size_for_dimensions():
    with pytest.raises(InvalidInputError, match="size: expected one of"):
        tshirt_dimensions("XS")


def test_read_rejects_bad_arguments_and_corrupt_metadata(tmp_path):
    with pytest.raises(InvalidInputError, match="directory: expected a str, path or Traversable"):
        read_tshirt_mesh(5)
    write_tshirt_mesh(build_tshirt_mesh("M", 0.08), tmp_path)
    meta = json.loads((tmp_path / METADATA_FILENAME).read_text())
    meta["markers"][3]["vertex"] = 10_000
    (tmp_path / METADATA_FILENAME).write_text(json.dumps(meta))
    with pytest.raises(InvalidInputError, match=r"marker vertex index out of range \[0, \d+\)"):
        read_tshirt_mesh(tmp_path)


def test_packaged_data_found_in_a_wheel_layout(tmp_path):
    # A non-editable install puts the data at clothfold/data/tshirt_mesh inside the package
    # (pyproject force-include); importlib.resources must find it there, not in the repository.
    import shutil
    import subprocess
    import sys

    import clothfold

    pkg = tmp_path / "site" / "clothfold"
    shutil.copytree(
        Path(clothfold.__file__).parent, pkg, ignore=shutil.ignore_patterns("__pycache__", "data")
    )
    shutil.copytree(tshirt_mesh_path(), pkg / "data" / "tshirt_mesh")
    code = (
        "import clothfold.garment as g; p = g.tshirt_mesh_path(); m = g.load_tshirt_mesh(); "
        "print(p); print(m.n_vertices)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
        env={"PYTHONPATH": str(tmp_path / "site"), "PATH": "/usr/bin:/bin"},
    )
    path, n = out.stdout.split()
    assert Path(path) == pkg / "data" / "tshirt_mesh"
    assert int(n) == load_tshirt_mesh().n_vertices


@pytest.mark.sim
def test_mujoco_flexcomp_loads_the_packaged_files_and_markers_are_detectable():
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    mujoco = pytest.importorskip("mujoco")
    mesh, d = load_tshirt_mesh(), tshirt_mesh_path()
    xml = f"""<mujoco><compiler angle="radian"/>
      <option timestep="0.002" integrator="discrete" solver="CG"/>
      <visual><global offwidth="640" offheight="480"/></visual>
      <asset><texture name="t" type="2d" file="{d / TEXTURE_FILENAME}"/>
        <material name="m" texture="t" specular="0.1"/></asset>
      <worldbody><light pos="0 0 3" dir="0 0 -1" directional="true"/>
        <camera name="front" pos="0 -1 0.97" xyaxes="1 0 0 0 0 1" fovy="50"/>
        <camera name="back" pos="0 1 0.97" xyaxes="-1 0 0 0 0 1" fovy="50"/>
        <flexcomp name="shirt" type="mesh" file="{d / OBJ_FILENAME}" pos="0 0 0.6" dim="2"
                  radius="0.004" mass="0.2" material="m">
          <contact selfcollide="auto" condim="1"/>
          <elasticity young="5e5" poisson="0.3" thickness="1e-3" elastic2d="both"/>
        </flexcomp></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    offset = np.array([0.0, 0.0, 0.6])
    np.testing.assert_allclose(data.flexvert_xpos, mesh.vertices + offset, atol=1e-6)
    assert data.ncon == 0  # the panel gap keeps the flat shirt free of self-contacts
    dic = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, mesh.marker_dictionary))
    detector = cv2.aruco.ArucoDetector(dic, cv2.aruco.DetectorParameters())
    with mujoco.Renderer(model, 480, 640) as renderer:
        for side, cam in enumerate(("front", "back")):
            renderer.update_scene(data, camera=cam)
            gray = cv2.cvtColor(renderer.render(), cv2.COLOR_RGB2GRAY)
            corners, ids, _ = detector.detectMarkers(gray)
            expected = mesh.marker_ids[mesh.marker_sides == side]
            assert ids is not None and sorted(ids.ravel().tolist()) == expected.tolist()
            # marker centres projected through the pinhole land on the detections
            cid = model.camera(cam).id
            f = 240 / np.tan(model.cam_fovy[cid] * np.pi / 360)
            R, p = data.cam_xmat[cid].reshape(3, 3), data.cam_xpos[cid]
            for c, mid in zip(corners, ids.ravel(), strict=True):
                k = int(np.searchsorted(mesh.marker_ids, mid))
                q = (mesh.marker_positions[k] + offset - p) @ R
                uv = [319.5 + f * q[0] / -q[2], 239.5 - f * q[1] / -q[2]]
                assert np.linalg.norm(c.reshape(4, 2).mean(axis=0) - uv) < 1.5
