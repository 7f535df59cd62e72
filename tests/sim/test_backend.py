"""SimRobot: reset, pick-up, scan, grasping, verification, fold, determinism, faults."""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.interface import GraspOutcome, Robot, View
from clothfold.sim import SimConfig, SimRobot


@dataclass
class GraspPose:
    position: np.ndarray
    rotation: np.ndarray
    opening: float


pytestmark = pytest.mark.sim


def _table(cfg: SimConfig):
    c = np.asarray(cfg.table_center)
    h = np.asarray(cfg.table_half_extents)
    return c - h, c + h


def test_simrobot_is_a_robot(episode):
    assert isinstance(episode.robot, Robot)


def test_reset_shirt_rests_on_the_table(episode):
    r = episode.records["reset"]
    cfg = episode.robot.config
    lo, hi = _table(cfg)
    X = r["vertices"]
    assert r["fault"] == ""
    assert r["time"] == 0.0
    assert np.all(np.isfinite(X))
    assert r["speed"] < 0.1  # came to rest
    # above the table top (the flex mid-surface sits one radius above it) and within its extent
    assert X[:, 2].min() > cfg.table_top + 0.5 * cfg.radius
    assert np.all(X[:, :2] > lo[:2]) and np.all(X[:, :2] < hi[:2])
    # crumpled: not the flat rest shape, and not spread out flat either
    assert X[:, 2].max() > cfg.table_top + 0.03


def test_pick_up_holds_the_shirt_below_the_gripper(episode):
    r = episode.records["pickup"]
    cfg = episode.robot.config
    assert r["fault"] == ""
    assert r["arm"] in ("left", "right")
    assert r["holding"]
    held = r["held"][r["arm"]]
    assert len(held) >= 3  # a patch, never a single vertex
    T = r["gripper"]
    assert np.allclose(T[:3, 3], cfg.scan_position, atol=0.01)
    assert T[2, 0] > 0.99  # pointing up for the scan
    X = r["vertices"]
    assert np.mean(X[:, 2] < T[2, 3]) > 0.6  # most of the shirt hangs below the gripper
    assert X[:, 2].min() < T[2, 3] - 0.2  # and hangs down from it
    assert X[:, 2].min() > cfg.table_top  # lifted off the table
    # the held vertices are at the gripper
    assert np.max(np.linalg.norm(X[held] - T[:3, 3], axis=1)) < 0.08
    assert r["time"] > 1.0  # robot time passed (speed-limited motions)


def test_scan_views(episode):
    rec = episode.records["scan"]
    views = rec["views"]
    arm = episode.records["pickup"]["arm"]
    mesh = episode.robot.scene.mesh
    assert rec["fault"] == ""
    head = [v for v in views if v.camera == "head" and not v.shadows]
    shadowed = [v for v in views if v.camera == "head" and v.shadows]
    forearm = [v for v in views if v.camera.endswith("_forearm")]
    assert len(head) == 3 and len(shadowed) == 3
    assert forearm and all(v.camera != f"{arm}_forearm" for v in forearm)
    for v in views:
        assert isinstance(v, View)
        assert v.rgb.shape == (240, 320, 3) and v.rgb.dtype == np.uint8
        assert v.depth.shape == (240, 320) and v.mask.shape == (240, 320)
        assert v.arm == arm and np.allclose(v.gripper_pose[2, 0], 1.0, atol=0.01)
        assert np.allclose(v.camera_pose[3], [0, 0, 0, 1])
        assert np.isclose(v.intrinsics[0, 0], v.intrinsics[1, 1])
    assert all(v.mask.sum() > 200 for v in head)
    # the gripper turned: three distinct yaw angles, 120° apart
    yaws = [np.arctan2(v.gripper_pose[1, 1], v.gripper_pose[0, 1]) for v in head]
    d = np.rad2deg(np.abs(np.angle(np.exp(1j * np.diff(yaws)))))
    assert np.allclose(d, 120.0, atol=3.0)
    # markers decoded on some views; every decoded id exists on the shirt
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_100))
    found = []
    for v in head + forearm:
        _, ids, _ = det.detectMarkers(cv2.cvtColor(v.rgb, cv2.COLOR_RGB2GRAY))
        if ids is not None:
            found.extend(ids.ravel().tolist())
    assert found
    assert set(found) <= set(np.asarray(mesh.marker_ids).tolist())
    # ground truth: visible markers are inside the image and on cloth pixels
    for v in head:
        truth = episode.truths[v]
        vis = truth["marker_visible"]
        uv = truth["marker_pixels"][vis]
        assert vis.any()
        assert np.all(v.mask[np.round(uv[:, 1]).astype(int), np.round(uv[:, 0]).astype(int)])


def test_scan_shadows_change_the_image(episode):
    views = episode.records["scan"]["views"]
    plain = next(v for v in views if v.camera == "head" and not v.shadows)
    shadow = next(v for v in views if v.camera == "head" and v.shadows)
    assert np.array_equal(plain.mask, shadow.mask)
    diff = np.abs(plain.rgb.astype(int) - shadow.rgb.astype(int)).sum(axis=2)
    assert np.count_nonzero(diff > 30) > 20
    # shadows only darken
    assert shadow.rgb.astype(int).sum() < plain.rgb.astype(int).sum()


def test_depth_matches_the_cloth(episode):
    v = next(v for v in episode.records["scan"]["views"] if v.camera == "head")
    K, T = v.intrinsics, v.camera_pose
    rows, cols = np.nonzero(v.mask)
    z = v.depth[rows, cols]
    assert np.all(np.isfinite(z))
    pc = np.stack([(cols - K[0, 2]) * z / K[0, 0], -(rows - K[1, 2]) * z / K[1, 1], -z], axis=1)
    pw = pc @ T[:3, :3].T + T[:3, 3]
    X = episode.truths[v]["cloth_vertices"]
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(X).query(pw)
    # coarse mesh: vertices are ~6 cm apart, so points lie within half an edge of a vertex
    assert np.median(dist) < 0.04
    assert np.all(np.isnan(v.depth[~v.mask & (v.depth > 4.0)]))


def test_rotate_held_turns_gripper_and_cloth(episode):
    rec = episode.records["rotate"]
    (T0, X0), (T1, X1) = rec["before"], rec["after"]
    assert rec["fault"] == ""
    assert np.allclose(T0[:3, 3], T1[:3, 3], atol=1e-6)  # turned in place
    yaw = np.arctan2(T1[1, 1], T1[0, 1]) - np.arctan2(T0[1, 1], T0[0, 1])
    assert np.rad2deg(np.angle(np.exp(1j * yaw))) == pytest.approx(90.0, abs=1.0)
    # the held patch turned with the gripper: its anchors are fixed in the gripper frame
    local0 = (X0 - T0[:3, 3]) @ T0[:3, :3]
    local1 = (X1 - T1[:3, 3]) @ T1[:3, :3]
    assert np.max(np.linalg.norm(local0 - local1, axis=1)) < 0.01
    # speed-limited, and never faster than SimConfig.scan_rate
    assert rec["duration"] >= (np.pi / 2) / episode.robot.config.scan_rate - 1e-9


def test_grasp_in_empty_air_fails(episode):
    rec = episode.records["air"]
    assert rec["pose"] is not None, "no reachable empty-air pose found"
    out = rec["outcome"]
    assert isinstance(out, GraspOutcome)
    assert not out.success
    assert out.reason == "nothing between the pads"
    assert rec["truth"]["held_vertices"] == [] and rec["truth"]["n_layers"] == 0
    assert out.opening == 0.0
    assert not rec["holding"]
    assert out.duration > 0.5


def test_grasp_on_hanging_edge_succeeds(episode):
    rec = episode.records["edge"]
    assert rec["pose"] is not None, "no reachable pose pinching the hanging cloth"
    out = rec["outcome"]
    assert rec["fault"] == ""
    assert out.success, out.reason
    truth = rec["grasp_truth"]
    held = truth["held_vertices"]
    assert len(held) >= 3
    assert truth["n_layers"] >= 1 and truth["n_components"] >= 1 and truth["crossing_faces"]
    assert np.isclose(out.opening, truth["n_layers"] * episode.robot.config.layer_thickness)
    # the held vertices are those at the grasp point
    X = rec["before"]
    p = rec["pose"].position
    assert np.min(np.linalg.norm(X[held] - p, axis=1)) < 0.06
    free = "right" if episode.records["pickup"]["arm"] == "left" else "left"
    assert rec["truth"]["held_vertices"][free] == held
    # attached vertices follow the gripper (pulled back 3 cm): within 2 cm of their anchors
    slots = episode.robot.physics.slots[free]
    assert slots.tracking_error(episode.robot.data) < 0.02 or episode.records.get("fold")


def test_verification_views_show_both_grippers(episode):
    if "verify" not in episode.records:
        pytest.fail("edge grasp failed, no verification")
    rec = episode.records["verify"]
    assert rec["fault"] == ""
    views = rec["views"]
    assert len(views) == len(episode.robot.config.verify_angles)
    for v in views:
        assert set(v.gripper_poses) == {"left", "right"}
        assert v.mask.sum() > 200
        d = np.linalg.norm(v.gripper_poses["left"][:3, 3] - v.gripper_poses["right"][:3, 3])
        # spread to verify_hold_width (the grippers reach their targets to a few mm)
        assert d == pytest.approx(episode.robot.config.verify_hold_width, abs=0.01)
    # and back to the fold's spacing afterwards
    before, after = rec["spacing"]
    assert after == pytest.approx(before, abs=0.01)


def test_hold_width_spreads_the_grippers(episode):
    import dataclasses

    from clothfold.sim.verification import verify_hold_width

    robot = episode.robot
    cfg = robot.config
    try:
        for want, got in ((0.2, 0.2), (0.5, cfg.verify_width), (0.01, 0.08)):
            robot.config = dataclasses.replace(cfg, hold_width=want)
            assert robot.verification.hold_width() == pytest.approx(got)
        robot.config = dataclasses.replace(cfg, hold_width=None)  # the current spacing, clipped
        pl, pr = (robot.gripper_pose(a)[:3, 3] for a in ("left", "right"))
        d = float(np.linalg.norm((pl - pr)[:2]))
        assert robot.verification.hold_width() == pytest.approx(
            float(np.clip(d, 0.08, cfg.verify_width))
        )
        # the presentation's own spacing: a number, clipped, or the fold's (None)
        for want, got in (
            (0.2, 0.2),
            (0.5, cfg.verify_width),
            (None, float(np.clip(d, 0.08, cfg.verify_width))),
        ):
            robot.config = dataclasses.replace(cfg, verify_hold_width=want, hold_width=None)
            assert verify_hold_width(robot.physics) == pytest.approx(got)
    finally:
        robot.config = cfg


def test_fold_lays_the_shirt_on_the_table(episode):
    if "fold" not in episode.records:
        pytest.fail("edge grasp failed, no fold")
    rec = episode.records["fold"]
    cfg = episode.robot.config
    assert rec["ran"] and rec["fault"] == ""
    X = rec["truth"]["cloth_vertices"]
    lo, hi = _table(cfg)
    assert rec["truth"]["held_vertices"] == {"left": [], "right": []}
    assert np.mean((X[:, 0] > lo[0]) & (X[:, 0] < hi[0]) & (X[:, 2] > cfg.table_top)) > 0.9
    assert not episode.robot.holding("left") and not episode.robot.holding("right")


def test_nothing_held_after_fold_means_no_scan(episode):
    if "fold" not in episode.records:
        pytest.fail("edge grasp failed, no fold")
    assert episode.robot.scan("left", 2) == []
    assert episode.robot.present_for_verification() == []
    assert episode.robot.fold() is False


def test_same_seed_same_run(episode, sim_config, episode_seed):
    """Two robots, same seed: bit-identical crumpled shirts and robot times.

    From the same state the rest of a run is bit-identical too (``test_state.py``), so the same
    seed and actions give the same run.
    """
    other = SimRobot(sim_config, seed=episode_seed)
    rec = episode.records["reset"]
    assert np.array_equal(other.truth()["cloth_vertices"], rec["vertices"])
    assert other.time == rec["time"]


def test_blow_up_is_a_fault_not_an_exception(sim_config):
    robot = SimRobot(replace(sim_config, settle_time=0.05))
    robot.data.qvel[robot.scene.ids.vert_dof[0, 0]] = np.nan
    robot.step(0.01)
    assert robot.fault.startswith("simulation unstable")
    assert robot.pick_up_highest_point() is None
    out = robot.grasp("left", GraspPose(np.array([0.5, 0.2, 1.0]), np.eye(3), 0.08))
    assert not out.success and out.reason.startswith("robot fault")
    assert robot.scan("left", 2) == []
    robot.reset(1)  # a reset clears the fault (and settles the shirt again)
    assert robot.fault == ""


def test_speed_limit_is_a_fault(sim_config):
    robot = SimRobot(sim_config)
    robot.data.qvel[robot.scene.ids.vert_dof[3, 2]] = 1e3
    robot.step(0.01)
    assert "speed" in robot.fault or "unstable" in robot.fault


def test_invalid_arguments(sim_config):
    robot = SimRobot(sim_config)
    with pytest.raises(InvalidInputError, match="arm"):
        robot.holding("middle")
    with pytest.raises(InvalidInputError, match="n_views"):
        robot.scan("left", 0)
    with pytest.raises(InvalidInputError, match=r"pose\.position"):
        robot.grasp("left", GraspPose(np.array([np.nan, 0, 1]), np.eye(3), 0.08))
    with pytest.raises(InvalidInputError, match=r"pose\.rotation"):
        robot.reachable("left", GraspPose(np.zeros(3), np.ones((3, 3)), 0.08))
    with pytest.raises(InvalidInputError, match=r"pose\.opening"):
        robot.grasp("left", GraspPose(np.zeros(3), np.eye(3), 0.5))
    with pytest.raises(InvalidInputError, match="pose"):
        robot.grasp("left", object())
    with pytest.raises(InvalidInputError, match="seed"):
        robot.reset("seven")
    with pytest.raises(InvalidInputError, match="camera"):
        robot.render_view("tail")
    with pytest.raises(InvalidInputError, match="config"):
        SimRobot(config="big")


def test_approach_speed_sets_the_approachs_peak_speed(sim_config):
    from clothfold.sim.kinematics import QUINTIC_PEAK_VELOCITY

    robot = SimRobot(sim_config)
    start = robot.save_state()
    home = robot.kinematics.fk("left", robot.kinematics.home_q("left"))
    pose = GraspPose(home[:3, 3], home[:3, :3], 0.08)  # high above the shirt on the table
    X = robot.truth()["cloth_vertices"]
    assert np.linalg.norm(X - pose.position, axis=1).min() > 0.25 and robot.reachable("left", pose)
    durations = {}
    for speed in (None, 0.05):
        robot.config = replace(sim_config, approach_speed=speed)
        robot.load_state(start)
        out = robot.grasp("left", pose)
        assert not out.success and out.reason == "nothing between the pads"
        durations[speed] = out.duration
    # 10 cm at a peak of 5 cm/s in one quintic: 3.75 s instead of the joint-limited ~0.5 s
    slow = QUINTIC_PEAK_VELOCITY * robot.config.pregrasp_distance / 0.05
    assert durations[0.05] - durations[None] == pytest.approx(slow - 0.5, abs=0.35)
    with pytest.raises(InvalidInputError, match="approach_speed"):
        SimConfig(approach_speed=0.0)
