"""Saved simulator states: a loaded state continues bit-identically."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.sim import SimConfig, SimRobot, SimState
from clothfold.sim.state import restore_state


def _digest(robot: SimRobot, views=()) -> str:
    h = hashlib.sha256()
    d = robot.data
    for a in (d.qpos, d.qvel, d.qacc_warmstart, d.mocap_pos, d.mocap_quat, d.eq_active):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr(robot.time).encode())
    for v in views:
        for a in (v.rgb, v.depth, v.mask, v.camera_pose, v.gripper_pose):
            h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr(robot.truth(markers=False)["held_vertices"]).encode())
    return h.hexdigest()


def _continue(robot: SimRobot, arm: str) -> list[str]:
    """A few steps of an episode, with a digest of the state after each."""
    out = []
    views = robot.scan(arm, 2)
    out.append(_digest(robot, views))
    robot.rotate_held(arm, 0.6)
    out.append(_digest(robot))
    robot.step(0.2)
    out.append(_digest(robot, [robot.render_view("head")]))
    return out


@pytest.fixture(scope="module")
def picked_up(sim_config):
    robot = SimRobot(sim_config, seed=3)
    arm = robot.pick_up_highest_point()
    assert arm is not None and not robot.fault
    return robot, arm


def test_loaded_state_continues_bit_identically(picked_up, sim_config, tmp_path):
    robot, arm = picked_up
    path = tmp_path / "after_pickup.npz"
    state = robot.save_state(path, name="after pickup", info={"seed": 3, "arm": arm})
    assert path.stat().st_size < 200_000
    fresh = SimRobot(sim_config)  # flat shirt, another rng: everything must come from the file
    fresh.load_state(path)
    assert fresh.time == pytest.approx(robot.time) and fresh.holding(arm)
    assert _digest(fresh) == _digest(robot)
    expected = _continue(robot, arm)
    assert _continue(fresh, arm) == expected
    # the in-memory state loads the same way, also into a robot that already ran
    again = SimState.load(path)
    assert again.name == "after pickup" and again.info == {"seed": 3, "arm": arm}
    fresh.load_state(state)
    assert _continue(fresh, arm) == expected


def test_saving_does_not_change_the_run(sim_config):
    a = SimRobot(sim_config, seed=5)
    b = SimRobot(sim_config, seed=5)
    a.save_state(name="after reset")
    assert _digest(a) == _digest(b)
    a.step(0.1)
    b.step(0.1)
    assert _digest(a) == _digest(b)


def test_state_of_another_scene_or_file_is_refused(picked_up, tmp_path, coarse_mesh):
    robot, _ = picked_up
    path = robot.save_state(tmp_path / "s.npz").save(tmp_path / "s.npz")
    other = SimRobot(SimConfig(mesh=coarse_mesh, self_collision=False))
    with pytest.raises(InvalidInputError, match="state: expected a state of this robot's scene"):
        other.load_state(path)
    bad = tmp_path / "notes.npz"
    bad.write_text("not a state")
    with pytest.raises(InvalidInputError, match="path: expected a saved simulator state"):
        robot.load_state(bad)
    with pytest.raises(InvalidInputError, match="state: expected a SimState"):
        restore_state(robot.physics, "after pickup")
