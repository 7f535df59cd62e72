"""The sewn mesh: topology, seams, resolution, landmarks, argument checks."""

import numpy as np
import pytest
from garment_checks import FLEX_RADIUS, boundary_loops, check_topology

from clothfold.errors import InvalidInputError
from clothfold.garment import (
    SHOULDER_GRASP_OFFSET,
    build_tshirt_mesh,
    tshirt_dimensions,
)


def test_default_resolution_fits_the_simulator(mesh):
    assert 450 <= mesh.n_vertices <= 550


def test_build_is_deterministic(mesh):
    again = build_tshirt_mesh()
    assert np.array_equal(again.vertices, mesh.vertices)
    assert np.array_equal(again.faces, mesh.faces)
    assert np.array_equal(again.uv, mesh.uv)
    assert np.array_equal(again.texture, mesh.texture)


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
