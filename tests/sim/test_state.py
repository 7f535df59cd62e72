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
    """A few steps of an episode (a turn, a look, a noisy view), a digest after each."""
    out = []
    robot.rotate_held(arm, 0.6)
    out.append(_digest(robot))
    out.append(_digest(robot, robot.scan(arm, 1)))
    robot.step(0.1)
    out.append(_digest(robot, [robot.render_view("head")]))
    return out


def test_loaded_state_continues_bit_identically(hanging, sim_config, tmp_path):
    robot = hanging.robot(sim_config)
    arm = hanging.arm
    assert arm is not None and robot.holding(arm)
    robot.step(0.1)  # a state that is not the fixture's
    path = tmp_path / "state.npz"
    state = robot.save_state(path, name="hanging", info={"seed": 7, "arm": arm})
    assert path.stat().st_size < 200_000
    fresh = SimRobot(sim_config)  # flat shirt, another rng: everything must come from the file
    before = _digest(fresh)
    fresh.load_state(path)
    assert fresh.time == pytest.approx(robot.time) and fresh.holding(arm)
    assert _digest(fresh) == _digest(robot) != before
    expected = _continue(robot, arm)
    assert _continue(fresh, arm) == expected
    # the file reads back as saved; the in-memory state loads into a robot that already ran
    again = SimState.load(path)
    assert again.name == "hanging" and again.info == {"seed": 7, "arm": arm}
    assert again.time == pytest.approx(state.time)
    fresh.load_state(state)
    assert _continue(fresh, arm) == expected


def test_state_of_another_scene_or_file_is_refused(hanging, sim_config, tmp_path, coarse_mesh):
    robot = hanging.robot(sim_config)
    path = hanging.state.save(tmp_path / "s.npz")
    other = SimRobot(SimConfig(mesh=coarse_mesh, self_collision=False))
    with pytest.raises(InvalidInputError, match="state: expected a state of this robot's scene"):
        other.load_state(path)
    bad = tmp_path / "notes.npz"
    bad.write_text("not a state")
    with pytest.raises(InvalidInputError, match="path: expected a saved simulator state"):
        robot.load_state(bad)
    with pytest.raises(InvalidInputError, match="name: expected a str"):
        robot.save_state(name=3)
    with pytest.raises(InvalidInputError, match="info: expected JSON-compatible"):
        robot.save_state(info={"pose": object()})
    with pytest.raises(InvalidInputError, match="state: expected a SimState"):
        restore_state(robot.physics, "after pickup")
