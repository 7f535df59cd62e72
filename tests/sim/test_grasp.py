"""Closing-region contents, triangle-box test, layer counting, sensed opening (paper Sec. VI-B)."""

from __future__ import annotations

import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.sim.grasp import (
    PAD_RAYS,
    ClosingRegionContents,
    closing_region_box,
    cloth_in_closing_region,
    sensed_opening,
    triangles_intersect_box,
)
from clothfold.sim.hands import grasp_truth, held_patch

H = np.array([0.02, 0.04, 0.01])


def _sheet(y: float, size: float = 0.2, n: int = 4, x0: float = -0.0225):
    """A square sheet in the plane y = const, centred at (x0, y, 0), as a triangle grid."""
    s = np.linspace(-size / 2, size / 2, n + 1)
    X, Z = np.meshgrid(s + x0, s, indexing="ij")
    V = np.stack([X.ravel(), np.full(X.size, y), Z.ravel()], axis=1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    F = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]
    )
    return V, F


def _random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_triangle_box_known_answers():
    tris = np.array(
        [
            [[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0]],  # inside
            [[1, 1, 1], [1.1, 1, 1], [1, 1.1, 1]],  # far away
            [[-1, -1, 0], [1, -1, 0], [0, 1, 0]],  # huge, no vertex inside, cuts through
            [[0.05, 0, 0], [0.05, 0.1, 0], [0.05, 0, 0.1]],  # beyond the +x face
            # bounding boxes overlap, but the plane x+y+z=0.075 passes beyond the corner (0.07)
            [[0.075, 0.0, 0.0], [0.0, 0.075, 0.0], [0.0, 0.0, 0.075]],
            # the same plane at 0.065 cuts the corner off
            [[0.065, 0.0, 0.0], [0.0, 0.065, 0.0], [0.0, 0.0, 0.065]],
            # touches the +x face exactly (closed box)
            [[0.02, 0, 0], [0.05, 0, 0], [0.05, 0.01, 0]],
            # a long vertical sliver through the box
            [[0.0175, 0.035, -1.0], [0.0, 0.07, -1.0], [0.0175, 0.035, 1.0]],
        ]
    )
    got = triangles_intersect_box(tris, H)
    assert got.tolist() == [True, False, True, False, False, True, True, True]


def test_triangle_box_matches_dense_sampling():
    rng = np.random.default_rng(3)
    tris = rng.uniform(-0.08, 0.08, size=(300, 3, 3))
    got = triangles_intersect_box(tris, H)
    # dense barycentric sampling finds points inside only for intersecting triangles
    u = rng.random((4000, 2))
    u = np.where(u.sum(1, keepdims=True) > 1, 1 - u, u)
    bary = np.column_stack([1 - u.sum(1), u])
    pts = np.einsum("sk,tkd->tsd", bary, tris)
    sampled = np.all(np.abs(pts) <= H, axis=2).any(axis=1)
    assert np.all(got[sampled])  # never misses a sampled hit
    assert np.mean(got == sampled) > 0.97


def test_triangle_box_invariances():
    rng = np.random.default_rng(4)
    tris = rng.uniform(-0.06, 0.06, size=(200, 3, 3))
    base = triangles_intersect_box(tris, H)
    assert np.array_equal(base, triangles_intersect_box(tris[:, [2, 0, 1]], H))
    assert np.array_equal(base, triangles_intersect_box(tris[:, [1, 0, 2]], H))
    # mirror symmetry of the box
    assert np.array_equal(base, triangles_intersect_box(tris * [-1, 1, -1], H))


def test_single_sheet_between_pads_is_one_layer():
    V, F = _sheet(0.0)
    c = cloth_in_closing_region(V, F, np.zeros(3), np.eye(3), 0.08)
    assert not c.empty
    assert c.n_layers == 1 and c.n_components == 1
    assert len(c.vertices) >= 3
    assert np.array_equal(c.vertices, np.unique(F[c.faces]))


def test_two_sheets_are_two_layers_and_components():
    V1, F1 = _sheet(-0.015)
    V2, F2 = _sheet(0.015)
    V = np.vstack([V1, V2])
    F = np.vstack([F1, F2 + len(V1)])
    c = cloth_in_closing_region(V, F, np.zeros(3), np.eye(3), 0.08)
    assert c.n_layers == 2 and c.n_components == 2
    # a narrower opening holds only one of them
    c1 = cloth_in_closing_region(V, F, np.array([0, 0.015, 0]), np.eye(3), 0.02)
    assert c1.n_layers == 1
    assert np.all(c1.vertices >= len(V1))


def test_folded_sheet_is_two_layers_one_component():
    # one sheet folded over inside the jaw (fold line at z = 5 mm, the box spans |z| <= 1 cm):
    # the halves lie at y = -1 cm and y = +1 cm and are joined through the fold
    s = np.linspace(-0.1, 0.1, 5)
    x = s - 0.0225
    fold = 0.005
    rows = []
    for z in np.linspace(-0.1, fold, 5):
        rows.append(np.stack([x, np.full(5, -0.01 if z < fold else 0.0), np.full(5, z)], 1))
    for z in np.linspace(fold, -0.1, 5)[1:]:
        rows.append(np.stack([x, np.full(5, 0.01), np.full(5, z)], 1))
    V = np.concatenate(rows)
    n_rows = len(rows)
    idx = np.arange(n_rows * 5).reshape(n_rows, 5)
    a, b, c_, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    F = np.concatenate(
        [np.stack([a, b, c_], -1).reshape(-1, 3), np.stack([a, c_, d], -1).reshape(-1, 3)]
    )
    c = cloth_in_closing_region(V, F, np.zeros(3), np.eye(3), 0.06)
    assert c.n_layers == 2 and c.n_components == 1


def test_sheet_outside_the_pads_is_empty():
    V, F = _sheet(0.0)
    far = cloth_in_closing_region(V, F, np.array([0, 0.3, 0]), np.eye(3), 0.08)
    assert far.empty and far.n_layers == 0 and far.vertices.size == 0
    # in front of the fingertips: the box spans x in [-finger_length, 0]
    V2, F2 = _sheet(0.0, size=0.04, n=2, x0=0.05)
    ahead = cloth_in_closing_region(V2, F2, np.zeros(3), np.eye(3), 0.08)
    assert ahead.empty


def test_coarse_triangle_without_vertex_inside_is_found():
    # one big triangle whose vertices are all > 5 cm from the box, crossing it
    V = np.array([[-0.2, 0.0, -0.2], [0.2, 0.0, -0.2], [0.0, 0.0, 0.25]])
    F = np.array([[0, 1, 2]])
    c = cloth_in_closing_region(V, F, np.array([0.0225, 0, 0]), np.eye(3), 0.08)
    assert c.faces.tolist() == [0] and c.vertices.tolist() == [0, 1, 2] and c.n_layers == 1


def test_rigid_motion_invariance():
    rng = np.random.default_rng(5)
    V1, F1 = _sheet(-0.012)
    V2, F2 = _sheet(0.02)
    V = np.vstack([V1, V2])
    F = np.vstack([F1, F2 + len(V1)])
    base = cloth_in_closing_region(V, F, np.zeros(3), np.eye(3), 0.07)
    for _ in range(3):
        R = _random_rotation(rng)
        t = rng.normal(size=3)
        moved = cloth_in_closing_region(V @ R.T + t, F, t, R, 0.07)
        assert np.array_equal(moved.faces, base.faces)
        assert moved.n_layers == base.n_layers == 2


def test_closing_region_box():
    c, h = closing_region_box(0.06, finger_length=0.05, finger_height=0.02)
    assert np.allclose(c, [-0.025, 0, 0]) and np.allclose(h, [0.025, 0.03, 0.01])


def test_sensed_opening():
    assert sensed_opening(0, 0.008) == 0.0
    assert sensed_opening(2, 0.008) == pytest.approx(0.016)
    assert sensed_opening(50, 0.008, max_opening=0.09) == 0.09
    with pytest.raises(InvalidInputError, match="n_layers"):
        sensed_opening(-1, 0.008)
    with pytest.raises(InvalidInputError, match="layer_thickness"):
        sensed_opening(1, 0.0)


def test_validation():
    V, F = _sheet(0.0)
    with pytest.raises(InvalidInputError, match="vertices"):
        cloth_in_closing_region(np.full_like(V, np.nan), F, np.zeros(3), np.eye(3), 0.08)
    with pytest.raises(InvalidInputError, match="vertices"):
        cloth_in_closing_region(np.zeros((0, 3)), F, np.zeros(3), np.eye(3), 0.08)
    with pytest.raises(InvalidInputError, match="faces"):
        cloth_in_closing_region(V, F + 1000, np.zeros(3), np.eye(3), 0.08)
    with pytest.raises(InvalidInputError, match="faces"):
        cloth_in_closing_region(V, F[:, :2], np.zeros(3), np.eye(3), 0.08)
    with pytest.raises(InvalidInputError, match="tcp_rotation"):
        cloth_in_closing_region(V, F, np.zeros(3), 2 * np.eye(3), 0.08)
    with pytest.raises(InvalidInputError, match="tcp_position"):
        cloth_in_closing_region(V, F, np.zeros(2), np.eye(3), 0.08)
    with pytest.raises(InvalidInputError, match="opening"):
        cloth_in_closing_region(V, F, np.zeros(3), np.eye(3), -0.01)
    with pytest.raises(InvalidInputError, match="triangles"):
        triangles_intersect_box(np.zeros((2, 3)), H)
    with pytest.raises(InvalidInputError, match="half_extents"):
        triangles_intersect_box(np.zeros((1, 3, 3)), [0.1, 0.0, 0.1])


@pytest.mark.parametrize("edge", [-0.002, -0.005, -0.012, -0.02, -0.031, -0.045, -0.06])
def test_pad_cover_of_an_edge_reaching_into_the_jaw(edge):
    # A sheet between the pads (plane y = 0) whose free edge lies at x = edge: the jaw spans
    # x in [-0.045, 0] (tips at 0), so the sheet covers the pad from the tips to the edge.
    V, F = _sheet(0.0, size=0.2, n=40, x0=edge + 0.1)
    c = cloth_in_closing_region(V, F, np.zeros(3), np.eye(3), 0.08)
    n_x, _ = PAD_RAYS
    centres = -0.045 + (np.arange(n_x) + 0.5) * 0.045 / n_x
    assert c.pad_cover == pytest.approx(np.mean(centres >= edge))
    assert set(c.pad_vertices.tolist()) <= set(c.vertices.tolist())
    # the held patch is the cloth the pads squeeze: one triangle (5 mm here), under the pads
    P = V[c.pad_vertices]
    if c.pad_cover > 0:
        assert len(c.pad_vertices) == 3
    assert np.all(P[:, 0] >= -0.045 - 0.0051) and np.all(np.abs(P[:, 2]) <= 0.01 + 0.0051)
    pads = held_patch(c, "pads", 0.3)
    box = held_patch(c, "space_box", 0.3)
    assert np.array_equal(box, c.vertices)
    if c.pad_cover >= 0.3:
        assert np.array_equal(pads, c.pad_vertices) and grasp_truth(c, pads)["cause"] == "held"
    else:  # a grazed edge slips out of a pinch; the space box model holds it anyway
        assert pads.size == 0 and box.size >= 3
        assert grasp_truth(c, pads)["cause"] == "grazed"
        assert grasp_truth(c, pads)["pad_cover"] == pytest.approx(c.pad_cover)


@pytest.mark.parametrize("angle", [60.0, 80.0, 85.0])
def test_pad_cover_of_an_oblique_sheet(angle):
    # A sheet through the jaw's middle at `angle` degrees to the pads (turned about the finger
    # height axis): between the pads (|y| <= 4.5 cm) it spans x within +-4.5 cm / tan(angle)
    # of the middle, which is the share of the 45 mm pad it covers (to one ray column).
    V, F = _sheet(0.0, size=0.3, n=60)
    a = np.deg2rad(angle)
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    V = (V - [-0.0225, 0, 0]) @ Rz.T + [-0.0225, 0, 0]
    c = cloth_in_closing_region(V, F, np.zeros(3), np.eye(3), 0.09)
    expected = min(1.0, 2 * 0.045 / np.tan(a) / 0.045)
    assert c.pad_cover == pytest.approx(expected, abs=1.0 / PAD_RAYS[0] + 1e-9)
    assert len(c.pad_vertices) == 3 < len(c.vertices)
    assert set(c.pad_vertices.tolist()) <= set(c.vertices.tolist())


def test_pinch_holds_one_triangle_per_layer_at_the_pads_middle():
    V1, F1 = _sheet(-0.015, n=8)
    V2, F2 = _sheet(0.015, n=8)
    V = np.vstack([V1, V2])
    F = np.vstack([F1, F2 + len(V1)])
    c = cloth_in_closing_region(V, F, np.zeros(3), np.eye(3), 0.08)
    assert c.pad_cover == 1.0 and len(c.pad_vertices) == 6
    assert np.sum(c.pad_vertices < len(V1)) == 3  # a triangle of each sheet
    # the pinched triangles contain the pads' middle (x = -2.25 cm, z = 0) in projection
    for tri in (V[F[k]] for k in range(len(F)) if set(F[k]) <= set(c.pad_vertices.tolist())):
        assert tri[:, 0].min() <= -0.0225 + 0.0025 and tri[:, 0].max() >= -0.0225 - 0.0025
        assert tri[:, 2].min() <= 0.002 and tri[:, 2].max() >= -0.002


def test_cloth_edge_on_to_the_pads_covers_nothing():
    # a sheet in the plane x = -2 cm (face-on to the approach): rays along the closing axis
    # run inside it, so no pad area is covered although the sheet crosses the space box
    s = np.linspace(-0.1, 0.1, 9)
    Y, Z = np.meshgrid(s, s, indexing="ij")
    V = np.stack([np.full(Y.size, -0.0201), Y.ravel(), Z.ravel()], axis=1)
    idx = np.arange(81).reshape(9, 9)
    a, b, c_, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    F = np.concatenate(
        [np.stack([a, b, c_], -1).reshape(-1, 3), np.stack([a, c_, d], -1).reshape(-1, 3)]
    )
    c = cloth_in_closing_region(V, F, np.zeros(3), np.eye(3), 0.08)
    assert not c.empty and c.pad_cover == 0.0 and c.pad_vertices.size == 0
    assert held_patch(c, "pads", 0.0).size == 0  # nothing under the pads to hold
    assert grasp_truth(c, held_patch(c, "pads", 0.3))["cause"] == "grazed"


def test_held_patch_and_truth_edge_cases():
    empty = ClosingRegionContents(np.zeros(0, np.int64), np.zeros(0, np.int64), 0, 0)
    for model in ("pads", "space_box"):
        assert held_patch(empty, model, 0.3).size == 0
    assert grasp_truth(empty, np.zeros(0, np.int64))["cause"] == "empty"
    with pytest.raises(InvalidInputError, match="model"):
        held_patch(empty, "friction", 0.3)
    with pytest.raises(InvalidInputError, match=r"min_pad_cover: expected a share in \[0, 1\]"):
        held_patch(empty, "pads", 1.5)
    with pytest.raises(InvalidInputError, match="contents: expected a ClosingRegionContents"):
        held_patch(None, "pads", 0.5)
