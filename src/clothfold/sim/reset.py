"""The crumpled reset: a random crumpled shirt on the table, all randomness from the seed.

The flat shirt is turned so that a random vertex is on top (random yaw), hung from that vertex
for a moment by the left gripper's slots (the gripper's geoms do not collide during the reset),
then laid down onto the table along a random direction within 30° of the table's long axis while
the hanging point descends (which folds and crumples it), released and left to settle.
"""

from __future__ import annotations

import mujoco
import numpy as np

from clothfold.errors import InvalidInputError
from clothfold.interface import ARMS
from clothfold.transforms import make_pose, rot_z, rotation_between

from .physics import Physics, SimFault

__all__ = ["crumple", "reset"]

_UP = np.array([0.0, 0.0, 1.0])


def reset(physics: Physics, seed: int | None = None) -> None:
    """Seed the episode's generator, reset the state and drop the shirt (a fault is recorded).

    Parameters
    ----------
    physics : Physics
        The simulation to reset.
    seed : int, optional
        Seed of the episode's random generator (crumpling and IK restarts).
    """
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)):
        raise InvalidInputError(f"seed: expected an int or None, got {type(seed).__name__}")
    physics.rng = np.random.default_rng(seed)
    physics.init_state()
    try:
        crumple(physics)
    except SimFault as exc:
        physics.fault = str(exc)
    physics.t0 = float(physics.data.time)


def crumple(physics: Physics) -> None:
    """Hang the shirt from a random vertex, lay it down crumpled and let it settle.

    Raises
    ------
    SimFault
        If the simulation became invalid.
    """
    ph = physics
    cfg, rng, d = ph.config, ph.rng, ph.data
    rest = ph.scene.rest_vertices
    v0 = int(rng.integers(ph.nv))
    X = rest - rest[v0]
    down = rest.mean(axis=0) - rest[v0]
    # Rotate so that v0 is on top (its direction to the centroid points down), random yaw.
    R0 = rotation_between(down, -_UP)
    R = rot_z(float(rng.uniform(0, 2 * np.pi))) @ R0
    X = X @ R.T
    hang = float(-X[:, 2].min())
    top = cfg.table_top
    dc = np.asarray(cfg.drop_center, float)
    centre = np.array([dc[0], dc[1], 0.0]) + np.array(
        [rng.uniform(-0.04, 0.04), rng.uniform(-0.08, 0.08), 0.0]
    )
    # Lay it down along a random direction within 30° of the table's long (y) axis.
    heading = float(rng.choice([-1.0, 1.0])) * np.pi / 2 + float(rng.uniform(-0.5, 0.5))
    sweep_dir = rot_z(heading)[:, 0]
    sweep = float(rng.uniform(0.25, 0.4))
    start = centre - sweep_dir * sweep / 2
    start[2] = top + hang + 0.04
    X = X + start
    d.qpos[ph.ids.vert_qpos] = X - ph.scene.rest_vertices
    d.qvel[:] = 0.0
    mujoco.mj_forward(ph.model, d)
    # Hold the top vertex and its neighbours (a patch) with the left gripper's slots; the
    # gripper's geoms do not collide during the reset.
    patch = np.unique(ph.faces[np.any(ph.faces == v0, axis=1)])
    patch = patch[: ph.slots["left"].capacity]
    holder = "left"
    for arm in ARMS:
        ph.set_collisions(arm, fingers=False, palm=False)
    T = make_pose(np.eye(3), start)
    ph.apply_gripper(holder, T, cfg.gripper.max_opening)
    mujoco.mj_forward(ph.model, d)
    ph.slots[holder].attach(d, patch)
    dt = cfg.timestep
    ph.run(int(0.3 / dt))
    n = round(float(rng.uniform(0.5, 0.8)) / dt)
    s = (np.arange(n) + 1) / n
    s = s * s * (3 - 2 * s)
    end = centre.copy()
    end[2] = top + 0.03
    poses = np.repeat(T[None], n, axis=0)
    poses[:, :3, 3] = start + s[:, None] * (end - start)
    ph.run(n, {holder: (poses, np.full(n, cfg.gripper.max_opening))})
    ph.slots[holder].release(d)
    # Park the gripper again (it never collided) and let the cloth settle.
    ph.apply_gripper(holder, ph.park_pose(holder), cfg.gripper.max_opening)
    ph.settle(cfg.settle_time, min_time=0.5, speed=cfg.settle_speed)
    for arm in ARMS:
        ph.set_collisions(arm, fingers=True, palm=True)
    ph.look_at(ph.table_point())
    mujoco.mj_forward(ph.model, d)
