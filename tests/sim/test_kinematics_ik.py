"""Tests of the PR2-like robot's IK and collision check (clothfold.sim.kinematics.ik)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from kinematics_helpers import FLIP, POINT_DOWN, random_free_q, rot_angle

from clothfold.errors import InvalidInputError
from clothfold.sim.kinematics import ARMS, IKSolver, PR2Kinematics, PR2Model

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def kin() -> PR2Kinematics:
    return PR2Kinematics()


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


def test_solver_on_a_bare_model_equals_the_facade():
    """IKSolver over a fresh PR2Model gives what a fresh PR2Kinematics gives, bit for bit.

    (Both fresh: the result may differ in the last bit with the other arm's entries of the
    shared ``qpos``, which earlier calls leave behind.)
    """
    robot = PR2Model()
    ik = IKSolver(robot)
    kin = PR2Kinematics()
    T = kin.fk("left", [1.5, 0.8, 2.5, -1.0, 2.0, -1.5, -2.0])
    a = ik.solve("left", T[:3, 3], T[:3, :3], rng=7)
    b = kin.solve_ik("left", T[:3, 3], T[:3, :3], rng=7)
    assert a.success and b.success
    np.testing.assert_array_equal(a.q, b.q)
    assert (a.iterations, a.attempts, a.error, a.flipped) == (
        b.iterations,
        b.attempts,
        b.error,
        b.flipped,
    )
    # solve restores the arm entries of the shared data that it writes
    before = robot.data.qpos.copy()
    ik.solve("right", T[:3, 3], rng=0, other_q=np.zeros(7))
    np.testing.assert_array_equal(robot.data.qpos, before)


def test_bad_inputs_raise(kin):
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
    with pytest.raises(InvalidInputError, match="other_q"):
        kin.collides("left", np.zeros(7), other_q=np.zeros(6))
    with pytest.raises(InvalidInputError, match="arm"):
        kin.ik.solve("middle", [0.5, 0.2, 1.0])
