"""The default perception / estimation / planning components on synthetic data with ground truth."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import clothfold
from clothfold.errors import InvalidInputError
from clothfold.estimation import MarkerEstimator, estimate_grasped_vertex, simulate_hanging_markers
from clothfold.geodesic import mesh_geodesics
from clothfold.grasping import CloudGraspPlanner, hairpin_fold_cloud
from clothfold.interface import View
from clothfold.perception import (
    ScanPerceiver,
    default_perceiver,
    detect_fold_lines,
    markers_nearer_to_holder,
    print_colours,
    print_grey_weights,
    views_for_arm,
)
from clothfold.perception.synthetic import accordion_curtain, look_at, render_accordion
from clothfold.procedure import Observation, build_procedure


def _rotz(a):
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])


def _pose(R, t):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def _line_distance(p, a, b):
    d = p - a
    return float(np.linalg.norm(d - (d @ b) * b))


GRIP = np.array([0.0, 0.3, 1.2])
T_CAM = look_at([0.0, -0.45, 1.1], GRIP + np.array([0, 0, -0.15]))


@pytest.fixture(scope="module")
def turning_scan():
    """A curtain held at GRIP, seen by a fixed camera at three gripper yaws (truth: its frame)."""
    cur = accordion_curtain(
        3, panel_width=0.14, height=0.3, z_top=0.0, marker_ids=[5, 6, 7], marker_side=0.06
    )
    views = []
    for k, yaw in enumerate((0.0, 0.25, -0.25)):
        G = _pose(_rotz(yaw), GRIP)
        v = render_accordion(cur, np.linalg.inv(G) @ T_CAM, shape=(240, 320), rng=k)
        views.append(View(v.rgb, v.depth, v.mask, v.intrinsics, T_CAM, G, arm="left"))
    return cur, views


@pytest.fixture(scope="module")
def mesh():
    return clothfold.build_tshirt_mesh(edge_length=0.06)


@pytest.fixture(scope="module")
def geodesics(mesh):
    return mesh_geodesics(mesh)


# ---------------------------------------------------------------------------------- perceiver


def test_markers_fused_in_the_gripper_frame_over_gripper_yaws(turning_scan):
    cur, views = turning_scan
    obs = ScanPerceiver([5, 6, 7], detect_folds=False)(views, "left")
    assert obs.marker_ids.tolist() == [5, 6, 7]
    true = np.array([cur.panel_point(j, 0.5, 0.5) for j in range(3)])  # gripper frame
    assert np.linalg.norm(obs.marker_positions - true, axis=1).max() < 0.006
    # the frame's world pose is where the scan leaves the gripper (the last view's): the
    # procedure maps planned poses to the world with it
    assert not np.allclose(views[0].gripper_pose, views[-1].gripper_pose)
    np.testing.assert_array_equal(obs.gripper_pose, views[-1].gripper_pose)
    assert obs.info["markers_per_view"] == [3, 3, 3]
    # the cloud is registered in the gripper frame too: every point on the zig-zag surface
    pts = obs.points
    assert len(pts) > 200 and obs.normals.shape == pts.shape
    assert np.allclose(np.linalg.norm(obs.normals, axis=1), 1.0)
    xy = cur.vertices
    seg_d = []
    for j in range(cur.n_panels):
        a, b = xy[j], xy[j + 1]
        t = np.clip(((pts[:, :2] - a) @ (b - a)) / ((b - a) @ (b - a)), 0, 1)
        seg_d.append(np.linalg.norm(pts[:, :2] - (a + t[:, None] * (b - a)), axis=1))
    assert np.percentile(np.min(seg_d, axis=0), 95) < 0.005
    assert (pts[:, 2] <= 0.01).all() and (pts[:, 2] >= -0.31).all()


def test_markers_do_not_depend_on_the_world_placement(turning_scan):
    # moving the whole scene (camera and gripper) leaves the gripper-frame result unchanged
    _, views = turning_scan
    M = _pose(_rotz(1.1), [0.4, -0.2, 0.1])
    moved = [
        replace(v, camera_pose=M @ v.camera_pose, gripper_pose=M @ v.gripper_pose) for v in views
    ]
    p = ScanPerceiver([5, 6, 7], detect_folds=False)
    a, b = p(views, "left"), p(moved, "left")
    np.testing.assert_array_equal(a.marker_ids, b.marker_ids)
    np.testing.assert_allclose(a.marker_positions, b.marker_positions, atol=1e-9)


def test_markers_nearer_to_holder_keeps_this_grippers_side():
    X = np.array([[0.05, 0, 0], [0.1, 0, -0.02], [0.2, 0, 0], [0.25, 0.01, 0]])
    for G in (np.eye(4), _pose(_rotz(0.7), [0.3, -0.4, 1.2])):
        obs = Observation(np.array([3, 1, 4, 2]), X, G)
        other = G @ _pose(np.eye(3), [0.3, 0.0, 0.0])  # the other gripper 30 cm along x
        out = markers_nearer_to_holder(obs, other)
        assert out.marker_ids.tolist() == [3, 1]
        np.testing.assert_array_equal(out.marker_positions, X[:2])
        assert out.info["markers_other_side"] == 2
        np.testing.assert_array_equal(out.gripper_pose, G)
    with pytest.raises(InvalidInputError, match="other_gripper_pose"):
        markers_nearer_to_holder(obs, np.eye(3))


def test_verification_views_split_the_markers_between_the_grippers(turning_scan):
    cur, views = turning_scan
    G = views[-1].gripper_pose
    # the other gripper hangs beside marker 7 (gripper frame of the last view)
    true = np.array([cur.panel_point(j, 0.5, 0.5) for j in range(3)])
    o = true[2] + np.array([0.02, 0.0, 0.0])
    other = G @ _pose(np.eye(3), o)
    both = [replace(v, gripper_poses={"left": v.gripper_pose, "right": other}) for v in views]
    p = ScanPerceiver([5, 6, 7], detect_folds=False)
    expected = [i for i, m in zip((5, 6, 7), true, strict=True) if m @ m <= (m - o) @ (m - o)]
    assert 0 < len(expected) < 3 and 7 not in expected
    assert p(both, "left").marker_ids.tolist() == expected
    assert p(views, "left").marker_ids.tolist() == [5, 6, 7]  # one holder: nothing dropped
    q = ScanPerceiver([5, 6, 7], detect_folds=False, split_markers=False)
    assert q(both, "left").marker_ids.tolist() == [5, 6, 7]


def test_marker_cameras_and_min_count_select_observations(turning_scan):
    _, views = turning_scan
    mixed = [views[0], replace(views[1], camera="right_forearm"), views[2]]
    head = ScanPerceiver([5, 6, 7], detect_folds=False, marker_cameras=("head",))(mixed, "left")
    assert head.info["markers_per_view"] == [3, -1, 3]
    assert head.marker_ids.tolist() == [5, 6, 7]
    three = ScanPerceiver([5, 6, 7], detect_folds=False, min_count=3)(views, "left")
    assert three.marker_ids.tolist() == [5, 6, 7]
    four = ScanPerceiver([5, 6, 7], detect_folds=False, min_count=4)(views, "left")
    assert four.marker_ids.shape == (0,) and four.marker_positions.shape == (0, 3)
    # ids not on the shirt are never reported
    only = ScanPerceiver([6], detect_folds=False)(views, "left")
    assert only.marker_ids.tolist() == [6]


def test_fold_lines_lifted_into_the_gripper_frame():
    cur = accordion_curtain(5, marker_ids=[3, 4, 5, 6, 7], z_top=0.0)
    G = _pose(_rotz(0.4), [0.1, 0.05, 1.2])
    T_cam = G @ look_at([0.15, -1.0, -0.15], [0.0, 0.05, -0.25])
    v = render_accordion(cur, np.linalg.inv(G) @ T_cam, rng=0)
    view = View(v.rgb, v.depth, v.mask, v.intrinsics, T_cam, G, arm="right", shadows=True)
    obs = ScanPerceiver([3, 4, 5, 6, 7])([view], "right")
    assert obs.info["fold_lines_per_view"] == [len(obs.fold_lines)] and len(obs.fold_lines) == 4
    found = set()
    for a, b in obs.fold_lines:
        # which true fold (gripper frame): both ends of the lifted line within 1 cm of it
        ends = [a, a + 0.2 * b]
        dist = [max(_line_distance(e, f[0], f[1]) for e in ends) for f in cur.fold_lines]
        j = int(np.argmin(dist))
        assert dist[j] < 0.01
        found.add(j)
    assert found == {0, 1, 2, 3}
    # a view without shadows gives no fold lines
    none = ScanPerceiver([3, 4, 5, 6, 7])([replace(view, shadows=False)], "right")
    assert none.info["fold_lines_per_view"] == [-1] and none.fold_lines.shape == (0, 2, 3)


def test_empty_scan_and_bad_perceiver_options(turning_scan):
    obs = ScanPerceiver([1, 2])([], "left")
    assert obs.marker_ids.shape == (0,) and obs.points.shape == (0, 3)
    for kw, msg in (
        ({"min_count": 0}, "min_count: expected an integer >= 1"),
        ({"voxel_size": np.nan}, "voxel_size"),
        ({"marker_parameters": [1]}, "marker_parameters: expected a mapping"),
        ({"fold_options": "x"}, "fold_options: expected a mapping"),
        ({"fold_grey_weights": [1.0, np.inf, 0.0]}, "fold_grey_weights"),
        ({"fold_grey_weights": [1.0, 2.0]}, "fold_grey_weights"),
    ):
        with pytest.raises(InvalidInputError, match=msg):
            ScanPerceiver([1, 2], **kw)
    with pytest.raises(InvalidInputError, match="known_ids"):
        ScanPerceiver([-1, 2])


# ------------------------------------------------------------------------- print colours


def test_print_grey_weights_equalise_the_print_and_keep_the_shading():
    colours = np.array([[255.0, 255.0, 255.0], [188.0, 206.0, 230.0]])
    w = print_grey_weights(colours)
    np.testing.assert_allclose(colours @ w, [255.0, 255.0])
    for shade in (0.3, 0.7):  # shading scales the colour, and so the grey value
        np.testing.assert_allclose((shade * colours) @ w, [255.0 * shade] * 2)
    assert float(np.zeros(3) @ w) == 0.0
    # one colour: grey is the brightness relative to it
    np.testing.assert_allclose(print_grey_weights([[200.0, 100.0, 50.0]]) @ [200, 100, 50], 255)
    with pytest.raises(InvalidInputError, match=r"colours: expected shape \(N, 3\)"):
        print_grey_weights([[1.0, 2.0]])
    with pytest.raises(InvalidInputError, match="colours: expected RGB values in"):
        print_grey_weights([[300.0, 0.0, 0.0]])
    with pytest.raises(InvalidInputError, match="black"):
        print_grey_weights([[0.0, 0.0, 0.0]])
    with pytest.raises(InvalidInputError, match="colours"):
        print_grey_weights([[np.nan, 0.0, 0.0]])


def test_print_colours_of_a_texture():
    tex = np.full((40, 50, 3), 255, np.uint8)
    tex[:, :10] = (188, 206, 230)  # 20 %
    tex[5:25, 20:30] = 0  # black ink: 10 %, excluded
    tex[0, 0] = (255, 0, 0)  # a stray texel: below min_fraction
    c = print_colours(tex)
    np.testing.assert_array_equal(c, [[255, 255, 255], [188, 206, 230]])
    with pytest.raises(InvalidInputError, match="min_fraction"):
        print_colours(tex, min_fraction=1.5)
    with pytest.raises(InvalidInputError, match="texture"):
        print_colours(tex[..., 0])


def test_print_grid_is_no_fold_but_a_shadow_line_is():
    # white cloth with a light-blue print line (vertical) and a real shadow line (horizontal)
    h, w = 240, 320
    img = np.full((h, w, 3), 230.0)
    img[:, 150:154] = np.array([188.0, 206.0, 230.0]) * 230 / 255
    yy = np.arange(h)[:, None]
    img *= 1.0 - 0.5 * np.exp(-0.5 * ((yy - 120) / 1.5) ** 2)[..., None]
    rgb = np.clip(img, 0, 255).astype(np.uint8)
    mask = np.zeros((h, w), bool)
    mask[20:-20, 20:-20] = True
    plain = detect_fold_lines(rgb, mask=mask)
    angles = sorted(round(abs(np.degrees(ln.angle))) % 180 for ln in plain)
    assert len(plain) == 2 and angles[0] == 0 and angles[1] == 90  # the print is a false fold
    wts = print_grey_weights([[255, 255, 255], [188, 206, 230]])
    grey = np.clip(rgb.astype(float) @ wts, 0, 255).astype(np.uint8)
    lines = detect_fold_lines(grey, mask=mask)
    assert len(lines) == 1 and abs(lines[0].p0[1] - 120) < 1.5 and abs(lines[0].p1[1] - 120) < 1.5


def test_default_perceiver_uses_the_mesh_print(mesh):
    p = default_perceiver(mesh)
    assert p.dictionary == mesh.marker_dictionary
    np.testing.assert_array_equal(p.known_ids, mesh.marker_ids)
    np.testing.assert_allclose(p.fold_grey_weights, print_grey_weights(print_colours(mesh.texture)))
    assert default_perceiver(mesh, min_count=2).min_count == 2
    with pytest.raises(InvalidInputError, match="mesh: expected a TshirtMesh"):
        default_perceiver(object())


# ------------------------------------------------------------------------- estimator

# A noise model wider than the hanging model's defaults (the simulator's calibration,
# clothfold.sim.calibration), against which the consistency checks and the prior are tested.
NOISE = {"sigma0": 0.01, "sigma_slope": 0.1, "shrink": 0.15}


def _hanging_obs(mesh, D, held, ids, **kw):
    h = simulate_hanging_markers(D, held, mesh.marker_vertex_array(ids), **kw)
    return Observation(
        np.asarray(ids, np.int64), h.marker_positions - h.gripper_position, np.eye(4)
    )


def test_estimator_finds_the_true_vertex_on_a_noise_free_hanging_shirt(mesh, geodesics):
    ids = mesh.marker_ids[::9][:8]
    est = MarkerEstimator(mesh, geodesics, **NOISE)
    for held in (mesh.shoulder_vertices[0], mesh.shoulder_vertices[1], 17, 150):
        # the observation model of the estimator, without noise: markers straight below
        c = est.shrink
        obs = _hanging_obs(mesh, geodesics, held, ids, slack=(c, c), noise=0.0, cone=0.0)
        e = est(obs)
        assert e is not None and e.vertex == held and e.n_markers == len(ids)
        assert e.cost.shape == (len(mesh.vertices),)


def test_estimator_none_below_min_markers_and_ignores_unknown_ids(mesh, geodesics):
    ids = mesh.marker_ids[:5]
    obs = _hanging_obs(mesh, geodesics, 40, ids, rng=0)
    assert MarkerEstimator(mesh, geodesics, **NOISE, min_markers=6)(obs) is None
    assert MarkerEstimator(mesh, geodesics, **NOISE, min_markers=5)(obs) is not None
    # an id that is not on the shirt does not count
    foreign = Observation(
        np.append(obs.marker_ids[:4], 10_000),
        np.vstack([obs.marker_positions[:4], [[0.0, 0.0, -0.3]]]),
        np.eye(4),
    )
    assert MarkerEstimator(mesh, geodesics, **NOISE, min_markers=5)(foreign) is None
    e = MarkerEstimator(mesh, geodesics, **NOISE, min_markers=4)(foreign)
    assert e is not None and e.n_markers == 4
    empty = Observation(np.zeros(0, np.int64), np.zeros((0, 3)), np.eye(4))
    assert MarkerEstimator(mesh, geodesics, **NOISE, min_markers=3)(empty) is None


def test_rejection_of_a_wrong_marker(mesh, geodesics):
    ids = mesh.marker_ids[::7][:10]
    held = mesh.shoulder_vertices[0]
    c = MarkerEstimator(mesh, geodesics, **NOISE).shrink
    obs = _hanging_obs(mesh, geodesics, held, ids, slack=(c, c), noise=0.0, cone=0.0)
    X = obs.marker_positions.copy()
    X[0] = [0.0, 0.0, -0.9]  # a wrong decode: far below, not where that marker can hang
    bad = replace(obs, marker_positions=X)
    plain = MarkerEstimator(mesh, geodesics, **NOISE, max_residual=None, stretch_tolerance=None)(
        bad
    )
    assert geodesics[plain.vertex, held] > 0.05  # the plain estimate is pulled off
    # either check alone finds the wrong marker: the residual test and the inextensibility test
    for kw in ({"stretch_tolerance": None}, {"max_residual": None}, {}):
        e = MarkerEstimator(mesh, geodesics, **NOISE, **kw)(bad)
        assert e.vertex == held and e.n_markers == len(ids) - 1
    est = MarkerEstimator(mesh, geodesics, **NOISE)
    keep = est.consistent_markers(X, mesh.marker_vertex_array(ids))
    assert keep.tolist() == [False] + [True] * (len(ids) - 1)
    # with nothing wrong, nothing is rejected
    assert est(obs).n_markers == len(ids)


def test_without_rejection_it_is_the_papers_estimate(mesh, geodesics):
    ids = mesh.marker_ids[::5][:12]
    obs = _hanging_obs(mesh, geodesics, 60, ids, rng=3)
    kw = {"sigma0": 0.02, "sigma_slope": 0.08, "shrink": 0.1}
    est = MarkerEstimator(mesh, geodesics, max_residual=None, stretch_tolerance=None, **kw)
    e = est(obs)
    verts = mesh.marker_vertex_array(ids)
    ref = estimate_grasped_vertex(obs.marker_positions, verts, np.zeros(3), geodesics[verts], **kw)
    assert e.vertex == ref.vertex and e.n_markers == len(ids)
    np.testing.assert_allclose(e.cost, ref.cost)
    # the gripper-frame observation is all it needs: a rotation about the TCP changes nothing
    turned = replace(obs, marker_positions=obs.marker_positions @ _rotz(0.7).T)
    np.testing.assert_allclose(est(turned).cost, e.cost, atol=1e-9)


def test_estimator_bad_arguments(mesh, geodesics):
    for kw, msg in (
        ({"min_markers": 0}, "min_markers"),
        ({"sigma0": 0.0}, "sigma0"),
        ({"shrink": 1.0}, "shrink"),
        ({"max_residual": -1.0}, "max_residual"),
        ({"max_rejected": 1.0}, "max_rejected"),
        ({"stretch_tolerance": -0.01}, "stretch_tolerance"),
        ({"geodesics": geodesics[:5]}, r"geodesics: expected shape"),
    ):
        args = {"mesh": mesh, "geodesics": geodesics, **kw}
        with pytest.raises(InvalidInputError, match=msg):
            MarkerEstimator(**args)
    with pytest.raises(InvalidInputError, match="mesh: expected a TshirtMesh"):
        MarkerEstimator(object(), geodesics)
    est = MarkerEstimator(mesh, geodesics, **NOISE)
    with pytest.raises(InvalidInputError, match=r"obs\.marker_positions"):
        est(Observation(np.array([1, 2]), np.zeros((3, 3)), np.eye(4)))


# ------------------------------------------------------------------------- planner


def test_planner_poses_are_near_the_grasp_point():
    fold = hairpin_fold_cloud()
    obs = Observation(np.zeros(0, np.int64), np.zeros((0, 3)), np.eye(4), fold.points, fold.normals)
    poses = CloudGraspPlanner()(obs, fold.grasp_point, np.random.default_rng(0))
    assert len(poses) > 0
    d = np.linalg.norm(np.array([p.position for p in poses]) - fold.grasp_point, axis=1)
    # the TCP lies half a finger (2.25 cm) beyond the space box's centre, which is drawn within
    # 3 cm of the point and then centred between the cloth's outermost points (the planner's
    # opening leaves 2.5 cm on each side)
    assert np.median(d) < 0.04 and d.max() < 0.06
    again = CloudGraspPlanner()(obs, fold.grasp_point, np.random.default_rng(0))
    np.testing.assert_array_equal(poses[0].position, again[0].position)
    few = replace(obs, points=fold.points[:5], normals=fold.normals[:5])
    assert CloudGraspPlanner()(few, fold.grasp_point, np.random.default_rng(0)) == []


# ------------------------------------------------------------------------- views / wiring


def test_views_for_arm_swaps_the_gripper_pose_for_verification():
    A, B = _pose(np.eye(3), [0.1, 0.2, 1.0]), _pose(_rotz(0.5), [0.1, -0.2, 1.0])
    z = np.zeros((4, 4))
    v = View(
        np.zeros((4, 4, 3), np.uint8),
        z,
        z > 0,
        np.eye(3),
        np.eye(4),
        A,
        arm="left",
        gripper_poses={"left": A, "right": B},
    )
    (r,) = views_for_arm([v], "right")
    assert r.arm == "right"
    np.testing.assert_array_equal(r.gripper_pose, B)
    (same,) = views_for_arm([v], "left")
    assert same is v
    scan = replace(v, gripper_poses={})  # a scan view: only the holding gripper
    assert views_for_arm([scan], "right")[0] is scan
    assert views_for_arm([], "left") == []


def test_build_procedure_wires_the_defaults(mesh, geodesics):
    class _Robot:
        fault, time = "", 0.0

    proc = build_procedure(_Robot(), mesh, geodesics=geodesics)
    assert isinstance(proc.perceive, ScanPerceiver) and isinstance(proc.estimate, MarkerEstimator)
    assert isinstance(proc.plan, CloudGraspPlanner)
    np.testing.assert_allclose(
        proc.perceive.fold_grey_weights, print_grey_weights(print_colours(mesh.texture))
    )
    with pytest.raises(InvalidInputError, match="mesh: expected a TshirtMesh"):
        build_procedure(_Robot(), object())


def test_target_prior_sharpens_the_estimate_and_yields_to_clear_evidence(mesh, geodesics):
    rng = np.random.default_rng(5)
    est = MarkerEstimator(mesh, geodesics, **NOISE)
    plain = MarkerEstimator(mesh, geodesics, **NOISE, target_sigma=None)
    D, V, edge = geodesics, len(mesh.vertices), mesh.edge_length
    hits = {"ml": 0, "map": 0, "far": 0}
    n = 60

    def hit(e, held):
        return e is not None and D[e.vertex, held] <= 1.2 * edge

    for _ in range(n):
        held = int(rng.integers(V))
        near = np.flatnonzero((D[held] > 0) & (D[held] <= 1.2 * edge))
        aimed = int(rng.choice(near))  # the grasp aimed one edge off the held vertex
        far = int(rng.choice(np.flatnonzero(D[held] > 0.3)))  # caught another layer
        few = rng.choice(mesh.marker_ids, 5, replace=False)
        obs = _hanging_obs(mesh, D, held, few, rng=rng)
        hits["ml"] += hit(plain(obs), held)
        hits["map"] += hit(est(obs, target_vertex=aimed), held)
        many = rng.choice(mesh.marker_ids, 12, replace=False)
        obs12 = _hanging_obs(mesh, D, held, many, rng=rng)
        hits["far"] += hit(est(obs12, target_vertex=far), held)
    assert hits["map"] > hits["ml"] + 0.05 * n  # 5 markers: the aimed vertex decides
    assert hits["far"] >= 0.8 * n  # 12 markers outweigh a prior 30+ cm off
    # no target, or target_sigma=None: the paper's estimate
    obs = _hanging_obs(mesh, D, 40, mesh.marker_ids[:6], rng=1)
    assert est(obs).vertex == plain(obs, target_vertex=300).vertex
    with pytest.raises(InvalidInputError, match="target_vertex"):
        est(obs, target_vertex=V)
    with pytest.raises(InvalidInputError, match="target_sigma"):
        MarkerEstimator(mesh, geodesics, **NOISE, target_sigma=0.0)


def test_estimator_defaults_are_the_hanging_model_and_the_simulator_passes_its_own(mesh, geodesics):
    from clothfold.estimation import DEFAULT_SHRINK_RANGE, DEFAULT_SIGMA0, DEFAULT_SIGMA_SLOPE
    from clothfold.sim import calibration

    est = MarkerEstimator(mesh, geodesics)
    assert (est.sigma0, est.sigma_slope, est.shrink) == (
        DEFAULT_SIGMA0,
        DEFAULT_SIGMA_SLOPE,
        DEFAULT_SHRINK_RANGE,
    )
    sim = calibration.marker_estimator(mesh, geodesics)
    assert (sim.sigma0, sim.sigma_slope, sim.shrink, sim.stretch_tolerance) == (
        calibration.SIM_SIGMA0,
        calibration.SIM_SIGMA_SLOPE,
        calibration.SIM_SHRINK,
        calibration.SIM_STRETCH_TOLERANCE,
    )
    assert (sim.max_residual, sim.max_rejected, sim.min_markers) == (3.0, 0.25, 4)
    assert calibration.marker_estimator(mesh).geodesics is mesh_geodesics(mesh)
    with pytest.raises(InvalidInputError, match="mesh: expected a TshirtMesh"):
        calibration.marker_estimator(object())


def test_build_procedure_takes_an_estimator(mesh, geodesics):
    class _Robot:
        fault, time = "", 0.0

    def estimate(obs, target_vertex=None):
        return None

    proc = build_procedure(_Robot(), mesh, geodesics=geodesics, scorer=None, estimator=estimate)
    assert proc.estimate is estimate
    with pytest.raises(InvalidInputError, match="estimator: expected a callable"):
        build_procedure(_Robot(), mesh, geodesics=geodesics, scorer=None, estimator=3)


def test_fold_detector_options_are_the_detectors_keywords():
    import inspect

    from clothfold.perception import CLOTH_FOLD_OPTIONS, FoldDetectorOptions

    sig = inspect.signature(detect_fold_lines).parameters
    for name, value in vars(FoldDetectorOptions()).items():
        assert sig[name].default == value, name
    assert {"sigma": 2.0, "min_response": 2.0, "min_length": 40.0}.items() <= vars(
        CLOTH_FOLD_OPTIONS
    ).items()
    p = ScanPerceiver([1, 2], fold_options={"sigma": 2.5})
    assert p.fold_options == FoldDetectorOptions(sigma=2.5)
    assert ScanPerceiver([1, 2]).fold_options == CLOTH_FOLD_OPTIONS
    with pytest.raises(InvalidInputError, match="fold_options: expected keywords among"):
        ScanPerceiver([1, 2], fold_options={"sigmaa": 2.5})


def test_estimator_needs_min_markers_of_at_least_three(mesh, geodesics):
    ids = mesh.marker_ids[:5]
    obs = _hanging_obs(mesh, geodesics, 40, ids, rng=0)
    for m in (1, 2):
        with pytest.raises(InvalidInputError, match=r"min_markers: expected an integer >= 3"):
            MarkerEstimator(mesh, geodesics, **NOISE, min_markers=m)
    one = Observation(obs.marker_ids[:1], obs.marker_positions[:1], np.eye(4))
    two = Observation(obs.marker_ids[:2], obs.marker_positions[:2], np.eye(4))
    three = Observation(obs.marker_ids[:3], obs.marker_positions[:3], np.eye(4))
    est = MarkerEstimator(mesh, geodesics, **NOISE, min_markers=3)
    assert est(one) is None and est(two) is None
    assert est(three) is not None
    assert MarkerEstimator(mesh, geodesics, **NOISE)(one) is None  # the default, 4


def test_estimator_gives_no_estimate_when_every_cost_is_infinite(mesh, geodesics):
    ids = mesh.marker_ids[::9][:6]
    obs = _hanging_obs(mesh, geodesics, 40, ids, rng=0)
    assert MarkerEstimator(mesh, geodesics, **NOISE)(obs) is not None
    # sigma0 so small that every squared residual overflows
    tiny = {**NOISE, "sigma0": 1e-300, "sigma_slope": 0.0}
    assert MarkerEstimator(mesh, geodesics, **tiny)(obs) is None
