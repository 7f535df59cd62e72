"""Skill: the open-loop fold onto the table (Sec. III-B step 8).

Both grippers hold the shoulders. Sleeves and sides are turned inwards (each gripper turns 60°
towards the other while they close in), then the shirt is laid onto the table in one motion: the
grippers hold it over the far part of the table with the hem touching down
(``SimConfig.fold_x``, ``fold_hem_height``), come back towards the robot and down
(``fold_near_x``), so the lower half is laid out away from the robot, then go forwards again
just above the table, laying the upper half over the lower one; they let go and lift straight
up (backing out along the approach axis would drag the laid shirt with the palm). The paper gives
no more detail than "the sleeves and shirt sides are rotated inwards and the shirt is placed on
a table with one folding motion"; the key poses are clothfold's.
"""

from __future__ import annotations

import numpy as np

from clothfold.interface import ARMS
from clothfold.transforms import frame_from_axes, rot_z

from .motion import Motion
from .physics import Physics, Unreachable
from .verification import hold_width

__all__ = ["Fold"]

_UP = np.array([0.0, 0.0, 1.0])


class Fold:
    """The fold skill.

    Parameters
    ----------
    physics, motion
        The simulator's layers.
    """

    def __init__(self, physics: Physics, motion: Motion) -> None:
        self.p = physics
        self.motion = motion

    def fold(self) -> bool:
        """Run the fold; whether the motion ran (False when a key pose is out of reach)."""
        ph, mo = self.p, self.motion
        cfg = ph.config
        top = cfg.table_top
        width = hold_width(ph)
        fwd = {
            "left": frame_from_axes([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            "right": frame_from_axes([1.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
        }
        try:
            # 1. hold the shirt up over the table
            c = np.array([cfg.fold_near_x, 0.0, cfg.fold_height])
            mo.execute(mo.pair_plans(c, width, 0.0, fwd))
            ph.settle_hanging()
            # 2. sleeves and sides inwards: each gripper turns towards the other, closing in
            turn = np.deg2rad(60.0)
            plans = {
                "left": mo.plan(
                    "left", c + np.array([0.0, 0.35 * width, 0.0]), rot_z(-turn) @ fwd["left"]
                ),
                "right": mo.plan(
                    "right", c - np.array([0.0, 0.35 * width, 0.0]), rot_z(turn) @ fwd["right"]
                ),
            }
            mo.execute(plans)
            ph.settle(0.3, min_time=0.3)
            # 3. one folding motion: the hem touches down far out, the grippers come back and
            # down (the lower half is laid out away from the robot), then go forwards again low
            # over it (the upper half is laid over the lower one)
            far, near = cfg.fold_x, cfg.fold_near_x
            keys = (
                np.array([far, 0.0, top + cfg.fold_hem_height]),
                np.array([near, 0.0, top + 0.5 * cfg.fold_hem_height]),
                np.array([far, 0.0, top + 0.08]),
            )
            for target in keys:
                mo.execute(mo.pair_plans(target, 0.7 * width, 0.0, fwd))
        except Unreachable:
            return False
        # Let go and lift straight up.
        for a in ARMS:
            ph.slots[a].release(ph.data)
            ph.arms[a].closed = False
            ph.arms[a].sensed = 0.0
            ph.arms[a].contents = None
            ph.set_collisions(a, fingers=False, palm=False)
        mo.execute(
            {},
            {a: (ph.arms[a].opening, cfg.gripper.max_opening) for a in ARMS},
            min_duration=cfg.gripper_time,
        )
        try:
            mo.execute(
                {
                    a: mo.plan(
                        a, ph.gripper_pose(a)[:3, 3] + 0.15 * _UP, ph.gripper_pose(a)[:3, :3]
                    )
                    for a in ARMS
                }
            )
        except Unreachable:
            pass
        for a in ARMS:
            ph.set_collisions(a, fingers=True, palm=True)
        ph.settle(cfg.settle_time, min_time=0.2)
        ph.look_at(ph.table_point())
        return True
