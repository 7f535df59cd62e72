"""The scan's captures: ``view_settle_time`` after the holder's turn, never later than the free
arm's motion needs, the free arm moving while the holder goes to the scan pose; the plain and
the shadowed head view of a stop rendered as one pair."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from clothfold.interface import other_arm


def _instrument(robot):
    """Record every motion (start time, duration by arm, floor) and every capture (time, camera)."""
    scanning = robot.scanning
    motions, captures = [], []
    execute, view = scanning.motion.execute, scanning.cameras.view

    def recorded_execute(plans, *args, **kw):
        t0 = robot.physics.data.time
        out = execute(plans, *args, **kw)
        motions.append((t0, {a: p.duration for a, p in plans.items()}, kw.get("min_duration", 0.0)))
        return out

    def recorded_view(camera, *args, **kw):
        captures.append((robot.physics.data.time, camera))
        return view(camera, *args, **kw)

    pair = scanning.cameras.view_pair

    def recorded_pair(camera, *args, **kw):
        captures.append((robot.physics.data.time, camera))
        return pair(camera, *args, **kw)

    scanning.motion.execute = recorded_execute
    scanning.cameras.view = recorded_view
    scanning.cameras.view_pair = recorded_pair
    return motions, captures


def test_scan_captures_a_settle_after_the_turn(hanging, sim_config):
    robot = hanging.robot(sim_config)
    arm = hanging.arm
    free = other_arm(arm)
    dt = robot.config.timestep
    settle = robot.config.view_settle_time
    assert settle > 0
    # hold the shirt 6 cm beside the scan pose: the scan moves it there first
    scan_p = np.asarray(robot.config.scan_position, float)
    R = robot.gripper_pose(arm)[:3, :3]
    side = 1.0 if arm == "left" else -1.0  # towards the holder's own side: within its reach
    robot.scanning.motion.move(arm, scan_p + np.array([0.0, side * 0.06, 0.0]), R)
    motions, captures = _instrument(robot)
    n = 4
    views = robot.scan(arm, n)
    assert robot.fault == "" and len(views) >= n
    # the holder's move to the scan pose carries the free arm to its first forearm view
    _, first, _ = motions[0]
    assert set(first) == {arm, free} and first[free] > 0
    heads = [t for t, c in captures if c == "head"]  # a pair (plain, shadowed) or one view
    assert len(heads) == n
    # ... and, the holder at the scan pose, stays there for the first capture
    assert np.linalg.norm(robot.gripper_pose(arm)[:3, 3] - scan_p) < 0.02
    assert [m for m in motions[1:] if m[0] < heads[0]] == []
    turns = [m for m in motions[1:] if arm in m[1]]  # the n - 1 turns
    assert len(turns) == n - 1
    for (t0, durations, floor), t_capture in zip(turns, heads[1:], strict=True):
        turn = max(durations[arm], floor)
        free_motion = durations.get(free, 0.0)
        waited = t_capture - t0
        # the shirt rests view_settle_time after the turn ...
        assert waited >= turn + settle - dt - 1e-9
        # ... or until the free arm arrives, whichever is later, and no more than that
        assert waited <= max(turn + settle, free_motion) + 2 * dt + 1e-9  # steps round up


def test_view_pair_is_the_two_views_at_one_instant(hanging, sim_config):
    robot = hanging.robot(sim_config)
    cams = robot.scanning.cameras
    assert robot.config.depth_noise is None  # so that separate renders agree exactly
    plain, shadowed = cams.view_pair("head", arm=hanging.arm)
    one = cams.view("head", arm=hanging.arm)
    other = cams.view("head", shadows=True, arm=hanging.arm)
    assert (plain.shadows, shadowed.shadows) == (False, True)
    assert np.array_equal(plain.rgb, one.rgb) and np.array_equal(shadowed.rgb, other.rgb)
    assert not np.array_equal(plain.rgb, shadowed.rgb)  # the shadows show
    for v in (plain, shadowed):
        assert np.array_equal(v.depth, one.depth, equal_nan=True)
        assert np.array_equal(v.mask, one.mask) and v.mask.any()
        assert np.array_equal(v.camera_pose, one.camera_pose)
    # each view owns its arrays
    assert not np.shares_memory(plain.depth, shadowed.depth)
    assert not np.shares_memory(plain.mask, shadowed.mask)


def test_view_pair_refuses_an_unknown_camera(hanging, sim_config):
    from clothfold.errors import InvalidInputError

    robot = hanging.robot(sim_config)
    with pytest.raises(InvalidInputError, match="camera: expected one of"):
        robot.scanning.cameras.view_pair("wrist")
