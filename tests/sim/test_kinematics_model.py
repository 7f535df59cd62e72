"""Tests of the PR2-like kinematic model: limits, home keyframe, forward kinematics, cameras
(clothfold.sim.kinematics.model)."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from kinematics_helpers import CONTINUOUS, random_q  # noqa: E402

from clothfold.errors import InvalidInputError  # noqa: E402
from clothfold.sim.kinematics import (  # noqa: E402
    ARM_JOINTS,
    ARM_LINKS,
    ARMS,
    BODY_LINKS,
    HEAD_CAMERAS,
    HOME_KEYFRAME,
    PR2Model,
    pr2_model_path,
)

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def kin() -> PR2Model:
    return PR2Model()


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


def test_defaults_are_the_home_keyframe():
    m = mujoco.MjModel.from_xml_path(pr2_model_path())
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(HOME_KEYFRAME).id)
    k = PR2Model()
    np.testing.assert_array_equal(k.home_q("left"), [1.15, 0.3, 1.57, -1.95, -2.95, -0.8, 1.7])
    np.testing.assert_array_equal(k.home_q("right"), [-1.15, 0.3, -1.57, -1.95, 2.95, -0.8, -1.7])
    for arm in ARMS:
        idx = k.qpos_indices(arm)
        assert [int(m.jnt_qposadr[m.joint(f"{arm}/{j}").id]) for j in ARM_JOINTS] == list(idx)
        np.testing.assert_array_equal(k.home_q(arm), d.qpos[idx])
        np.testing.assert_array_equal(k.data.qpos[idx], d.qpos[idx])  # the arms start at home
    assert k.torso_lift == 0.2 == d.qpos[m.joint("torso_lift").qposadr[0]]
    assert (k.head_pan, k.head_tilt) == (0.0, 0.75)
    np.testing.assert_array_equal(k.data.qpos, d.qpos)
    # forward() brings the data's poses up to date with a qpos written directly
    k.data.qpos[k.qpos_indices("left")] = 0.0
    k.forward()
    tcp = k.data.site_xpos[m.site("left/tcp").id]
    np.testing.assert_allclose(tcp, k.fk("left", np.zeros(7))[:3, 3], atol=1e-12)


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
    k = PR2Model(torso_lift=0.0)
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
    assert list(kin.body_link_poses()) == list(BODY_LINKS)


def test_wrap_keeps_the_pose(kin):
    q = kin.home_q("left")
    q[4] += 4 * np.pi - 0.3
    q[6] -= 2 * np.pi
    w = kin.wrap("left", q)
    assert np.all(np.abs(w[CONTINUOUS]) <= np.pi)
    np.testing.assert_array_equal(w[~CONTINUOUS], q[~CONTINUOUS])
    np.testing.assert_allclose(kin.fk("left", w), kin.fk("left", q), atol=1e-12)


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
    with pytest.raises(InvalidInputError, match="torso_lift"):
        PR2Model(torso_lift=0.5)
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
    with pytest.raises(InvalidInputError, match="arm"):
        kin.qpos_indices("middle")
    assert len(ARM_JOINTS) == 7
