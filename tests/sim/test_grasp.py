"""Closing-region contents, triangle-box test, layer counting, sensed opening (paper Sec. VI-B)."""

from __future__ import annotations

import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.sim.grasp import (
    closing_region_box,
    cloth_in_closing_region,
    sensed_opening,
    triangles_intersect_box,
)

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
