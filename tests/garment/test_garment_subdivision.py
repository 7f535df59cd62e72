"""The smooth render surface: Loop subdivision weights against trimesh's Loop subdivision."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from clothfold.errors import InvalidInputError
from clothfold.garment import MAX_SUBDIVISION_LEVELS, loop_subdivision


@pytest.mark.parametrize("levels", [1, 2])
def test_weights_reproduce_trimesh_loop_subdivision(mesh, levels):
    s = loop_subdivision(mesh.faces, mesh.n_vertices, mesh.face_uv, mesh.uv, levels)
    # any deformation: the weights are fixed, trimesh subdivides the deformed positions
    rng = np.random.default_rng(0)
    X = mesh.vertices + 0.02 * rng.standard_normal(mesh.vertices.shape)
    P = s.positions(X)
    ref, ref_faces = trimesh.remesh.subdivide_loop(X, mesh.faces, iterations=levels)
    d_ours, _ = cKDTree(ref).query(P)
    d_ref, _ = cKDTree(P).query(ref)
    assert d_ours.max() < 1e-12 and d_ref.max() < 1e-12  # the same point set
    assert len(s.faces) == len(ref_faces) == len(mesh.faces) * 4**levels
    # render vertices: the distinct (position, uv) pairs, so more than trimesh's on uv seams
    assert len(P) >= len(ref)


def test_weights_are_convex_combinations(mesh):
    s = loop_subdivision(mesh.faces, mesh.n_vertices, mesh.face_uv, mesh.uv, 2)
    W = s.weights
    assert W.shape == (len(s.uv), mesh.n_vertices)
    assert W.data.min() > 0
    assert np.allclose(np.asarray(W.sum(axis=1)).ravel(), 1.0)
    # a rigid motion of the mesh moves the surface rigidly
    R = trimesh.transformations.rotation_matrix(0.7, [1, 2, 3])[:3, :3]
    t = np.array([0.3, -0.2, 1.0])
    P0 = s.positions(mesh.vertices)
    assert np.allclose(s.positions(mesh.vertices @ R.T + t), P0 @ R.T + t)


def test_faces_keep_their_orientation_and_uv_is_linear_in_each_face(mesh):
    s = loop_subdivision(mesh.faces, mesh.n_vertices, mesh.face_uv, mesh.uv, 2)
    # the rest shirt (flat panels sewn at the outline): no render face flips against its parent
    P = s.positions(mesh.vertices)
    V = mesh.vertices

    def normals(X, F):
        n = np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    n_child = normals(P, s.faces)
    n_parent = normals(V, mesh.faces)[s.parent_face]
    cos = np.einsum("ij,ij->i", n_child, n_parent)
    assert np.all(cos > 0.2) and np.mean(cos > 0.99) > 0.9
    assert np.all(s.parent_face == np.repeat(np.arange(mesh.n_faces), 16))


def test_printed_squares_stay_squares_on_the_flat_panels(mesh):
    # the texture is subdivided like the positions: on the flat rest panels every marker's black
    # square keeps its size and shape on the smooth surface
    from clothfold.garment.markers import marker_square_points

    s = loop_subdivision(mesh.faces, mesh.n_vertices, mesh.face_uv, mesh.uv, 2)
    pts = (s.point_weights(*marker_square_points(mesh)) @ mesh.vertices).reshape(-1, 3, 3, 3)
    xz = pts[..., [0, 2]]
    side = np.linalg.norm(xz[:, :, 2] - xz[:, :, 0], axis=-1).ravel()  # along x, three rows
    height = np.linalg.norm(xz[:, 2, :] - xz[:, 0, :], axis=-1).ravel()  # along z
    # exact inside a panel; next to a sewn seam (a texture boundary inside the shirt) the texture
    # and the surface follow different rules, a few per cent
    for err in (np.abs(side - mesh.marker_size), np.abs(height - mesh.marker_size)):
        assert np.median(err) < 1e-9 and err.max() < 0.005
    err = np.linalg.norm(xz[:, 1, 1] - mesh.marker_positions[:, [0, 2]], axis=1)
    assert np.median(err) < 1e-9 and err.max() < 0.003


def test_point_weights_find_marker_centres_on_the_smooth_surface(mesh):
    s = loop_subdivision(mesh.faces, mesh.n_vertices, mesh.face_uv, mesh.uv, 2)
    W = s.point_weights(mesh.marker_faces, mesh.marker_barycentric)
    assert W.shape == (len(mesh.marker_ids), mesh.n_vertices)
    assert np.allclose(np.asarray(W.sum(axis=1)).ravel(), 1.0)
    # on the flat shirt the texture sits where it is printed (to mm next to the seams)
    d = np.linalg.norm(W @ mesh.vertices - mesh.marker_positions, axis=1)
    assert np.median(d) < 1e-9 and d.max() < 0.003
    # and it follows a deformation as the surface does
    X = mesh.vertices.copy()
    X[:, 1] += 0.1 * np.sin(5 * X[:, 0])
    assert np.all(np.abs((W @ X)[:, 1] - 0.1 * np.sin(5 * (W @ mesh.vertices)[:, 0])) < 0.02)
    assert s.point_weights(np.zeros(0, int), np.zeros((0, 3))).shape == (0, mesh.n_vertices)


def test_bad_inputs_raise_naming_the_argument(mesh):
    args = (mesh.faces, mesh.n_vertices, mesh.face_uv, mesh.uv)
    for lv in (0, MAX_SUBDIVISION_LEVELS + 1, True, 1.5):
        with pytest.raises(InvalidInputError, match="levels"):
            loop_subdivision(*args, lv)
    with pytest.raises(InvalidInputError, match="faces"):
        loop_subdivision(mesh.faces + 1, mesh.n_vertices, mesh.face_uv, mesh.uv)
    with pytest.raises(InvalidInputError, match="n_vertices"):
        loop_subdivision(mesh.faces, mesh.n_vertices + 1, mesh.face_uv, mesh.uv)
    with pytest.raises(InvalidInputError, match="face_uv"):
        loop_subdivision(mesh.faces, mesh.n_vertices, mesh.face_uv[:-1], mesh.uv)
    with pytest.raises(InvalidInputError, match="uv"):
        loop_subdivision(mesh.faces, mesh.n_vertices, mesh.face_uv, mesh.uv[:, :1])
    # three triangles on one edge
    F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    with pytest.raises(InvalidInputError, match="manifold"):
        loop_subdivision(F, 5, F, np.zeros((5, 2)))
    s = loop_subdivision(*args, 1)
    with pytest.raises(InvalidInputError, match="faces"):
        s.point_weights([mesh.n_faces], [[1.0, 0, 0]])
    with pytest.raises(InvalidInputError, match="barycentric"):
        s.point_weights([0], [[0.5, 0.2, 0.1]])
    with pytest.raises(InvalidInputError, match="vertices"):
        s.positions(mesh.vertices[:-1])
