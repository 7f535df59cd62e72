"""The printed markers and the texture atlas."""

import cv2
import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.garment import (
    BACK_MARKER_ID_OFFSET,
    CLOTH_COLOR,
    MARKER_DICTIONARY,
    SHOULDER_MARKER_IDS,
    TEXTURE_FILENAME,
    TEXTURE_RESOLUTION,
    build_tshirt_mesh,
    tshirt_mesh_path,
)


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


def test_marker_frame_coordinates_locate_the_shoulders_from_their_markers(mesh):
    from clothfold.perception import point_in_marker_frame

    shoulders = np.asarray(mesh.shoulder_vertices)
    uv = mesh.marker_frame_coordinates(shoulders)
    assert uv.shape == (len(mesh.marker_ids), 2, 2)
    ids = np.asarray(mesh.marker_ids).tolist()
    V = np.asarray(mesh.vertices)
    for k in range(len(ids)):
        for s in range(2):
            # back on the rest shape: the shoulder, in the flat layout's x-z plane
            p = point_in_marker_frame(mesh.marker_corners[k], uv[k, s], mesh.marker_positions[k])
            np.testing.assert_allclose(p[[0, 2]], V[shoulders[s]][[0, 2]], atol=0.002)
    # each shoulder marker is printed above-and-beside its shoulder: up (v < 0), 4-5 cm away
    for mid in SHOULDER_MARKER_IDS:
        d = np.linalg.norm(uv[ids.index(mid)], axis=1)
        near = int(np.argmin(d))
        assert 0.03 < d[near] < 0.05 and uv[ids.index(mid), near, 1] < 0
    with pytest.raises(InvalidInputError, match="vertices"):
        mesh.marker_frame_coordinates([mesh.n_vertices])
