import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from clothfold.errors import InvalidInputError
from clothfold.estimation import (
    DEFAULT_SHRINK,
    DEFAULT_SHRINK_RANGE,
    DEFAULT_SIGMA0,
    DEFAULT_SIGMA_SLOPE,
    SHRINK_GRID,
    ShoulderGraspCheck,
    VertexEstimate,
    estimate_grasped_vertex,
    estimate_held_pair,
    grasp_target_prior,
    shrink_grid,
    simulate_hanging_markers,
    verify_shoulder_grasp,
)
from clothfold.geodesic import GeodesicSolver


def flat_grid(n=13, size=0.6):
    t = np.linspace(0.0, size, n)
    X, Z = np.meshgrid(t, t, indexing="ij")
    V = np.stack([X.ravel(), np.zeros(n * n), Z.ravel()], axis=1)
    idx = np.arange(n * n).reshape(n, n)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    F = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return V, F


@pytest.fixture(scope="module")
def grid_table():
    V, F = flat_grid()
    D = GeodesicSolver(V, F).distances(np.arange(len(V)))
    return V, 0.5 * (D + D.T)


def strip(n=5, step=0.1):
    return np.abs(np.subtract.outer(np.arange(n), np.arange(n))) * step


# --- known answers -------------------------------------------------------------------------------


def test_strip_known_answer_and_cost_formula():
    D = strip()
    X = [[0.0, 0.0, -0.2], [0.0, 0.01, -0.19], [0.0, 0.0, -0.1]]
    mv = [0, 4, 1]
    est = estimate_grasped_vertex(
        X, mv, [0, 0, 0], D[mv], sigma0=0.01, sigma_slope=0.1, shrink=DEFAULT_SHRINK
    )
    assert isinstance(est, VertexEstimate)
    assert est.vertex == 2 and est.n_markers == 3 and est.shrink == DEFAULT_SHRINK
    e = np.linalg.norm(np.asarray(X), axis=1)
    G = D[mv]
    r = (e[:, None] - (1 - DEFAULT_SHRINK) * G) / (0.01 + 0.1 * G)
    np.testing.assert_allclose(est.cost, 0.5 * (r**2).sum(0))
    # the default: the shrink a nuisance, uniform on a range, marginalised on a grid
    marg = estimate_grasped_vertex(X, mv, [0, 0, 0], G, sigma0=0.01, sigma_slope=0.1)
    grid = shrink_grid(DEFAULT_SHRINK_RANGE)
    assert len(grid) == SHRINK_GRID and grid.min() > 0 and grid.max() < 0.15
    per = np.array(
        [0.5 * (((e[:, None] - (1 - c) * G) / (0.01 + 0.1 * G)) ** 2).sum(0) for c in grid]
    )
    np.testing.assert_allclose(marg.cost, -np.log(np.exp(-per).mean(axis=0)))
    w = np.exp(-per[:, marg.vertex])
    assert marg.vertex == 2 and marg.shrink == pytest.approx((grid * w).sum() / w.sum())
    paper = estimate_grasped_vertex(X, mv, [0, 0, 0], G, sigma0=0.01, sigma_slope=0.1, shrink=0)
    r0 = (e[:, None] - G) / (0.01 + 0.1 * G)
    np.testing.assert_allclose(paper.cost, 0.5 * (r0**2).sum(0))
    logged = estimate_grasped_vertex(
        X, mv, [0, 0, 0], G, sigma0=0.01, sigma_slope=0.1, shrink=0, log_sigma_term=True
    )
    np.testing.assert_allclose(logged.cost - paper.cost, np.log(0.01 + 0.1 * G).sum(0))
    with pytest.raises(ValueError):
        est.cost[0] = 0.0


def test_exact_observation_recovers_every_vertex(grid_table):
    V, D = grid_table
    markers = np.array([0, 12, 84, 156, 168, 40, 130])
    for held in range(0, len(V), 7):
        obs = simulate_hanging_markers(D, held, markers, rng=held, slack=(0, 0), noise=0.0)
        est = estimate_grasped_vertex(
            obs.marker_positions, markers, obs.gripper_position, D[markers], shrink=0.0
        )
        assert est.vertex == held


def test_best_and_posterior(grid_table):
    V, D = grid_table
    markers = np.array([0, 12, 156, 168])
    obs = simulate_hanging_markers(D, 60, markers, rng=1)
    est = estimate_grasped_vertex(obs.marker_positions, markers, obs.gripper_position, D[markers])
    top = est.best(6)
    assert top.shape == (6,) and top[0] == est.vertex
    assert np.all(np.diff(est.cost[top]) >= 0)
    assert np.all(est.cost[top[-1]] <= np.delete(est.cost, top))
    p = est.posterior()
    assert p.shape == (len(V),) and np.isclose(p.sum(), 1.0) and np.argmax(p) == est.vertex
    # top-k with probabilities, the entropy, the mass near the estimate
    v, pk = est.top(6)
    assert np.array_equal(v, top) and np.allclose(pk, p[top]) and np.all(np.diff(pk) <= 0)
    assert 0.0 <= est.entropy <= np.log(len(V))
    assert est.mass_within(D, 0.0) == pytest.approx(p[est.vertex])
    assert est.mass_within(D[est.vertex], 10.0) == pytest.approx(1.0)
    near = est.mass_within(D, 0.06)
    assert p[est.vertex] <= near <= 1.0
    with pytest.raises(InvalidInputError, match="geodesics"):
        est.mass_within(D[:3], 0.1)
    with pytest.raises(InvalidInputError, match="radius"):
        est.mass_within(D, -1.0)
    with pytest.raises(InvalidInputError, match=r"k: expected an integer in \[1, 169\]"):
        est.best(0)
    with pytest.raises(InvalidInputError, match="k: expected an integer"):
        est.best(170)


def test_hit_rate_on_flat_grid(grid_table):
    V, D = grid_table
    rng = np.random.default_rng(0)
    markers = rng.choice(len(V), 25, replace=False)
    hits = 0
    trials = 150
    for _ in range(trials):
        held = int(rng.integers(len(V)))
        seen = rng.choice(markers, int(rng.integers(4, 9)), replace=False)
        obs = simulate_hanging_markers(D, held, seen, rng=rng)
        est = estimate_grasped_vertex(obs.marker_positions, seen, obs.gripper_position, D[seen])
        hits += D[held, est.vertex] <= 0.05 + 1e-9  # one edge of the grid
    assert hits / trials >= 0.95  # measured 0.987; the paper's shrink=0 gives 0.87


# --- invariances ---------------------------------------------------------------------------------


def test_rigid_motion_and_permutation_invariance(grid_table):
    _, D = grid_table
    markers = np.array([3, 30, 77, 100, 150, 161])
    obs = simulate_hanging_markers(D, 90, markers, rng=5)
    base = estimate_grasped_vertex(obs.marker_positions, markers, obs.gripper_position, D[markers])
    R = Rotation.random(random_state=np.random.default_rng(2)).as_matrix()
    t = np.array([0.3, -1.0, 2.0])
    moved = estimate_grasped_vertex(
        obs.marker_positions @ R.T + t, markers, R @ obs.gripper_position + t, D[markers]
    )
    np.testing.assert_allclose(moved.cost, base.cost, rtol=1e-9, atol=1e-9)
    assert moved.vertex == base.vertex
    p = np.random.default_rng(4).permutation(len(markers))
    perm = estimate_grasped_vertex(
        obs.marker_positions[p], markers[p], obs.gripper_position, D[markers[p]]
    )
    np.testing.assert_allclose(perm.cost, base.cost, rtol=1e-12)
    assert perm.vertex == base.vertex


# --- validation ----------------------------------------------------------------------------------


def test_estimate_errors():
    D = strip()
    X = np.array([[0.0, 0.0, -0.2], [0.0, 0.0, -0.2], [0.0, 0.0, -0.1]])
    G = D[[0, 4, 1]]
    ok = dict(
        marker_positions=X, marker_vertices=[0, 4, 1], gripper_position=[0, 0, 0], geodesics=G
    )

    def call(**kw):
        return estimate_grasped_vertex(**{**ok, **kw})

    assert call().vertex == 2
    Xn = X.copy()
    Xn[1, 2] = np.nan
    with pytest.raises(InvalidInputError, match="marker_positions: contains 1 NaN"):
        call(marker_positions=Xn)
    with pytest.raises(InvalidInputError, match="gripper_position: contains"):
        call(gripper_position=[0, np.inf, 0])
    with pytest.raises(InvalidInputError, match=r"marker_positions: expected shape \(N, 3\)"):
        call(marker_positions=X[:, :2])
    with pytest.raises(InvalidInputError, match=r"gripper_position: expected shape \(3,\)"):
        call(gripper_position=[0, 0])
    with pytest.raises(InvalidInputError, match="mismatched lengths"):
        call(marker_vertices=[0, 4, 1, 2])
    with pytest.raises(InvalidInputError, match=r"marker_vertices: expected indices in \[0, 5\)"):
        call(marker_vertices=[0, 5, 1])
    with pytest.raises(InvalidInputError, match="marker_vertices: expected indices >= 0"):
        call(marker_vertices=[-1, 4, 1])
    with pytest.raises(InvalidInputError, match="marker_positions: expected at least 1 row"):
        call(marker_positions=np.zeros((0, 3)), marker_vertices=[], geodesics=np.zeros((0, 5)))
    with pytest.raises(InvalidInputError, match=r"geodesics: expected shape \(K, V\) with K = 3"):
        call(geodesics=D)
    with pytest.raises(InvalidInputError, match="geodesics: row 0 is not the distance field"):
        call(geodesics=G[::-1])
    Gn = G.copy()
    Gn[0, 2] = np.nan
    with pytest.raises(InvalidInputError, match="geodesics: contains 1 NaN"):
        call(geodesics=Gn)
    with pytest.raises(InvalidInputError, match="geodesics: expected distances >= 0"):
        call(geodesics=G - 1.0)
    with pytest.raises(InvalidInputError, match="sigma0: expected a finite value > 0"):
        call(sigma0=0.0)
    with pytest.raises(InvalidInputError, match="sigma_slope: expected a finite value >= 0"):
        call(sigma_slope=-0.1)
    with pytest.raises(InvalidInputError, match=r"shrink: expected a value in \[-0.5, 1\)"):
        call(shrink=1.0)


# --- shoulder verification -----------------------------------------------------------------------


def test_verify_shoulder_grasp_known_answers():
    D = strip(9, 0.03)  # 3 cm edges, shoulders at the ends
    sh = (0, 8)
    res = verify_shoulder_grasp(0, 8, sh, D)
    assert isinstance(res, ShoulderGraspCheck)
    assert res.ok and res.shoulder_of == (0, 1) and res.distances == (0.0, 0.0)
    res = verify_shoulder_grasp(7, 1, sh, D)  # swapped, one edge off each
    assert res.ok and res.shoulder_of == (1, 0)
    np.testing.assert_allclose(res.distances, (0.03, 0.03))
    res = verify_shoulder_grasp(0, 4, sh, D)  # b four edges (12 cm) off: beyond 10 cm
    assert not res.ok and res.shoulder_of == (0, 1)
    np.testing.assert_allclose(res.distances, (0.0, 0.12))
    assert verify_shoulder_grasp(0, 5, sh, D).ok  # three edges (9 cm): within the default 10 cm
    assert not verify_shoulder_grasp(0, 6, sh, D, tolerance=0.05).ok
    res = verify_shoulder_grasp(0, 1, sh, D)  # both at the left shoulder
    assert not res.ok
    assert max(res.distances) >= 0.21
    est = VertexEstimate(vertex=8, cost=np.zeros(9), n_markers=3)
    assert verify_shoulder_grasp(est, 0, sh, D).shoulder_of == (1, 0)


def test_verify_shoulder_grasp_errors():
    D = strip(9, 0.03)
    with pytest.raises(InvalidInputError, match="shoulder_vertices: expected two different"):
        verify_shoulder_grasp(0, 8, (0, 0), D)
    with pytest.raises(InvalidInputError, match=r"shoulder_vertices: expected indices in \[0, 9\)"):
        verify_shoulder_grasp(0, 8, (0, 9), D)
    with pytest.raises(InvalidInputError, match=r"estimate_a: expected indices in \[0, 9\)"):
        verify_shoulder_grasp(12, 8, (0, 8), D)
    with pytest.raises(InvalidInputError, match="estimate_b: estimate over 5 vertices"):
        verify_shoulder_grasp(0, VertexEstimate(1, np.zeros(5), 2), (0, 8), D)
    with pytest.raises(InvalidInputError, match=r"geodesics_or_mesh: expected a square"):
        verify_shoulder_grasp(0, 8, (0, 8), D[:4])
    with pytest.raises(InvalidInputError, match="tolerance: expected a finite value > 0"):
        verify_shoulder_grasp(0, 8, (0, 8), D, tolerance=-1)


# --- the hanging-observation simulator -----------------------------------------------------------


def test_simulate_hanging_markers_model(grid_table):
    V, D = grid_table
    markers = np.arange(0, len(V), 5)
    g = np.array([0.2, -0.1, 1.5])
    obs = simulate_hanging_markers(
        D, 84, markers, gripper_position=g, rng=3, slack=(0.0, 0.15), noise=0.0, cone=0.2
    )
    rel = obs.marker_positions - g
    dist = np.linalg.norm(rel, axis=1)
    d = D[84, markers]
    assert np.all(dist <= d + 1e-12) and np.all(dist >= 0.85 * d - 1e-12)
    far = dist > 1e-9
    angle = np.arccos(-rel[far, 2] / dist[far])
    assert np.all(angle <= 0.2 + 1e-9) and angle.max() > 0.1
    assert obs.held_vertex == 84
    np.testing.assert_array_equal(obs.marker_vertices, markers)
    again = simulate_hanging_markers(
        D, 84, markers, gripper_position=g, rng=3, slack=(0.0, 0.15), noise=0.0, cone=0.2
    )
    np.testing.assert_array_equal(again.marker_positions, obs.marker_positions)
    straight = simulate_hanging_markers(D, 84, markers, rng=0, slack=(0, 0), noise=0.0, cone=0.0)
    np.testing.assert_allclose(straight.marker_positions[:, :2], 0.0, atol=1e-12)
    np.testing.assert_allclose(1.0 - straight.marker_positions[:, 2], d, atol=1e-12)


def test_simulate_hanging_markers_errors(grid_table):
    _, D = grid_table
    with pytest.raises(InvalidInputError, match=r"held_vertex: expected indices in \[0, 169\)"):
        simulate_hanging_markers(D, 169, [0, 1], rng=0)
    with pytest.raises(InvalidInputError, match="marker_vertices: expected at least 1 row"):
        simulate_hanging_markers(D, 0, [], rng=0)
    with pytest.raises(InvalidInputError, match=r"slack: expected -0\.5 <= lo <= hi < 1"):
        simulate_hanging_markers(D, 0, [1], rng=0, slack=(0.2, 0.1))
    with pytest.raises(
        InvalidInputError, match=r"slack: expected -0.5 <= lo <= hi < 1, got \[-0.6"
    ):
        simulate_hanging_markers(D, 0, [1], rng=0, slack=(-0.6, 0.1))
    with pytest.raises(InvalidInputError, match="noise: expected a finite value >= 0"):
        simulate_hanging_markers(D, 0, [1], rng=0, noise=np.nan)
    with pytest.raises(InvalidInputError, match="cone: expected a half-angle"):
        simulate_hanging_markers(D, 0, [1], rng=0, cone=2.0)
    with pytest.raises(InvalidInputError, match=r"rng: expected numpy\.random\.Generator"):
        simulate_hanging_markers(D, 0, [1], rng="seed")


# --- the default T-shirt mesh: the paper's hanging model -----------------------------------------


@pytest.fixture(scope="module")
def tshirt_table():
    from clothfold.garment import load_tshirt_mesh
    from clothfold.geodesic import mesh_geodesics

    mesh = load_tshirt_mesh()
    return mesh, mesh_geodesics(mesh)


def _hit_rate(mesh, D, n_seen, trials, seed, **kw):
    rng = np.random.default_rng(seed)
    markers = mesh.marker_vertex_array(mesh.marker_ids)
    hits = 0
    for _ in range(trials):
        held = int(rng.integers(mesh.n_vertices))
        seen = rng.choice(markers, int(rng.integers(*n_seen)), replace=False)
        obs = simulate_hanging_markers(D, held, seen, rng=rng)
        est = estimate_grasped_vertex(
            obs.marker_positions, seen, obs.gripper_position, D[seen], **kw
        )
        hits += D[held, est.vertex] <= mesh.edge_length + 1e-9
    return hits / trials


def test_default_mesh_hit_rate(tshirt_table):
    mesh, D = tshirt_table
    # 6–12 markers seen: measured 0.96–0.97 (benchmarks/bench_core.py)
    assert _hit_rate(mesh, D, (6, 13), 300, seed=0) >= 0.95


def test_default_mesh_hit_rate_four_markers(tshirt_table):
    mesh, D = tshirt_table
    # exactly 4 markers: ~0.83–0.86, the information limit of the model (the exact likelihood
    # of the simulated observation does no better); the paper's zero-shift model gets ~0.57
    ours = _hit_rate(mesh, D, (4, 5), 200, seed=1)
    paper = _hit_rate(mesh, D, (4, 5), 200, seed=1, shrink=0.0)
    assert ours >= 0.75
    assert ours >= paper + 0.15


def test_default_mesh_shoulder_verification(tshirt_table):
    mesh, D = tshirt_table
    rng = np.random.default_rng(5)
    markers = mesh.marker_vertex_array(mesh.marker_ids)
    left, right = mesh.shoulder_vertices

    def estimate(held):
        seen = rng.choice(markers, 10, replace=False)
        obs = simulate_hanging_markers(D, held, seen, rng=rng)
        return estimate_grasped_vertex(obs.marker_positions, seen, obs.gripper_position, D[seen])

    ok = verify_shoulder_grasp(estimate(right), estimate(left), mesh.shoulder_vertices, mesh)
    assert ok.ok and ok.shoulder_of == (1, 0)
    hem = int(mesh.openings["hem"][0])
    bad = verify_shoulder_grasp(estimate(left), estimate(hem), mesh.shoulder_vertices, D)
    assert not bad.ok and bad.distances[1] > 0.3


def test_prior_cost_and_grasp_target_prior():
    from clothfold.estimation import grasp_target_prior

    D = strip(9, 0.03)
    # one marker at vertex 4, 6 cm below: vertices 2 and 6 explain it equally well
    X = np.array([[0.0, 0.0, -0.06]])
    mv = np.array([4])
    with pytest.raises(InvalidInputError, match="marker_positions: expected at least 3 markers"):
        estimate_grasped_vertex(X, mv, np.zeros(3), D[mv], shrink=0.0)  # no prior: ambiguous
    with_prior = estimate_grasped_vertex(
        X, mv, np.zeros(3), D[mv], shrink=0.0, prior_cost=grasp_target_prior(D[6])
    )
    assert with_prior.vertex == 6
    r = (0.06 - D[4]) / (DEFAULT_SIGMA0 + DEFAULT_SIGMA_SLOPE * D[4])
    np.testing.assert_allclose(with_prior.cost - 0.5 * r**2, grasp_target_prior(D[6]))
    c = grasp_target_prior(D[0], sigma=0.03, miss_rate=0.2)
    assert c[0] == 0.0 and np.all(np.diff(c) > 0) and c.max() <= -np.log(0.2) + 1e-12
    with pytest.raises(InvalidInputError, match=r"prior_cost: expected shape \(9,\)"):
        estimate_grasped_vertex(X, mv, np.zeros(3), D[mv], prior_cost=np.zeros(8))
    with pytest.raises(InvalidInputError, match="prior_cost: expected values >= 0"):
        estimate_grasped_vertex(X, mv, np.zeros(3), D[mv], prior_cost=-np.ones(9))
    with pytest.raises(InvalidInputError, match="prior_cost"):
        estimate_grasped_vertex(X, mv, np.zeros(3), D[mv], prior_cost=np.full(9, np.nan))
    with pytest.raises(InvalidInputError, match="miss_rate"):
        grasp_target_prior(D[0], miss_rate=1.5)
    with pytest.raises(InvalidInputError, match="geodesics_to_target"):
        grasp_target_prior(-D[0])


# --- issue 18: too few markers, all-infinite costs -----------------------------------------------


def test_fewer_than_min_markers_is_refused():
    from clothfold.estimation import MIN_MARKERS

    assert MIN_MARKERS == 3
    D = strip()
    X = np.array([[0.0, 0.0, -0.2], [0.0, 0.0, -0.1], [0.0, 0.0, -0.2]])
    mv = np.array([0, 1, 4])
    assert estimate_grasped_vertex(X, mv, [0, 0, 0], D[mv]).vertex == 2
    for k in (1, 2):  # one distance leaves a ring of vertices, two a pair of mirror images
        with pytest.raises(
            InvalidInputError, match=f"marker_positions: expected at least 3 markers.*got {k}"
        ):
            estimate_grasped_vertex(X[:k], mv[:k], [0, 0, 0], D[mv[:k]])


def test_all_infinite_costs_give_no_vertex():
    D = strip()
    X = np.array([[0.0, 0.0, -0.21], [0.0, 0.0, -0.13], [0.0, 0.0, -0.17]])
    mv = np.array([0, 1, 4])
    # sigma0 so small that every squared residual overflows: no vertex is more likely than another
    with pytest.raises(InvalidInputError, match="every vertex has an infinite cost"):
        estimate_grasped_vertex(X, mv, [0, 0, 0], D[mv], sigma0=1e-300, sigma_slope=0.0)
    with pytest.raises(InvalidInputError, match="every vertex has an infinite cost"):
        estimate_grasped_vertex(X * 1e160, mv, [0, 0, 0], D[mv])


def test_shrink_range_holds_where_a_fixed_shrink_fails(tshirt_table):
    # the paper's hanging model with little and with much slack: the marginalised shrink hits
    # in both, a fixed shrink tuned to one (0.075) or the paper's 0 misses in the other
    mesh, D = tshirt_table
    edge = mesh.edge_length
    markers = mesh.marker_vertex_ids
    rng = np.random.default_rng(3)
    hits = {}
    shrinks: dict[tuple[float, float], list[float]] = {}
    for slack in ((0.0, 0.03), (0.12, 0.15)):
        shrinks[slack] = []
        for name in ("paper", "fixed", "range"):
            hits[slack, name] = 0
        for _ in range(60):
            held = int(rng.integers(mesh.n_vertices))
            seen = rng.choice(markers, 8, replace=False)
            obs = simulate_hanging_markers(D, held, seen, rng=rng, slack=slack)
            for name, shrink in (("paper", 0.0), ("fixed", DEFAULT_SHRINK), ("range", None)):
                kw = {} if shrink is None else {"shrink": shrink}
                est = estimate_grasped_vertex(
                    obs.marker_positions, seen, obs.gripper_position, D[seen], **kw
                )
                hits[slack, name] += D[est.vertex, held] <= edge + 1e-9
                if name == "range":
                    shrinks[slack].append(est.shrink)
    for slack in ((0.0, 0.03), (0.12, 0.15)):
        assert hits[slack, "range"] >= 54  # 90 %
    assert hits[(0.12, 0.15), "paper"] <= 45
    assert hits[(0.0, 0.03), "fixed"] < hits[(0.0, 0.03), "range"]
    # the shrink at the estimate follows the slack (its posterior mean, weakly identified)
    assert np.mean(shrinks[(0.0, 0.03)]) < 0.05 and np.mean(shrinks[(0.12, 0.15)]) > 0.1


def test_a_range_reaching_into_stretch_holds_for_stretchy_cloth(tshirt_table):
    # elastic cloth stretched 10-15 % by its weight (negative slack): the default range, which
    # only shortens, and the paper's 0 miss often; a range that reaches into stretch does not,
    # and its posterior shrink is the stretch
    mesh, D = tshirt_table
    edge = mesh.edge_length
    rng = np.random.default_rng(5)
    hits = {"default": 0, "paper": 0, "stretch": 0}
    shrinks = []
    for _ in range(60):
        held = int(rng.integers(mesh.n_vertices))
        seen = rng.choice(mesh.marker_vertex_ids, 8, replace=False)
        obs = simulate_hanging_markers(D, held, seen, rng=rng, slack=(-0.15, -0.1))
        for name, kw in (
            ("default", {}),
            ("paper", {"shrink": 0.0}),
            ("stretch", {"shrink": (-0.2, 0.15)}),
        ):
            est = estimate_grasped_vertex(
                obs.marker_positions, seen, obs.gripper_position, D[seen], **kw
            )
            hits[name] += D[est.vertex, held] <= edge + 1e-9
            if name == "stretch":
                shrinks.append(est.shrink)
    assert hits["stretch"] >= 57  # 95 % (60 of 60 when written)
    assert hits["default"] <= 45 and hits["paper"] <= 50  # 39 and 44
    assert -0.15 < np.mean(shrinks) < -0.08


def test_shrink_argument_is_checked():
    D = strip()
    X = [[0.0, 0.0, -0.2], [0.0, 0.01, -0.19], [0.0, 0.0, -0.1]]
    for bad in ((0.2, 0.1), (0.0, 1.0), (-0.6, 0.1), 1.0, -0.6, (0.1,)):
        with pytest.raises(InvalidInputError, match="shrink"):
            estimate_grasped_vertex(X, [0, 4, 1], [0, 0, 0], D[[0, 4, 1]], shrink=bad)
    assert len(shrink_grid([0.0, 0.1])) == SHRINK_GRID and shrink_grid(0.05).tolist() == [0.05]
    assert np.allclose(shrink_grid((0.1, 0.1)), 0.1)


def _two_point_hang(D, a, b, markers, xa, xb, rng, slack=(0.0, 0.1), noise=0.003):
    """Markers of an inextensible sheet held at vertices a and b (grippers at xa, xb): each at
    the lowest point within (1 - u) times its geodesic distance of both grippers (straight below
    one gripper when that is within reach of the other, else where both are taut)."""
    down = np.array([0.0, 0.0, -1.0])
    out = []
    for m in markers:
        u = rng.uniform(*slack)
        ra, rb = (1 - u) * D[m, a], (1 - u) * D[m, b]
        if np.linalg.norm(xa + ra * down - xb) <= rb:
            p = xa + ra * down
        elif np.linalg.norm(xb + rb * down - xa) <= ra:
            p = xb + rb * down
        else:
            c = xb - xa
            L = np.linalg.norm(c)
            e = c / L
            t = (L**2 + ra**2 - rb**2) / (2 * L)
            d = down - (down @ e) * e
            p = xa + t * e + np.sqrt(max(ra**2 - t**2, 0.0)) * d / np.linalg.norm(d)
        out.append(p)
    return np.asarray(out) + rng.normal(0.0, noise, (len(markers), 3))


def test_pair_estimate_recovers_both_held_vertices(grid_table):
    V, D = grid_table
    rng = np.random.default_rng(0)
    top = np.flatnonzero(np.isclose(V[:, 2], V[:, 2].max()))
    hits = trials = 0
    while trials < 16:
        a, b = (int(v) for v in rng.choice(top, 2, replace=False))
        if D[a, b] < 0.2:
            continue
        trials += 1
        xa = np.array([0.0, 0.0, 1.0])
        xb = xa + np.array([0.0, 0.9 * D[a, b], 0.0])  # a little closer than the cloth
        markers = rng.choice(len(V), 24, replace=False)
        X = _two_point_hang(D, a, b, markers, xa, xb, rng)
        pe = estimate_held_pair(X, markers, np.stack([xa, xb]), D)
        assert pe.cost.shape == (len(V), len(V)) and pe.n_markers == 24
        hits += D[pe.vertices[0], a] <= 0.051 and D[pe.vertices[1], b] <= 0.051
        pa, pb = pe.marginals()
        assert np.isclose(pa.sum(), 1.0) and np.isclose(pb.sum(), 1.0)
        assert np.argmax(pe.posterior()) == np.ravel_multi_index(pe.vertices, pe.cost.shape)
    assert hits >= 15  # both within one edge (5 cm)


def test_pair_estimate_says_when_both_shoulders_are_held(grid_table):
    # the statistic of the verification: probability that the grippers hold two given vertices
    V, D = grid_table
    rng = np.random.default_rng(1)
    top = np.flatnonzero(np.isclose(V[:, 2], V[:, 2].max()))
    s0, s1 = int(top[1]), int(top[-2])  # two "shoulders"
    xa = np.array([0.0, 0.0, 1.0])
    xb = xa + np.array([0.0, 0.9 * D[s0, s1], 0.0])
    markers = rng.choice(len(V), 24, replace=False)
    held = estimate_held_pair(
        _two_point_hang(D, s0, s1, markers, xa, xb, rng), markers, np.stack([xa, xb]), D
    )
    assert held.mass_at([s0, s1], D, 0.06) > 0.9
    assert held.mass_at([s1, s0], D, 0.06) == pytest.approx(held.mass_at([s0, s1], D, 0.06))
    # gripper b 0.2 m below its shoulder: a near miss
    low = int(np.argmin(np.abs(D[s1] - 0.2) + 10 * (D[s0] < D[s1])))
    missed = estimate_held_pair(
        _two_point_hang(D, s0, low, markers, xa, xb, rng), markers, np.stack([xa, xb]), D
    )
    assert missed.mass_at([s0, s1], D, 0.06) < 0.1
    assert 0.0 <= missed.mass_at([s0, s1], D, 10.0) <= 1.0 + 1e-9
    with pytest.raises(InvalidInputError, match="shoulders"):
        held.mass_at([s0, s0], D, 0.1)
    with pytest.raises(InvalidInputError, match="radius"):
        held.mass_at([s0, s1], D, -0.1)


def test_pair_estimate_ignores_an_outlier_and_checks_its_inputs(grid_table):
    V, D = grid_table
    rng = np.random.default_rng(2)
    top = np.flatnonzero(np.isclose(V[:, 2], V[:, 2].max()))
    a, b = int(top[0]), int(top[-1])
    xa, xb = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.55, 1.0])
    markers = rng.choice(len(V), 20, replace=False)
    X = _two_point_hang(D, a, b, markers, xa, xb, rng)
    clean = estimate_held_pair(X, markers, np.stack([xa, xb]), D).vertices
    X[0] += [0.0, 0.0, -2.0]  # a wrong decode, two metres off
    assert estimate_held_pair(X, markers, np.stack([xa, xb]), D).vertices == clean
    G = np.stack([xa, xb])
    with pytest.raises(InvalidInputError, match="marker_positions"):
        estimate_held_pair(X[:2], markers[:2], G, D)
    with pytest.raises(InvalidInputError, match="gripper_positions"):
        estimate_held_pair(X, markers, G[:1], D)
    with pytest.raises(InvalidInputError, match="geodesics"):
        estimate_held_pair(X, markers, G, D[:, :-1])
    with pytest.raises(InvalidInputError, match="marker_vertices"):
        estimate_held_pair(X, markers[:-1], G, D)
    with pytest.raises(InvalidInputError, match="stretch_sigma"):
        estimate_held_pair(X, markers, G, D, stretch_sigma=0)
    with pytest.raises(InvalidInputError, match="outlier_cost"):
        estimate_held_pair(X, markers, G, D, outlier_cost=-1)


def test_pair_prior_decides_what_few_markers_cannot(grid_table):
    # a presentation that shows few markers, all hanging from gripper b: gripper a's vertex is
    # left open by them; a prior on it (e.g. from a scan made while a alone held the cloth)
    # decides it, and a constant prior changes nothing
    V, D = grid_table
    rng = np.random.default_rng(5)
    top = np.flatnonzero(np.isclose(V[:, 2], V[:, 2].max()))
    a, b = int(top[0]), int(top[-1])
    xa, xb = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.9 * D[a, b], 1.0])
    near_b = np.flatnonzero(D[b] < 0.25)
    markers = rng.choice(near_b[D[near_b, a] > D[near_b, b]], 5, replace=False)
    X = _two_point_hang(D, a, b, markers, xa, xb, rng)
    G = np.stack([xa, xb])
    plain = estimate_held_pair(X, markers, G, D)
    prior_a = grasp_target_prior(D[a], sigma=0.03, miss_rate=1e-3)
    with_prior = estimate_held_pair(X, markers, G, D, prior_cost=(prior_a, None))
    assert with_prior.vertices[0] == a and D[with_prior.vertices[1], b] <= 0.051
    pa_plain, _ = plain.marginals()
    pa_prior, _ = with_prior.marginals()
    assert pa_prior[a] > 0.5 > pa_plain[a]
    assert with_prior.mass_at([a, b], D, 0.06) > plain.mass_at([a, b], D, 0.06)
    # the prior is the cost it adds: a constant prior (any level) leaves the posterior as it was
    flat = estimate_held_pair(X, markers, G, D, prior_cost=(np.full(len(V), 7.0), None))
    assert flat.vertices == plain.vertices
    assert np.allclose(flat.posterior(), plain.posterior())
    # the same prior on gripper b's side acts on the columns
    swapped = estimate_held_pair(X, markers, G[::-1], D, prior_cost=(None, prior_a))
    assert swapped.vertices[1] == a
    for bad, match in (
        ((prior_a,), "prior_cost: expected a pair"),
        (prior_a, "prior_cost: expected a pair"),
        ((prior_a[:-1], None), r"prior_cost\[0\]"),
        ((None, np.full(len(V), np.nan)), r"prior_cost\[1\].*NaN"),
        ((None, np.full(len(V), -np.inf)), r"prior_cost\[1\].*-inf"),
        ((np.full(len(V), np.inf), None), r"prior_cost\[0\].*all inf"),
    ):
        with pytest.raises(InvalidInputError, match=match):
            estimate_held_pair(X, markers, G, D, prior_cost=bad)


def test_marker_estimator_estimates_the_pair_from_both_grippers_observations(tshirt_table):
    from clothfold.estimation import MarkerEstimator
    from clothfold.perception import Observation

    mesh, D = tshirt_table
    rng = np.random.default_rng(4)
    s0, s1 = (int(v) for v in mesh.shoulder_vertices)
    xa = np.array([0.6, 0.12, 1.35])
    xb = np.array([0.6, -0.12, 1.35])
    ids = rng.choice(np.asarray(mesh.marker_ids), 30, replace=False)
    X = _two_point_hang(D, s0, s1, mesh.marker_vertex_array(ids), xa, xb, rng)
    near_a = np.linalg.norm(X - xa, axis=1) <= np.linalg.norm(X - xb, axis=1)

    def obs(rows, x):  # markers in the frame of a gripper at x (no rotation)
        T = np.eye(4)
        T[:3, 3] = x
        return Observation(ids[rows], X[rows] - x, T)

    est = MarkerEstimator(mesh, D)
    pe = est.estimate_pair(obs(near_a, xa), obs(~near_a, xb))
    assert pe is not None and pe.n_markers == 30
    assert D[pe.vertices[0], s0] <= 0.05 and D[pe.vertices[1], s1] <= 0.05
    assert pe.mass_at([s0, s1], D, 0.10) > 0.9
    # fewer markers than min_markers in both together: no estimate
    few = np.zeros(len(ids), bool)
    few[:2] = True
    assert est.estimate_pair(obs(few, xa), obs(np.zeros(len(ids), bool), xb)) is None
    with pytest.raises(InvalidInputError, match="obs_b"):
        est.estimate_pair(obs(near_a, xa), object())
    # a prior is checked, not mistaken for an overflow (which gives None)
    with pytest.raises(InvalidInputError, match=r"prior_cost\[0\]"):
        est.estimate_pair(obs(near_a, xa), obs(~near_a, xb), prior_cost=(np.zeros(3), None))
    pinned = np.full(len(mesh.vertices), 50.0)
    pinned[s0] = 0.0
    assert (
        est.estimate_pair(obs(near_a, xa), obs(~near_a, xb), prior_cost=(pinned, None)).vertices[0]
        == s0
    )
    # pair_model: the settings estimate_held_pair gets (here: a fixed shrink, a looser penalty)
    from dataclasses import replace

    from clothfold.estimation import estimate_held_pair

    model = {"shrink": 0.0, "stretch_sigma": 0.03}
    tuned = replace(est, pair_model=model).estimate_pair(obs(near_a, xa), obs(~near_a, xb))
    order = np.r_[np.flatnonzero(near_a), np.flatnonzero(~near_a)]
    direct = estimate_held_pair(
        X[order], mesh.marker_vertex_array(ids[order]), np.stack([xa, xb]), D, **model
    )
    assert tuned.vertices == direct.vertices
    np.testing.assert_allclose(tuned.cost, direct.cost, atol=1e-9)
    assert not np.allclose(tuned.cost, pe.cost)  # not the defaults'
    for bad, match in [
        ({"sigma": 0.01}, "pair_model: expected keys"),
        ({"sigma0": -1.0}, r"pair_model\['sigma0'\]"),
        ({"shrink": (0.2, 0.1)}, "shrink"),
        ([("shrink", 0.0)], "pair_model: expected a mapping"),
    ]:
        with pytest.raises(InvalidInputError, match=match):
            MarkerEstimator(mesh, D, pair_model=bad)
