"""Triangle quality, the quality check and the panel triangulation."""

import math

import numpy as np
import pytest

from clothfold.errors import ClothfoldError, InvalidInputError
from clothfold.garment import MIN_TRIANGLE_QUALITY, check_triangle_quality, triangle_quality
from clothfold.garment.meshing import check_panel, mesh_panel, sample_curve, sample_line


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


def test_check_triangle_quality_rejects_slivers():
    V = np.array([[0, 0], [1, 0], [0.5, math.sqrt(3) / 2], [2, 0], [1.5, 0.01]])
    check_triangle_quality(V, [[0, 1, 2]])  # equilateral: passes
    q = triangle_quality(V, [[1, 3, 4]])[0]
    assert q < MIN_TRIANGLE_QUALITY
    with pytest.raises(
        InvalidInputError,
        match=rf"mesh: expected triangles of quality >= 0.1, got 1 sliver\(s\) "
        rf"\(worst {q:.3g} at face 1\)",
    ):
        check_triangle_quality(V, [[0, 1, 2], [1, 3, 4]])
    check_triangle_quality(V, [[1, 3, 4]], min_quality=q / 2)
    with pytest.raises(InvalidInputError, match=r"shirt: expected triangles of quality >= 0\.5"):
        check_triangle_quality(V, [[1, 3, 4]], min_quality=0.5, name="shirt")
    with pytest.raises(InvalidInputError, match="min_quality: expected a finite value > 0"):
        check_triangle_quality(V, [[0, 1, 2]], min_quality=0.0)
    with pytest.raises(InvalidInputError, match=r"faces: expected indices in \[0, 5\)"):
        check_triangle_quality(V, [[0, 1, 5]])


def test_sample_line_and_curve_known_points():
    pts = sample_line([0.0, 0.0], [1.0, 0.0], 0.3)  # round(1 / 0.3) = 3 segments
    np.testing.assert_allclose(pts, [[1 / 3, 0.0], [2 / 3, 0.0]], atol=1e-15)
    assert sample_line([0.0, 0.0], [0.1, 0.0], 0.3).shape == (0, 2)
    # an L-shaped polyline of length 2, spacing 0.5: points at arc length 0.5, 1.0, 1.5
    curve = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    np.testing.assert_allclose(
        sample_curve(curve, 0.5), [[0.5, 0.0], [1.0, 0.0], [1.0, 0.5]], atol=1e-15
    )
    with pytest.raises(InvalidInputError, match="h: expected a finite value > 0"):
        sample_line([0, 0], [1, 0], 0.0)
    with pytest.raises(InvalidInputError, match=r"a: expected shape \(2,\)"):
        sample_line([0, 0, 0], [1, 0], 0.1)
    with pytest.raises(InvalidInputError, match="curve: expected at least 2"):
        sample_curve([[0.0, 0.0]], 0.1)


def test_mesh_panel_triangulates_a_square():
    n = 10  # boundary points 0.1 apart on the unit square, counter-clockwise
    s = np.arange(n) / n
    boundary = np.concatenate(
        [
            np.column_stack([s, np.zeros(n)]),
            np.column_stack([np.ones(n), s]),
            np.column_stack([1 - s, np.ones(n)]),
            np.column_stack([np.zeros(n), 1 - s]),
        ]
    )
    inner, tri = mesh_panel(boundary, 0.1)
    pts = np.vstack([boundary, inner])
    check_panel(tri, len(boundary), boundary, pts, 0)  # covers the square once, no sliver
    assert np.all((inner > 0) & (inner < 1))
    assert triangle_quality(pts, tri).min() > 0.5
    # about 1 / (0.1^2 sqrt(3) / 2) vertices in all
    assert 0.8 * 115 < len(pts) < 1.2 * 115
    with pytest.raises(ClothfoldError, match="meshing the back panel failed"):
        check_panel(tri[1:], len(boundary), boundary, pts, 1)  # a hole
    with pytest.raises(InvalidInputError, match="h: expected a finite value > 0"):
        mesh_panel(boundary, -0.1)
    with pytest.raises(InvalidInputError, match="n_iter: expected an integer >= 0"):
        mesh_panel(boundary, 0.1, n_iter=-1)
