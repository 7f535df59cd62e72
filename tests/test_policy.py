import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.policy import GraspPointPolicy, GraspPointRanking, GreedyPolicy, rank_grasp_points


def strip(n=11, step=0.03):
    return np.abs(np.subtract.outer(np.arange(n), np.arange(n))) * step


def square_grid(n=5, step=0.1):
    """Geodesic (= Euclidean) table of an n×n planar grid; vertex i*n + j at (i, j) * step."""
    ij = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2)
    return np.linalg.norm(ij[:, None] - ij[None], axis=2) * step


def test_holding_left_shoulder_targets_right():
    D = strip()
    r = rank_grasp_points([1, 5, 9, 3, 9], [0, 10], D, held_vertex=1)  # 3 cm from the left
    assert isinstance(r, GraspPointRanking)
    assert r.held_shoulder == 0 and r.targets.tolist() == [10]
    assert r.vertices.tolist() == [9, 5, 3]  # held vertex 1 dropped, duplicate 9 merged
    np.testing.assert_allclose(r.distances, [0.03, 0.15, 0.21])
    assert r.dropped.tolist() == [1] and r.best == 9 and len(r) == 3


def test_holding_right_shoulder_targets_left():
    D = strip()
    r = rank_grasp_points([2, 8, 4], [0, 10], D, held_vertex=10)
    assert r.held_shoulder == 1 and r.targets.tolist() == [0]
    assert r.vertices.tolist() == [2, 4, 8]


def test_no_shoulder_held_targets_the_nearer_shoulder():
    D = square_grid()  # shoulders at the two top corners (0, 0) and (0, 4)
    sh = [0, 4]
    r = rank_grasp_points([12, 9, 5, 20], sh, D, held_vertex=22)  # held at the bottom middle
    assert r.held_shoulder is None and r.targets.tolist() == [0, 4]
    # distances to the nearer corner: 9 -> (1,4): 0.1, 5 -> (1,0): 0.1, 12 -> (2,2): 0.283
    assert r.vertices.tolist() == [5, 9, 12, 20]  # tie 5 / 9 broken by vertex id
    np.testing.assert_allclose(r.distances, [0.1, 0.1, np.hypot(0.2, 0.2), 0.4])
    unknown = rank_grasp_points([12, 9, 5, 20], sh, D)
    np.testing.assert_array_equal(unknown.vertices, r.vertices)


def test_near_tolerance_and_min_separation():
    D = strip()
    r = rank_grasp_points([5, 9], [0, 10], D, held_vertex=4)  # 12 cm > 10 cm: not a shoulder
    assert r.held_shoulder is None and r.vertices.tolist() == [9, 5]
    r = rank_grasp_points([5, 9], [0, 10], D, held_vertex=2, near_tolerance=0.05)  # 6 > 5 cm
    assert r.held_shoulder is None and r.vertices.tolist() == [9, 5]
    r = rank_grasp_points([5, 9], [0, 10], D, held_vertex=3)  # 9 cm <= the default 10 cm
    assert r.held_shoulder == 0 and r.targets.tolist() == [10]
    r = rank_grasp_points([3, 4, 9], [0, 10], D, held_vertex=2, min_separation=0.06)
    assert r.vertices.tolist() == [9] and r.dropped.tolist() == [3, 4]


def test_repeated_shoulder_is_a_single_target():
    D = strip()  # the procedure passes (other, other) once one shoulder is held
    r = rank_grasp_points([2, 8], [10, 10], D, held_vertex=0)
    assert r.targets.tolist() == [10] and r.vertices.tolist() == [8, 2]


def test_empty_candidates_and_invariance_to_order():
    D = square_grid()
    r = rank_grasp_points([], [0, 4], D, held_vertex=12)
    assert len(r) == 0 and r.best is None and r.distances.shape == (0,)
    cands = np.array([3, 7, 11, 15, 19, 23, 24, 18])
    a = rank_grasp_points(cands, [0, 4], D, held_vertex=20)
    b = rank_grasp_points(cands[::-1], [0, 4], D, held_vertex=20)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    assert np.all(np.diff(a.distances) >= 0)


def test_greedy_policy_protocol():
    D = strip()
    policy = GreedyPolicy()
    assert isinstance(policy, GraspPointPolicy)
    r = policy.rank(np.array([1, 5, 9]), 1, (0, 10), D)
    np.testing.assert_array_equal(
        r.vertices, rank_grasp_points([1, 5, 9], [0, 10], D, held_vertex=1).vertices
    )

    class Farthest:
        def rank(self, candidates, held_vertex, shoulders, geodesics):
            r = rank_grasp_points(candidates, shoulders, geodesics, held_vertex=held_vertex)
            return GraspPointRanking(
                r.vertices[::-1], r.distances[::-1], r.targets, None, r.dropped
            )

    assert isinstance(Farthest(), GraspPointPolicy)
    assert Farthest().rank([5, 9], 1, (0, 10), D).vertices.tolist() == [5, 9]


def test_errors():
    D = strip()
    with pytest.raises(
        InvalidInputError, match=r"candidate_vertices: expected indices in \[0, 11\)"
    ):
        rank_grasp_points([3, 11], [0, 10], D)
    with pytest.raises(InvalidInputError, match="candidate_vertices: expected indices >= 0"):
        rank_grasp_points([-1], [0, 10], D)
    with pytest.raises(InvalidInputError, match=r"shoulder_vertices: expected shape \(2,\)"):
        rank_grasp_points([3], [0, 5, 10], D)
    with pytest.raises(InvalidInputError, match=r"held_vertex: expected indices in \[0, 11\)"):
        rank_grasp_points([3], [0, 10], D, held_vertex=20)
    with pytest.raises(InvalidInputError, match="geodesics: expected a square"):
        rank_grasp_points([3], [0, 10], D[:3])
    Dn = D.copy()
    Dn[1, 1] = np.nan
    with pytest.raises(InvalidInputError, match="geodesics: contains 1 NaN"):
        rank_grasp_points([3], [0, 10], Dn)
    with pytest.raises(InvalidInputError, match="near_tolerance: expected a finite value >= 0"):
        rank_grasp_points([3], [0, 10], D, near_tolerance=-0.1)
    with pytest.raises(InvalidInputError, match="min_separation: expected a finite value >= 0"):
        GreedyPolicy(min_separation=np.inf)


def test_default_mesh_greedy_choice():
    from clothfold.garment import load_tshirt_mesh
    from clothfold.geodesic import mesh_geodesics

    mesh = load_tshirt_mesh()
    D = mesh_geodesics(mesh)
    left, right = mesh.shoulder_vertices
    cands = mesh.marker_vertex_array(mesh.marker_ids)
    r = GreedyPolicy().rank(cands, left, mesh.shoulder_vertices, D)
    assert r.held_shoulder == 0 and r.targets.tolist() == [right]
    assert r.best == cands[np.argmin(D[right, cands])]
    np.testing.assert_allclose(r.distances, np.sort(D[right, cands]))
    # held at the hem: the candidate nearest to either shoulder comes first
    hem = int(mesh.openings["hem"][0])
    r = GreedyPolicy().rank(cands, hem, mesh.shoulder_vertices, D)
    assert r.held_shoulder is None
    assert r.best == cands[np.argmin(np.minimum(D[left, cands], D[right, cands]))]
