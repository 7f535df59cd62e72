import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.grasping import (
    GripperModel,
    SamplerOptions,
    flat_sheet_cloud,
    hairpin_fold_cloud,
    point_spacing,
    sample_grasp_poses,
)
from grasp_helpers import brute_box_counts, random_transform

MIN_SPACE = 10


@pytest.fixture(scope="module")
def fold():
    return hairpin_fold_cloud()


@pytest.fixture(scope="module")
def sheet():
    return flat_sheet_cloud(size=0.3, spacing=0.003)


@pytest.fixture(scope="module")
def fold_search(fold):
    return sample_grasp_poses(fold.points, fold.normals, fold.grasp_point, rng=4)


def _assert_all_valid(points, search, gripper=None, limit=None):
    for pose in search.poses[:limit]:
        ref = brute_box_counts(points, pose.position, pose.rotation, pose.opening, gripper)
        assert ref["left_finger"] == ref["right_finger"] == ref["palm"] == 0
        assert ref["space"] >= MIN_SPACE
        assert ref == dict(pose.counts)
        assert 0 < pose.opening <= (gripper or GripperModel()).max_opening


def test_fold_yields_a_pinching_pose(fold, fold_search):
    s = fold_search
    assert s.success and s.n_valid >= len(s.poses) > 0
    assert s.n_samples == 256 and s.n_evaluations == 256 * 8 * 4  # 8 rolls x 4 back-offs
    assert s.n_collisions + s.n_empty + s.n_valid == s.n_samples
    best = s.best
    # pinches the fold: closes across the two sheets, approaches the ridge from outside
    assert abs(best.closing @ fold.truth["closing"]) > 0.9
    assert best.approach @ fold.truth["approach"] > 0.5
    # the ridge apex and both sheets are between the fingers
    local = (fold.points - best.position) @ best.rotation
    g = GripperModel()
    inside = (
        (local[:, 0] >= -g.finger_length)
        & (local[:, 0] <= 0)
        & (np.abs(local[:, 1]) <= best.opening / 2)
        & (np.abs(local[:, 2]) <= g.finger_height / 2)
    )
    canon_y = fold.points[:, 1]  # identity transform: canonical frame
    assert np.any(inside & (canon_y > 0.003)) and np.any(inside & (canon_y < -0.003))
    apex_local = (fold.truth["apex"] - best.position) @ best.rotation
    assert -g.finger_length <= apex_local[0] <= 0
    # a pinch is tight: far below the full opening
    assert best.opening < 0.04
    # sorted best first by the documented heuristic
    h = [p.heuristic for p in s.poses]
    assert h == sorted(h, reverse=True)


def test_every_fold_pose_is_collision_free_by_independent_check(fold, fold_search):
    _assert_all_valid(fold.points, fold_search)


def test_flat_sheet_middle_has_no_valid_pose(sheet):
    s = sample_grasp_poses(sheet.points, sheet.normals, sheet.grasp_point, rng=0)
    assert s.poses == [] and not s.success and s.best is None
    assert s.n_valid == 0 and s.n_collisions + s.n_empty == s.n_samples
    assert s.n_collisions > 0
    assert not s.near_border  # interior point: only the normal tree
    np.testing.assert_allclose(s.closest_point, sheet.grasp_point, atol=1e-12)


def test_free_edge_yields_edge_grasp_orthogonal_to_normal(sheet):
    s = sample_grasp_poses(sheet.points, sheet.normals, sheet.truth["edge_point"], rng=2)
    assert s.near_border and set(s.tree_sizes) == {"normal", "border"}
    assert s.success
    n, inward = sheet.truth["normal"], sheet.truth["edge_inward"]
    best = s.best
    assert abs(best.approach @ n) < 0.3  # approach (nearly) orthogonal to the normal
    assert best.approach @ inward > 0.5  # from the free side into the cloth
    assert any(p.tree == "border" for p in s.poses)
    _assert_all_valid(sheet.points, s)


def test_near_border_flag_overrides_detection(sheet):
    s = sample_grasp_poses(
        sheet.points,
        sheet.normals,
        sheet.truth["edge_point"],
        rng=2,
        near_border=False,
        max_samples=64,
    )
    assert not s.near_border and set(s.tree_sizes) == {"normal"}
    assert all(p.tree == "normal" for p in s.poses)
    s2 = sample_grasp_poses(
        sheet.points, sheet.normals, sheet.grasp_point, rng=2, near_border=True, max_samples=64
    )
    assert s2.near_border and set(s2.tree_sizes) == {"normal", "border"}
    assert s2.poses == []  # flat interior: no valid pose from any tree


def test_same_rng_same_poses_different_rng_differs(fold):
    a = sample_grasp_poses(fold.points, fold.normals, fold.grasp_point, rng=11, max_samples=96)
    b = sample_grasp_poses(
        fold.points, fold.normals, fold.grasp_point, rng=np.random.default_rng(11), max_samples=96
    )
    c = sample_grasp_poses(fold.points, fold.normals, fold.grasp_point, rng=12, max_samples=96)
    assert len(a.poses) == len(b.poses) > 0
    for p, q in zip(a.poses, b.poses, strict=True):
        np.testing.assert_array_equal(p.position, q.position)
        np.testing.assert_array_equal(p.rotation, q.rotation)
        assert p.opening == q.opening
    assert [tuple(p.position) for p in a.poses] != [tuple(p.position) for p in c.poses]


def test_fold_pinch_found_in_any_frame(fold):
    rng = np.random.default_rng(8)
    T = random_transform(rng)
    moved = hairpin_fold_cloud(transform=T)
    s = sample_grasp_poses(moved.points, moved.normals, moved.grasp_point, rng=4)
    assert s.success
    assert abs(s.best.closing @ moved.truth["closing"]) > 0.9
    assert s.best.approach @ moved.truth["approach"] > 0.5


def test_max_poses_and_custom_gripper(fold):
    g = GripperModel(max_opening=0.06, finger_length=0.03)
    s = sample_grasp_poses(
        fold.points,
        fold.normals,
        fold.grasp_point,
        rng=1,
        gripper=g,
        max_poses=5,
        max_samples=96,
    )
    assert 0 < len(s.poses) <= 5 and s.n_valid >= len(s.poses)
    _assert_all_valid(fold.points, s, gripper=g)


def test_sampling_bad_inputs(fold):
    P, N, gp = fold.points, fold.normals, fold.grasp_point
    with pytest.raises(InvalidInputError, match="mismatched lengths"):
        sample_grasp_poses(P, N[:-1], gp)
    with pytest.raises(InvalidInputError, match="normals: expected non-zero vectors"):
        sample_grasp_poses(P, np.zeros_like(N), gp)
    with pytest.raises(InvalidInputError, match="grasp_point: contains 1 NaN"):
        sample_grasp_poses(P, N, [0.0, np.nan, 0.0])
    with pytest.raises(InvalidInputError, match=r"grasp_point: expected shape \(3,\), got \(2,\)"):
        sample_grasp_poses(P, N, [0.0, 0.0])
    with pytest.raises(InvalidInputError, match="points: expected at least 1 row"):
        sample_grasp_poses(np.zeros((0, 3)), np.zeros((0, 3)), gp)
    with pytest.raises(InvalidInputError, match="max_samples: expected an integer >= 1"):
        sample_grasp_poses(P, N, gp, max_samples=0)
    with pytest.raises(InvalidInputError, match=r"rng: expected numpy\.random\.Generator"):
        sample_grasp_poses(P, N, gp, rng="seed")
    with pytest.raises(InvalidInputError, match="gripper: expected a GripperModel"):
        sample_grasp_poses(P, N, gp, gripper={"max_opening": 0.1})
    with pytest.raises(InvalidInputError, match="search_radius"):
        sample_grasp_poses(P, N, gp, search_radius=-1.0)
    with pytest.raises(InvalidInputError, match="near_border"):
        sample_grasp_poses(P, N, gp, near_border="yes")


def test_sampler_options_give_the_same_poses_as_the_keywords(fold):
    P, N, gp = fold.points, fold.normals, fold.grasp_point
    opts = SamplerOptions(max_samples=96, n_roll=4, max_backoff=0.02, max_poses=7)
    a = sample_grasp_poses(P, N, gp, rng=2, options=opts)
    b = sample_grasp_poses(P, N, gp, rng=2, max_samples=96, n_roll=4, max_backoff=0.02, max_poses=7)
    assert len(a.poses) == len(b.poses) > 0 and a.n_evaluations == b.n_evaluations
    for p, q in zip(a.poses, b.poses, strict=True):
        np.testing.assert_array_equal(p.position, q.position)
        np.testing.assert_array_equal(p.rotation, q.rotation)
    # the defaults are the keywords' defaults
    default = sample_grasp_poses(P, N, gp, rng=2, options=SamplerOptions())
    plain = sample_grasp_poses(P, N, gp, rng=2)
    np.testing.assert_array_equal(default.poses[0].position, plain.poses[0].position)
    with pytest.raises(InvalidInputError, match="either options or the individual keywords"):
        sample_grasp_poses(P, N, gp, options=opts, n_roll=2)
    with pytest.raises(InvalidInputError, match="options: expected a SamplerOptions"):
        sample_grasp_poses(P, N, gp, options={"n_roll": 2})


def test_sampler_options_are_validated_on_construction():
    for kw, msg in (
        ({"max_samples": 0}, "max_samples: expected an integer >= 1"),
        ({"n_roll": 2.5}, "n_roll: expected an integer >= 1"),
        ({"search_radius": -1.0}, "search_radius"),
        ({"backoff_step": 0.0}, "backoff_step"),
        ({"angle_step": np.nan}, "angle_step"),
        ({"max_poses": 0}, "max_poses"),
        ({"near_border": "yes"}, "near_border"),
    ):
        with pytest.raises(InvalidInputError, match=msg):
            SamplerOptions(**kw)
    o = SamplerOptions(search_radius=np.float32(0.02), max_poses=np.int64(3))
    assert type(o.search_radius) is float and type(o.max_poses) is int


# --- collision margin tied to the cloud's point spacing (issue 17 item 2) ----------------------


def _random_sheet(n, side=0.6, seed=0):
    """``n`` uniformly random points on a flat ``side`` x ``side`` sheet (z = 0), normals +z."""
    rng = np.random.default_rng(seed)
    pts = np.c_[rng.uniform(-side / 2, side / 2, (n, 2)), np.zeros(n)]
    return pts, np.tile([0.0, 0.0, 1.0], (n, 1))


def test_point_spacing_is_the_side_of_the_square_each_point_covers():
    grid = flat_sheet_cloud(size=0.3, spacing=0.005)
    assert point_spacing(grid.points) == pytest.approx(0.005, rel=0.03)
    pts, _ = _random_sheet(20_000, side=1.0)
    assert point_spacing(pts) == pytest.approx(1.0 / np.sqrt(20_000), rel=0.03)
    # rigid motions do not change it, scaling scales it
    T = random_transform(np.random.default_rng(3))
    moved = pts @ T[:3, :3].T + T[:3, 3]
    assert point_spacing(moved) == pytest.approx(point_spacing(pts), rel=1e-9)
    assert point_spacing(3.0 * pts) == pytest.approx(3.0 * point_spacing(pts), rel=1e-9)
    assert point_spacing(np.zeros((5, 3))) == 0.0
    with pytest.raises(InvalidInputError, match="points: expected at least 2"):
        point_spacing(np.zeros((1, 3)))
    with pytest.raises(InvalidInputError, match="k"):
        point_spacing(pts, k=0)


def test_sparse_sheet_gives_no_pose_through_its_gaps():
    # 3,000 random points on 0.6 m x 0.6 m: 11 mm spacing, wider than a finger (10 mm)
    pts, nrm = _random_sheet(3000)
    bare = [sample_grasp_poses(pts, nrm, [0, 0, 0], rng=s, collision_margin=0.0) for s in range(4)]
    assert sum(len(b.poses) for b in bare) > 0  # the bare boxes pass between the points
    for s in range(4):
        search = sample_grasp_poses(pts, nrm, [0, 0, 0], rng=s)
        assert search.poses == [] and search.n_valid == 0
        assert search.collision_margin == pytest.approx(point_spacing(pts), rel=0.2)
    # dense: the margin is the (small) spacing, and the sheet is still closed
    dense, dn = _random_sheet(60_000)
    search = sample_grasp_poses(dense, dn, [0, 0, 0], rng=0)
    assert search.poses == [] and search.collision_margin < 0.003


@pytest.mark.parametrize("spacing", [0.003, 0.008])
def test_margin_keeps_the_pinch_of_a_fold_dense_or_sparse(spacing):
    fold = hairpin_fold_cloud(spacing=spacing)
    search = sample_grasp_poses(fold.points, fold.normals, fold.grasp_point, rng=4)
    assert search.success and search.collision_margin == pytest.approx(
        point_spacing(fold.points[np.linalg.norm(fold.points - fold.grasp_point, axis=1) < 0.2]),
        rel=0.3,
    )
    assert abs(search.best.closing @ fold.truth["closing"]) > 0.9
    # every pose is clear of the grown boxes, checked against the bare boxes grown by hand
    m = search.collision_margin
    g = GripperModel()
    for pose in search.poses[:20]:
        local = (fold.points - pose.position) @ pose.rotation
        x, y, z = local.T
        half_o = pose.opening / 2
        finger = (x >= -g.finger_length) & (x <= 0) & (np.abs(z) <= g.finger_height / 2 + m)
        finger &= (np.abs(y) >= half_o) & (np.abs(y) <= half_o + g.finger_thickness + m)
        palm = (x >= -g.finger_length - g.palm_depth - m) & (x <= -g.finger_length)
        palm &= (np.abs(y) <= g.palm_width_m / 2 + m) & (np.abs(z) <= g.palm_height / 2 + m)
        assert not finger.any() and not palm.any()


def test_box_arrays_margin_grows_only_the_collision_boxes():
    g = GripperModel()
    c0, h0 = g.box_arrays(0.03)
    c1, h1 = g.box_arrays(0.03, margin=0.004)
    np.testing.assert_array_equal(c0, g.box_arrays(0.03, margin=0.0)[0])
    lo0, hi0, lo1, hi1 = c0 - h0, c0 + h0, c1 - h1, c1 + h1
    assert np.all(lo1[0, :3] <= lo0[0, :3] + 1e-12) and np.all(hi1[0, :3] >= hi0[0, :3] - 1e-12)
    np.testing.assert_allclose(c1[0, 3], c0[0, 3]) and np.testing.assert_allclose(
        h1[0, 3], h0[0, 3]
    )
    # the faces towards the space box and the fingertips stay put
    assert lo1[0, 0, 1] == pytest.approx(lo0[0, 0, 1]) and hi1[0, 1, 1] == pytest.approx(
        hi0[0, 1, 1]
    )
    assert hi1[0, 0, 0] == pytest.approx(0.0) and hi1[0, 2, 0] == pytest.approx(hi0[0, 2, 0])
    assert h1[0, 0, 2] - h0[0, 0, 2] == pytest.approx(0.004)
    with pytest.raises(InvalidInputError, match="margin"):
        g.box_arrays(0.03, margin=-0.001)


def test_collision_margin_is_validated():
    with pytest.raises(InvalidInputError, match="collision_margin"):
        SamplerOptions(collision_margin=-0.01)
    with pytest.raises(InvalidInputError, match="collision_margin"):
        SamplerOptions(collision_margin=0.2)
    assert SamplerOptions(collision_margin=0.01).collision_margin == 0.01


def _reference_adjust(points, c, a, rolls, backs, margin, clearance, g):
    """The paper's local adjustment for one sample, written directly (float64, one pose at a
    time, boxes counted by the generic box test): every (back-off, roll), centred between the
    outermost space points at full opening, the collision-free one with the most space points
    (smallest back-off, first roll, on ties); ``None`` when every one collides."""
    from clothfold.grasping import count_points_in_boxes
    from clothfold.grasping.sampling import _perpendicular

    L, h = g.finger_length, g.finger_height
    y0 = _perpendicular(a[None])[0]
    z0 = np.cross(a, y0)
    best = None
    for b in backs:
        for th in rolls:
            yk = np.cos(th) * y0 + np.sin(th) * z0
            R = np.stack([a, yk, np.cross(a, yk)], axis=1)
            tcp = c + a * (L / 2) - b * a
            x, y, z = ((points - tcp) @ R).T
            inner = (x >= -L) & (x <= 0) & (np.abs(z) <= h / 2) & (np.abs(y) <= g.max_opening / 2)
            ctr, o = 0.0, g.max_opening
            if inner.any():
                lo, hi = y[inner].min(), y[inner].max()
                ctr, o = (lo + hi) / 2, min(hi - lo + 2 * margin, g.max_opening)
            pos = tcp + ctr * yk
            C, H = g.box_arrays(o, margin=clearance)
            n = count_points_in_boxes(points, pos[None], R[None], C, H)[0]
            if n[:3].sum() == 0 and (best is None or n[3] > best[0]):
                best = (n[3], pos, R, o)
    return best


@pytest.mark.parametrize("clearance", [0.0, 0.004])
@pytest.mark.parametrize("scene", ["fold", "sheet edge"])
def test_fused_adjustment_equals_the_per_pose_reference(scene, clearance):
    """The vectorised roll / back-off adjustment (float32, segment reductions over all samples'
    points at once) picks what a direct per-pose search picks, around a fold and a sheet's edge,
    with bare and grown collision boxes."""
    from clothfold.grasping.sampling import _adjust

    g = GripperModel()
    rng = np.random.default_rng(3)
    if scene == "fold":
        cloud = hairpin_fold_cloud()
        origin, towards = cloud.grasp_point, cloud.truth["approach"]
    else:
        cloud = flat_sheet_cloud(size=0.3, spacing=0.004)
        origin, towards = cloud.truth["edge_point"], cloud.truth["edge_inward"]
    c = origin + 0.015 * rng.standard_normal((24, 3))
    a = rng.standard_normal((24, 3))
    a[:12] = towards + 0.3 * a[:12]  # half of them roughly along the natural approach
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    rolls = np.arange(8) * (np.pi / 8)
    backs = np.array([0.0, 0.01, 0.02])
    crop_t = np.ascontiguousarray((cloud.points - origin).T, dtype=np.float32)
    res = _adjust(crop_t, origin, c, a, g, rolls, 0.005, backs, clearance)
    n_free = 0
    for s in range(c.shape[0]):
        ref = _reference_adjust(cloud.points, c[s], a[s], rolls, backs, 0.005, clearance, g)
        assert res.collision[s] == (ref is None), s
        if ref is not None:
            n_free += 1
            assert res.n_space[s] == ref[0], s
            np.testing.assert_allclose(res.position[s], ref[1], atol=1e-6)
            np.testing.assert_allclose(res.rotation[s], ref[2], atol=1e-9)
            assert res.opening[s] == pytest.approx(ref[3], abs=1e-6)
    assert 4 <= n_free < c.shape[0]  # both kinds of sample are exercised
