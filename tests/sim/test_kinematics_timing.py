"""Tests of the PR2-like robot's motion timing (clothfold.sim.kinematics.timing)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from kinematics_helpers import random_q, rot_angle

from clothfold.errors import InvalidInputError
from clothfold.sim.kinematics import (
    ARMS,
    QUINTIC_PEAK_VELOCITY,
    IKSolver,
    MotionPlanner,
    PR2Kinematics,
    PR2Model,
)

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def kin() -> PR2Kinematics:
    return PR2Kinematics()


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
    assert slow.planner.speed_scale == 0.5 and slow.planner.min_duration == 0.5
    assert kin.segment_duration("left", q, big) == QUINTIC_PEAK_VELOCITY * 2 * np.pi / 3.6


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


def test_planner_on_a_bare_model_equals_the_facade():
    robot = PR2Model()
    kin = PR2Kinematics()
    planner = MotionPlanner(robot, IKSolver(robot))
    q0 = kin.home_q("left")
    p, R = np.array([0.6, 0.15, 0.95]), np.eye(3)
    a = planner.plan_to_pose("left", q0, p, R, via=[(p - 0.1 * R[:, 0], R)], rng=0)
    b = kin.plan_to_pose("left", q0, p, R, via=[(p - 0.1 * R[:, 0], R)], rng=0)
    assert a is not None and b is not None
    np.testing.assert_array_equal(a.keyframes, b.keyframes)
    np.testing.assert_array_equal(a.segment_durations, b.segment_durations)
    np.testing.assert_array_equal(a.tcp_poses(), b.tcp_poses())


def test_bad_inputs_raise(kin):
    q = kin.home_q("left")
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
    with pytest.raises(InvalidInputError, match="speed_scale"):
        PR2Kinematics(speed_scale=2.0)
    with pytest.raises(InvalidInputError, match="min_duration"):
        PR2Kinematics(min_duration=-1.0)
    with pytest.raises(InvalidInputError, match="speed_scale"):
        PR2Kinematics(speed_scale=2.0, torso_lift=0.5)  # checked first, as before
    with pytest.raises(InvalidInputError, match="torso_lift"):
        PR2Kinematics(torso_lift=0.5)
    with pytest.raises(InvalidInputError, match="q_to"):
        kin.segment_duration("left", q, q[:6])
    plan = kin.plan_motion("left", q, q + 0.1)
    with pytest.raises(InvalidInputError, match="times"):
        plan.q([np.nan])
