"""Tests of the PR2-like kinematic model (clothfold.sim.robot)."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from clothfold.errors import InvalidInputError  # noqa: E402
from clothfold.sim.robot import (  # noqa: E402
    ARM_JOINTS,
    ARM_LINKS,
    ARMS,
    HEAD_CAMERAS,
    PR2Kinematics,
    pr2_model_path,
)

pytestmark = pytest.mark.sim

CONTINUOUS = np.array([False, False, False, False, True, False, True])
POINT_DOWN = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # approach = -z
FLIP = np.diag([1.0, -1.0, -1.0])


@pytest.fixture(scope="module")
def kin() -> PR2Kinematics:
    return PR2Kinematics()


def random_q(kin, arm, rng):
    lo, hi = kin.joint_limits(arm)
    return rng.uniform(np.where(CONTINUOUS, -np.pi, lo), np.where(CONTINUOUS, np.pi, hi))


def random_free_q(kin, arm, rng):
    """A random configuration within the limits that does not hit the robot's body."""
    while True:
        q = random_q(kin, arm, rng)
        if not kin.collides(arm, q):
            return q


def rot_angle(R):
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


# ------------------------------------------------------------------ an independent URDF chain


def _rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    if axis == "x":
        R = [[1, 0, 0], [0, c, -s], [0, s, c]]
    elif axis == "y":
        R = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    else:
        R = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T = np.eye(4)
    T[:3, :3] = R
    return T


def _trans(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def urdf_tcp(arm, q, lift):
    """TCP pose from the PR2 URDF numbers (pr2_clean.g), written out by hand."""
    side = 1.0 if arm == "left" else -1.0
    T = _trans(-0.05, 0.0, 0.790675 + lift) @ _trans(0.0, side * 0.188, 0.0)
    steps = [
        ("z", (0, 0, 0)),  # shoulder pan
        ("y", (0.1, 0, 0)),  # shoulder lift
        ("x", (0, 0, 0)),  # upper arm roll
        ("y", (0.4, 0, 0)),  # elbow flex
        ("x", (0, 0, 0)),  # forearm roll
        ("y", (0.321, 0, 0)),  # wrist flex
        ("x", (0, 0, 0)),  # wrist roll
    ]
    for (axis, offset), qi in zip(steps, q, strict=True):
        T = T @ _trans(*offset) @ _rot(axis, qi)
    return T @ _trans(0.18, 0.0, 0.0)


# ------------------------------------------------------------------ model


def test_model_compiles_in_radians():
    m = mujoco.MjModel.from_xml_path(pr2_model_path())
    hinge = m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
    widths = m.jnt_range[hinge, 1] - m.jnt_range[hinge, 0]
    assert np.all(widths > np.deg2rad(2.0))
    assert m.jnt_range[m.joint("right/elbow_flex").id] == pytest.approx([-2.3213, 0.0])
    assert m.jnt_range[m.joint("torso_lift").id] == pytest.approx([0.0, 0.31])
    for arm in ARMS:
        assert m.site(f"{arm}/tcp").id >= 0
        assert m.camera(f"{arm}/forearm_cam").id >= 0
    assert m.camera("head_rgbd").id >= 0
    assert m.ngeom > 0


def test_collision_model(kin):
    for arm in ARMS:
        assert not kin.collides(arm, kin.home_q(arm), other_q=kin.home_q(ARMS[1 - ARMS.index(arm)]))
        assert not kin.collides(arm, np.zeros(7))
    down = np.array([0.0, 1.3963, 0.0, 0.0, 0.0, 0.0, 0.0])  # straight arm pointing down
    assert kin.fk("right", down)[2, 3] < 0.33  # ... into the base
    assert kin.collides("right", down)
    # both arms panned inwards: they cross in front of the chest
    q_left = np.array([-0.71, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    q_right = -q_left
    assert not kin.collides("left", q_left)
    assert kin.collides("left", q_left, other_q=q_right)
    assert kin.collides("right", q_right, other_q=q_left)


def test_limits_and_speeds_from_urdf(kin):
    lo_l, hi_l = kin.joint_limits("left")
    lo_r, hi_r = kin.joint_limits("right")
    assert lo_l[0] == pytest.approx(-0.714602) and hi_l[0] == pytest.approx(2.2854)
    mirror = np.array([-1, 1, -1, 1, -1, 1, -1.0])
    # the right arm is the left arm mirrored in y
    np.testing.assert_allclose(np.sort(np.stack([lo_r, hi_r]) * mirror, axis=0), [lo_l, hi_l])
    np.testing.assert_allclose(
        kin.velocity_limits("right"), [2.088, 2.082, 3.27, 3.3, 3.6, 3.078, 3.6]
    )
    for arm in ARMS:
        h = kin.home_q(arm)
        assert np.all(h > lo_l if arm == "left" else h > lo_r)
        assert np.all(h < hi_l if arm == "left" else h < hi_r)
    np.testing.assert_allclose(kin.home_q("left"), kin.home_q("right") * mirror)
    assert kin.torso_velocity_limit == pytest.approx(0.013)


# ------------------------------------------------------------------ forward kinematics


@pytest.mark.parametrize("arm", ARMS)
def test_fk_straight_arm_matches_urdf(kin, arm):
    side = 1.0 if arm == "left" else -1.0
    z = 0.790675 + kin.torso_lift
    T = kin.fk(arm, np.zeros(7))
    # 0.1 + 0.4 + 0.321 + 0.18 in front of the shoulder pan axis at x = -0.05
    np.testing.assert_allclose(T[:3, 3], [0.951, side * 0.188, z], atol=1e-9)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-9)
    links = kin.link_poses(arm, np.zeros(7))
    assert list(links) == [f"{arm}/{b}" for b in ARM_LINKS]
    np.testing.assert_allclose(links[f"{arm}/shoulder_pan_link"][:3, 3], [-0.05, side * 0.188, z])
    np.testing.assert_allclose(links[f"{arm}/elbow_flex_link"][:3, 3], [0.45, side * 0.188, z])
    np.testing.assert_allclose(links[f"{arm}/wrist_flex_link"][:3, 3], [0.771, side * 0.188, z])


@pytest.mark.parametrize("arm", ARMS)
def test_fk_matches_hand_written_urdf_chain(kin, arm):
    rng = np.random.default_rng(3)
    qs = np.array([random_q(kin, arm, rng) for _ in range(20)])
    batch = kin.fk_batch(arm, qs)
    for q, Tb in zip(qs, batch, strict=True):
        T = kin.fk(arm, q)
        np.testing.assert_allclose(T, urdf_tcp(arm, q, kin.torso_lift), atol=1e-9)
        np.testing.assert_allclose(Tb, T, atol=1e-9)
        links = kin.link_poses(arm, q)
        np.testing.assert_allclose(
            links[f"{arm}/wrist_roll_link"][:3, 3], T[:3, 3] - 0.18 * T[:3, 0]
        )


def test_torso_lift_moves_everything_up():
    k = PR2Kinematics(torso_lift=0.0)
    T0 = k.fk("left", k.home_q("left"))
    c0 = k.head_camera_pose()
    k.torso_lift = 0.31
    T1 = k.fk("left", k.home_q("left"))
    np.testing.assert_allclose(T1[:3, 3] - T0[:3, 3], [0, 0, 0.31], atol=1e-12)
    np.testing.assert_allclose(k.head_camera_pose()[:3, 3] - c0[:3, 3], [0, 0, 0.31], atol=1e-12)


def test_link_visuals_cover_every_link(kin):
    for arm in ARMS:
        vis = kin.link_visuals(arm)
        assert {v.link for v in vis} == set(kin.link_poses(arm, kin.home_q(arm)))
        for v in vis:
            assert v.type in {"box", "sphere", "capsule", "cylinder"}
            assert v.size.shape == (3,) and v.rgba.shape == (4,)
            np.testing.assert_allclose(v.local_pose[:3, :3].T @ v.local_pose[:3, :3], np.eye(3))
    body = kin.link_visuals("body")
    assert {v.link for v in body} <= set(kin.body_link_poses())
    assert any(v.link == "head/tilt_link" for v in body)


# ------------------------------------------------------------------ cameras


@pytest.mark.parametrize("camera", HEAD_CAMERAS)
@pytest.mark.parametrize(
    "point", [[0.6, 0.0, 0.75], [0.5, -0.3, 0.74], [0.45, 0.25, 1.2], [0.8, 0.4, 0.9]]
)
def test_look_at_puts_point_on_the_optical_axis(kin, camera, point):
    pan, tilt = kin.look_at(point, camera=camera)
    T = kin.head_camera_pose(pan, tilt, camera=camera)
    p_cam = T[:3, :3].T @ (np.asarray(point) - T[:3, 3])
    assert p_cam[2] < -0.2  # in front of the camera (it looks along -z)
    # the point projects to the image centre: no lateral offset
    assert abs(p_cam[0]) < 1e-9 and abs(p_cam[1]) < 1e-9


def test_head_camera_pose_does_not_change_state(kin):
    before = (kin.head_pan, kin.head_tilt)
    T = kin.head_camera_pose(0.3, 0.2)
    assert (kin.head_pan, kin.head_tilt) == before
    kin.set_head(0.3, 0.2)
    np.testing.assert_allclose(kin.head_camera_pose(), T)
    kin.set_head(*before)
    # a right-handed camera frame whose image "up" (+y) points upwards when the head is level
    level = kin.head_camera_pose(0.0, 0.0)
    np.testing.assert_allclose(level[:3, 1], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(-level[:3, 2], [1, 0, 0], atol=1e-12)
    assert kin.camera_fovy("head_rgbd") == pytest.approx(45.0)


@pytest.mark.parametrize("arm", ARMS)
def test_forearm_camera_looks_along_the_approach_with_a_straight_wrist(kin, arm):
    q = kin.home_q(arm)
    q[5] = 0.0  # wrist flex straight
    cam = kin.forearm_camera_pose(arm, q)
    tcp = kin.fk(arm, q)
    np.testing.assert_allclose(-cam[:3, 2], tcp[:3, 0], atol=1e-9)
    behind = tcp[:3, 0] @ (tcp[:3, 3] - cam[:3, 3])
    assert behind == pytest.approx(0.321 - 0.135 + 0.18)
    assert kin.camera_fovy(f"{arm}/forearm_cam") > 0


# ------------------------------------------------------------------ inverse kinematics


@pytest.mark.parametrize("arm", ARMS)
def test_ik_round_trip_random_configurations(kin, arm):
    rng = np.random.default_rng(11)
    hits = 0
    for i in range(50):
        T = kin.fk(arm, random_free_q(kin, arm, rng))
        res = kin.solve_ik(arm, T[:3, 3], T[:3, :3], rng=i)
        if res.success:
            assert res.q is not None
            lo, hi = kin.joint_limits(arm)
            assert np.all(res.q >= lo) and np.all(res.q <= hi)
            assert not kin.collides(arm, res.q)
            F = kin.fk(arm, res.q)
            pos_ok = np.linalg.norm(F[:3, 3] - T[:3, 3]) <= 1e-3
            rot_ok = rot_angle(F[:3, :3].T @ T[:3, :3]) <= np.deg2rad(0.6)
            hits += pos_ok and rot_ok
    assert hits >= 48  # >= 95 % (measured: 50 / 50 on both arms)


def test_ik_position_only(kin):
    rng = np.random.default_rng(5)
    hits = 0
    for i in range(30):
        p = kin.fk("right", random_free_q(kin, "right", rng))[:3, 3]
        res = kin.solve_ik("right", p, rng=i)
        hits += res.success and np.linalg.norm(kin.fk("right", res.q)[:3, 3] - p) <= 1e-3
        assert res.rotation_error == 0.0
    assert hits == 30


def test_ik_same_seed_same_solution(kin):
    # a target that the warm start from home does not reach, so the random restarts matter
    T = kin.fk("left", [1.5, 0.8, 2.5, -1.0, 2.0, -1.5, -2.0])
    a = kin.solve_ik("left", T[:3, 3], T[:3, :3], q_init=kin.home_q("left"), rng=7)
    b = kin.solve_ik("left", T[:3, 3], T[:3, :3], q_init=kin.home_q("left"), rng=7)
    assert a.success and b.success and a.attempts > 1
    np.testing.assert_array_equal(a.q, b.q)
    assert a.iterations == b.iterations and a.attempts == b.attempts


def test_ik_prefers_the_solution_near_q_init(kin):
    q0 = kin.home_q("right")
    T = kin.fk("right", q0)
    res = kin.solve_ik("right", T[:3, 3], T[:3, :3], q_init=q0, rng=0)
    assert res.success and res.attempts == 1
    np.testing.assert_allclose(res.q, q0, atol=1e-9)
    # continuous joints are unwrapped towards q_init
    q1 = q0.copy()
    q1[6] += 2 * np.pi - 0.05
    res = kin.solve_ik("right", T[:3, 3], T[:3, :3], q_init=q1 - [0, 0, 0, 0, 0, 0, 0.05], rng=0)
    assert res.success
    assert abs(res.q[6] - q1[6]) < 0.2


def test_ik_unreachable_target_fails_cleanly(kin):
    res = kin.solve_ik("left", [2.0, 0.2, 1.0], np.eye(3), rng=0, restarts=3)
    assert not res.success and res.q is None
    assert res.error > 0.9  # best attempt is still about 1 m short
    assert res.attempts == 4
    assert not kin.reachable("right", [0.0, -2.0, 1.0], rng=0, restarts=3)


def test_ik_roll_symmetric_accepts_the_flipped_grasp(kin):
    q0 = kin.home_q("right")
    T = kin.fk("right", q0)
    R = T[:3, :3] @ FLIP  # the same grasp, gripper turned by 180 deg about the approach axis
    plain = kin.solve_ik("right", T[:3, 3], R, q_init=q0, rng=0)
    sym = kin.solve_ik("right", T[:3, 3], R, q_init=q0, rng=0, roll_symmetric=True)
    assert plain.success and sym.success and sym.flipped and not plain.flipped
    np.testing.assert_allclose(sym.q, q0, atol=1e-9)  # no motion needed at all
    F = kin.fk("right", plain.q)
    assert rot_angle(F[:3, :3].T @ R) < 1e-2
    assert np.max(np.abs(plain.q - q0)) > 0.5  # without the symmetry the arm has to move


def test_task_grid_reachability(kin):
    xs = np.linspace(0.45, 0.75, 3)
    ys = np.linspace(-0.4, 0.2, 4)
    zs = np.linspace(0.8, 1.4, 4)
    forward = down_low = down_high = 0
    for x in xs:
        for y in ys:
            for z in zs:
                forward += kin.reachable("right", [x, y, z], np.eye(3), rng=0, restarts=10)
                if z <= 1.0:
                    down_low += kin.reachable("right", [x, y, z], POINT_DOWN, rng=0, restarts=10)
                else:
                    down_high += kin.reachable("right", [x, y, z], POINT_DOWN, rng=0, restarts=10)
    assert forward >= 44  # of 48 (measured 46; the misses are too close to the shoulder)
    assert down_low >= 16  # of 24 (measured 18: only x <= 0.6 m)
    assert down_high == 0  # top-down grasps only near table height, as on the real PR2


# ------------------------------------------------------------------ motion timing


def test_plan_motion_honours_speed_limits_and_rests(kin):
    rng = np.random.default_rng(2)
    for arm in ARMS:
        vmax = kin.velocity_limits(arm)
        for _ in range(5):
            a, b = random_q(kin, arm, rng), random_q(kin, arm, rng)
            plan = kin.plan_motion(arm, a, b, dt=0.002)
            t = plan.times
            assert t[0] == 0.0 and t[-1] == pytest.approx(plan.duration)
            assert np.all(np.diff(t) <= 0.002 + 1e-12)
            q = plan.q(t)
            np.testing.assert_allclose(q[0], a, atol=1e-12)
            np.testing.assert_allclose(q[-1], b, atol=1e-12)
            qd = plan.qd(t)
            assert np.all(np.abs(qd) <= vmax * (1 + 1e-9))
            fd = np.diff(q, axis=0) / np.diff(t)[:, None]
            assert np.all(np.abs(fd) <= vmax * (1 + 1e-6))
            np.testing.assert_allclose(plan.qd([0.0, plan.duration]), 0.0, atol=1e-12)
            # shortest duration: the limiting joint reaches its limit at mid-motion
            peak = np.abs(plan.qd(plan.duration / 2)) / vmax
            assert peak.max() == pytest.approx(1.0) or plan.duration == pytest.approx(0.5)


def test_plan_motion_durations(kin):
    q = kin.home_q("left")
    assert kin.plan_motion("left", q, q).duration == 0.0
    small = q + np.r_[0.01, np.zeros(6)]
    assert kin.plan_motion("left", q, small).duration == pytest.approx(0.5)  # minimum
    big = q.copy()
    big[6] += 2 * np.pi  # a full wrist turn, e.g. the 360 deg scan of Sec. IV-B
    assert kin.plan_motion("left", q, big).duration == pytest.approx(1.875 * 2 * np.pi / 3.6)
    slow = PR2Kinematics(speed_scale=0.5)
    assert slow.plan_motion("left", q, big).duration == pytest.approx(1.875 * 4 * np.pi / 3.6)


def test_wrap_keeps_the_pose(kin):
    q = kin.home_q("left")
    q[4] += 4 * np.pi - 0.3
    q[6] -= 2 * np.pi
    w = kin.wrap("left", q)
    assert np.all(np.abs(w[CONTINUOUS]) <= np.pi)
    np.testing.assert_array_equal(w[~CONTINUOUS], q[~CONTINUOUS])
    np.testing.assert_allclose(kin.fk("left", w), kin.fk("left", q), atol=1e-12)


def test_plan_motion_via_and_tcp_poses(kin):
    a = kin.home_q("right")
    v = a + np.array([0.3, 0.2, 0.0, 0.3, 0.0, 0.0, 1.0])
    b = a + np.array([-0.2, 0.1, 0.3, 0.0, 0.5, 0.0, 0.0])
    plan = kin.plan_motion("right", a, b, via=[v])
    assert plan.keyframes.shape == (3, 7)
    t_via = plan.segment_durations[0]
    np.testing.assert_allclose(plan.q(t_via), v, atol=1e-12)
    np.testing.assert_allclose(plan.qd(t_via), 0.0, atol=1e-12)
    ts = np.linspace(0.0, plan.duration, 7)
    poses = plan.tcp_poses(ts)
    assert poses.shape == (7, 4, 4)
    for t, P in zip(ts, poses, strict=True):
        np.testing.assert_allclose(P, kin.fk("right", plan.q(t)), atol=1e-12)


def test_plan_to_pose_with_pregrasp(kin):
    q0 = kin.home_q("left")
    R = np.eye(3)
    p = np.array([0.6, 0.15, 0.95])
    pre = p - 0.1 * R[:, 0]
    plan = kin.plan_to_pose("left", q0, p, R, via=[(pre, R)], rng=0)
    assert plan is not None and plan.keyframes.shape == (3, 7)
    end = plan.tcp_poses([plan.duration])[0]
    assert np.linalg.norm(end[:3, 3] - p) <= 1e-3
    assert rot_angle(end[:3, :3].T @ R) <= 1e-2
    mid = plan.tcp_poses([plan.segment_durations[0]])[0]
    assert np.linalg.norm(mid[:3, 3] - pre) <= 1e-3
    # the final approach segment stays close to the straight line pre -> p
    ts = np.linspace(plan.segment_durations[0], plan.duration, 50)
    pts = plan.tcp_poses(ts)[:, :3, 3]
    u = (p - pre) / np.linalg.norm(p - pre)
    off = (pts - pre) - ((pts - pre) @ u)[:, None] * u
    assert np.linalg.norm(off, axis=1).max() < 0.01
    assert kin.plan_to_pose("left", q0, [2.5, 0.0, 1.0], R, rng=0, restarts=2) is None


# ------------------------------------------------------------------ validation


def test_bad_inputs_raise(kin):
    q = kin.home_q("left")
    with pytest.raises(InvalidInputError, match="arm"):
        kin.fk("middle", q)
    with pytest.raises(InvalidInputError, match=r"q: expected shape \(7,\), got \(6,\)"):
        kin.fk("left", q[:6])
    with pytest.raises(InvalidInputError, match="NaN"):
        kin.fk("left", np.full(7, np.nan))
    with pytest.raises(InvalidInputError, match="qs"):
        kin.fk_batch("left", np.zeros((0, 7)))
    with pytest.raises(InvalidInputError, match="position"):
        kin.solve_ik("left", [0.5, np.inf, 1.0])
    with pytest.raises(InvalidInputError, match="rotation"):
        kin.solve_ik("left", [0.5, 0.2, 1.0], np.ones((3, 3)))
    with pytest.raises(InvalidInputError, match="rng"):
        kin.solve_ik("left", [0.5, 0.2, 1.0], rng="seed")
    with pytest.raises(InvalidInputError, match="restarts"):
        kin.solve_ik("left", [0.5, 0.2, 1.0], restarts=-1)
    with pytest.raises(InvalidInputError, match="tol_pos"):
        kin.solve_ik("left", [0.5, 0.2, 1.0], tol_pos=0.0)
    with pytest.raises(InvalidInputError, match="q_init"):
        kin.solve_ik("left", [0.5, 0.2, 1.0], q_init=np.zeros(3))
    bad = q.copy()
    bad[3] = 0.5  # elbow flex above its upper limit 0
    with pytest.raises(InvalidInputError, match="elbow_flex"):
        kin.plan_motion("left", bad, q)
    with pytest.raises(InvalidInputError, match="dt"):
        kin.plan_motion("left", q, q, dt=0.0)
    with pytest.raises(InvalidInputError, match="via"):
        kin.plan_motion("left", q, q, via=np.zeros((2, 6)))
    with pytest.raises(InvalidInputError, match="via"):
        kin.plan_to_pose("left", q, [0.6, 0.2, 1.0], None, via=[[0.5, 0.2, 1.0]])
    with pytest.raises(InvalidInputError, match="torso_lift"):
        PR2Kinematics(torso_lift=0.5)
    with pytest.raises(InvalidInputError, match="speed_scale"):
        PR2Kinematics(speed_scale=2.0)
    with pytest.raises(InvalidInputError, match="tilt"):
        kin.head_camera_pose(0.0, 2.0)
    with pytest.raises(InvalidInputError, match="camera"):
        kin.head_camera_pose(camera="left/forearm_cam")
    with pytest.raises(InvalidInputError, match="camera"):
        kin.camera_fovy("nose")
    with pytest.raises(InvalidInputError, match="point"):
        kin.look_at([0.5, 0.0])
    with pytest.raises(InvalidInputError, match="part"):
        kin.link_visuals("tail")
    plan = kin.plan_motion("left", q, q + 0.1)
    with pytest.raises(InvalidInputError, match="times"):
        plan.q([np.nan])
    assert len(ARM_JOINTS) == 7
