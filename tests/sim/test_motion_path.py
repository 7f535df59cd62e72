"""Motion.execute_path (one smooth motion through via poses) and the fold's settings."""

import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.garment import tshirt_dimensions
from clothfold.sim import SimConfig, SimRobot
from clothfold.sim.fold import _tilted, fold_length


@pytest.fixture(scope="module")
def robot(sim_config):
    return SimRobot(sim_config)


def _side(s):
    return np.array([0.0, s * 0.12, 0.0])


def _track(robot, run):
    ph = robot.physics
    out = []

    def cb(_):
        out.append([ph.gripper_pose(a)[:3, 3].copy() for a in ("left", "right")])

    ph.add_step_callback(cb, ph.config.timestep)
    try:
        dur = run()
    finally:
        ph.remove_step_callback(cb)
    return dur, np.array(out)  # (T, 2, 3)


def test_execute_path_goes_through_the_vias_without_stopping(robot):
    mo = robot.motion
    dt = robot.config.timestep
    speed = 0.2
    centres = [np.array([0.6 + 0.03 * k, 0.0, 1.1 - 0.05 * k]) for k in range(5)]
    plans = {}
    for a, s in (("left", 1.0), ("right", -1.0)):
        keys = [(c + _side(s), _tilted(a, 0.3)) for c in centres]
        plans[a] = mo.plan(a, keys[-1][0], keys[-1][1], via=keys[:-1])
    dur, P = _track(robot, lambda: mo.execute_path(plans, speed))
    assert len(P) == pytest.approx(dur / dt, abs=2)
    v = np.linalg.norm(np.diff(P, axis=0), axis=2) / dt  # (T-1, 2) TCP speeds
    assert v.max() <= 1.25 * speed  # the peak is about `speed`
    for a, (arm, s) in enumerate((("left", 1.0), ("right", -1.0))):
        for c in centres[1:-1]:
            k = int(np.argmin(np.linalg.norm(P[:, a] - (c + _side(s)), axis=1)))
            # through each via (within a few mm) and still moving there
            assert np.linalg.norm(P[k, a] - (c + _side(s))) < 0.006
            assert v[min(k, len(v) - 1), a] > 0.3 * speed
        np.testing.assert_allclose(P[-1, a], centres[-1] + _side(s), atol=0.003)
        np.testing.assert_allclose(robot.physics.arms[arm].q, plans[arm].q_goal)
    # the same plans run by execute stop at every via: slower, and at rest in between
    back = {
        a: mo.plan(a, centres[0] + _side(s), _tilted(a, 0.3))
        for a, s in (("left", 1.0), ("right", -1.0))
    }
    mo.execute(back)
    plans = {
        a: mo.plan(
            a,
            centres[-1] + _side(s),
            _tilted(a, 0.3),
            via=[(c + _side(s), _tilted(a, 0.3)) for c in centres[:-1]],
        )
        for a, s in (("left", 1.0), ("right", -1.0))
    }
    _, Q = _track(robot, lambda: mo.execute(plans))
    w = np.linalg.norm(np.diff(Q, axis=0), axis=2) / dt
    assert (w[5:-5] < 0.01).any()  # comes to rest at a via


def test_fold_settings(coarse_mesh):
    robot = SimRobot(SimConfig(mesh=coarse_mesh, image_width=160, image_height=120))
    size = getattr(robot.scene.mesh, "size", "M")
    assert fold_length(robot.physics) == pytest.approx(tshirt_dimensions(size).body_length)
    robot.config = SimConfig(mesh=coarse_mesh, fold_length=0.5)
    assert fold_length(robot.physics) == 0.5
    with pytest.raises(InvalidInputError, match="fold_style"):
        SimConfig(fold_style="roll")
    with pytest.raises(InvalidInputError, match="fold_speed"):
        SimConfig(fold_speed=0.0)
    with pytest.raises(InvalidInputError, match="fold_lay_back"):
        SimConfig(fold_lay_back=-0.1)
    for bad in (-1, 21, 1.5):
        with pytest.raises(InvalidInputError, match="fold_shakes"):
            SimConfig(fold_shakes=bad)
    with pytest.raises(InvalidInputError, match="fold_shake_drop"):
        SimConfig(fold_shake_drop=0.0)
    with pytest.raises(InvalidInputError, match="fold_shake_speed"):
        SimConfig(fold_shake_speed=-1.0)
    for bad in (-1.0, 100.5, True):
        with pytest.raises(InvalidInputError, match="fold_hang_percentile: expected a percentile"):
            SimConfig(fold_hang_percentile=bad)
    with pytest.raises(InvalidInputError, match="fold_hang_margin"):
        SimConfig(fold_hang_margin=-0.01)


def test_the_fold_measures_how_far_the_shirt_hangs_from_its_lowest_sensed_point():
    # the packaged two-gripper states, against the truth's lowest vertex: the lowest sensed
    # point (the default) is within 3 cm; the 2nd percentile (before) was 8-11 cm short, and the
    # hem was pressed onto the table by that much
    from clothfold.sim.scenarios import library_states

    for path in library_states("both_held"):
        errors = {}
        for pct in (0.0, 2.0):
            robot = SimRobot(SimConfig(fold_hang_percentile=pct, fold_hang_margin=0.0))
            robot.load_state(path)
            centre = np.mean([robot.gripper_pose(a)[:3, 3] for a in ("left", "right")], axis=0)
            true = centre[2] - robot.truth()["cloth_vertices"][:, 2].min()
            errors[pct] = robot.folding._hanging_length(centre) - true
        assert abs(errors[0.0]) <= 0.03, (path.name, errors)
        assert errors[2.0] <= -0.05, (path.name, errors)


@pytest.mark.parametrize("shakes", [0, 2])
def test_shake_drops_and_catches_the_shirt(robot, shakes):
    from clothfold.sim.fold import Fold

    cfg = robot.config
    robot.config = SimConfig(
        mesh=cfg.mesh, image_width=160, image_height=120, fold_shakes=shakes, fold_shake_drop=0.1
    )
    try:
        fold = Fold(robot.physics, robot.motion, robot.cameras)
        width = 0.24
        centre = np.array([0.7, 0.0, 1.15])
        fold._path([centre], fold._turns([0.0]), width)
        _, P = _track(robot, lambda: fold._shake(centre, width))
    finally:
        robot.config = cfg
    if shakes == 0:
        assert len(P) == 0
        return
    z = P[:, :, 2].mean(axis=1)
    # down by the drop and back up, `shakes` times: one low point per shake
    low = z < centre[2] - 0.09
    assert z.min() == pytest.approx(centre[2] - 0.1, abs=0.004)
    assert int(np.count_nonzero(np.diff(low.astype(int)) == 1)) + int(low[0]) == shakes
    np.testing.assert_allclose(P[-1].mean(axis=0), centre, atol=0.003)
    # both grippers keep their spacing; faster than the fold's motions, at most fold_shake_speed
    # (1 m/s; the arms' joint speed limits bind first)
    np.testing.assert_allclose(np.abs(P[:, 0, 1] - P[:, 1, 1]), width, atol=0.003)
    v = np.linalg.norm(np.diff(P[:, 0], axis=0), axis=1) / cfg.timestep
    assert 1.2 * cfg.fold_speed < v.max() <= 1.25 * cfg.fold_shake_speed


def test_fold_hold_frames(robot):
    """upright: the verification's frame leaned forwards about y; forward: tilted down."""
    from clothfold.sim.fold import Fold, _turned_up
    from clothfold.transforms import frame_from_axes

    up = frame_from_axes([0.0, 0.0, 1.0], [1.0, 0.0, 0.0])  # the verification presents so
    np.testing.assert_allclose(_turned_up(0.0), up, atol=1e-12)
    end = _turned_up(np.pi / 2)
    np.testing.assert_allclose(end[:, 0], [1.0, 0.0, 0.0], atol=1e-12)  # fingers forwards
    np.testing.assert_allclose(end[:, 1], [0.0, 0.0, -1.0], atol=1e-12)  # closing down
    for ang in (0.3, 1.0):
        R = _turned_up(ang)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        # a turn about y: the axis along the fold line is unchanged, the approach leans forwards
        np.testing.assert_allclose(R[:, 2], up[:, 2], atol=1e-12)
        np.testing.assert_allclose(R[:, 0], [np.sin(ang), 0.0, np.cos(ang)], atol=1e-12)
    cfg = robot.config
    fold = Fold(robot.physics, robot.motion, robot.cameras)
    try:
        robot.config = SimConfig(mesh=cfg.mesh, fold_hold="upright")
        turns = fold._turns([0.5])[0]
        for a in ("left", "right"):
            np.testing.assert_allclose(turns[a], _turned_up(0.5))
        robot.config = SimConfig(mesh=cfg.mesh, fold_hold="forward")
        turns = fold._turns([0.5])[0]
        np.testing.assert_allclose(turns["left"], _tilted("left", 0.5))
        np.testing.assert_allclose(turns["right"], _tilted("right", 0.5))
    finally:
        robot.config = cfg
    with pytest.raises(InvalidInputError, match="fold_hold"):
        SimConfig(fold_hold="sideways")
    with pytest.raises(InvalidInputError, match="fold_lean"):
        SimConfig(fold_lean=95.0)


def test_upright_hold_leans_further_where_the_arms_do_not_reach(robot):
    from clothfold.sim.fold import Fold, _turned_up
    from clothfold.sim.physics import Unreachable

    cfg = robot.config
    robot.config = SimConfig(mesh=cfg.mesh, image_width=160, image_height=120, fold_hold="upright")
    try:
        fold = Fold(robot.physics, robot.motion, robot.cameras)
        width = 0.24
        low = np.array([0.8, 0.0, 0.8])  # out of reach leaning 30°, reached leaning 45°
        with pytest.raises(Unreachable):
            fold._path([low], fold._turns([np.deg2rad(30.0)]), width)
        lean = fold._leaning_path([low], np.deg2rad(30.0), width)
        assert lean == pytest.approx(np.deg2rad(45.0))
        for a, s in (("left", 1.0), ("right", -1.0)):
            pose = robot.gripper_pose(a)
            want = low + np.array([0.0, s * width / 2, 0.0])
            np.testing.assert_allclose(pose[:3, 3], want, atol=0.003)
            np.testing.assert_allclose(pose[:3, :3], _turned_up(lean), atol=5e-3)  # IK: < 0.3°
        with pytest.raises(Unreachable):
            fold._leaning_path([np.array([1.4, 0.0, 0.8])], np.deg2rad(30.0), width)
    finally:
        robot.config = cfg
