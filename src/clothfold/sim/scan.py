"""Skill: turn the held shirt in front of the cameras (Sec. III-B step 2, Sec. IV-B).

The holding gripper goes to ``SimConfig.scan_position``, pointing up (deviation: the PR2-like
arm reaches that height only so), and turns about the vertical through its TCP in
``n_views`` stops. At every stop the head camera captures an RGB view without shadows (markers)
and, if ``SimConfig.scan_shadows``, one with shadows (folds); the free arm, moving up and down
between stops while the shirt turns, points its forearm camera at the shirt and captures a view
too. The capture comes ``SimConfig.view_settle_time`` after the holder's turn ends (or when the
free arm arrives, if later); the free arm goes to its first view while the holder moves to the
scan pose.
"""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import NDArray

from clothfold.interface import Arm, View, other_arm
from clothfold.transforms import frame_from_axes, rot_z

from .kinematics import MotionPlan
from .motion import Motion
from .physics import Physics, Unreachable
from .views import Cameras

__all__ = ["Scan", "scan_rotation"]

_UP = np.array([0.0, 0.0, 1.0])


def scan_rotation(physics: Physics, arm: str) -> NDArray[np.float64]:
    """(3, 3) gripper rotation for the scan: approach up, closing axis kept horizontal."""
    R = physics.gripper_pose(arm)[:3, :3]
    c = R[:, 1].copy()
    c[2] = 0.0
    if np.linalg.norm(c) < 1e-6:
        c = np.array([0.0, 1.0, 0.0])
    return frame_from_axes(_UP, c)


class Scan:
    """The scan skill and the turn of the held shirt.

    Parameters
    ----------
    physics, motion, cameras
        The simulator's layers.
    """

    def __init__(self, physics: Physics, motion: Motion, cameras: Cameras) -> None:
        self.p = physics
        self.motion = motion
        self.cameras = cameras

    def rotation_plan(self, a: str, angle: float) -> MotionPlan:
        """Plan a turn of gripper ``a`` by ``angle`` [rad] about the vertical through its TCP."""
        ph = self.p
        T = ph.gripper_pose(a)
        if abs(T[2, 0]) > 0.999:  # approach vertical: a pure wrist roll
            sign = 1.0 if T[2, 0] > 0 else -1.0
            q = ph.arms[a].q.copy()
            q[6] += sign * angle
            lo, hi = ph.kinematics.joint_limits(a)
            if not lo[6] <= q[6] <= hi[6]:
                q[6] -= np.sign(q[6]) * 2 * np.pi
            return self.motion.plan_q(a, q)
        return self.motion.plan(a, T[:3, 3], rot_z(angle) @ T[:3, :3])

    def rotate(self, a: str, angle: float, extra: dict[str, MotionPlan] | None = None) -> float:
        """Turn gripper ``a`` by ``angle`` [rad] while the ``extra`` plans run.

        The turn is no faster than ``SimConfig.scan_rate``. Returns how long the turn itself
        takes [s] (the ``extra`` plans may run longer).
        """
        turn = self.rotation_plan(a, angle)
        plans = {a: turn}
        plans.update(extra or {})
        least = abs(angle) / self.p.config.scan_rate
        self.motion.execute(plans, min_duration=least)
        return max(turn.duration, least)

    def scan(self, a: str, n: int) -> list[View]:
        """Scan the shirt held by ``a`` in ``n`` stops; the views in capture order.

        The stops are at ``k · 360° / n``; the shirt is left at the last one (the closing turn
        back to 0° would add no view).
        """
        ph = self.p
        cfg = ph.config
        below = np.array([0.0, 0.0, cfg.scan_look_below])
        scan_p = np.asarray(cfg.scan_position, float)
        free = other_arm(cast(Arm, a))
        use_free = not ph.arms[free].closed
        T = ph.gripper_pose(a)
        placed = False  # the free arm is at its first view already
        if np.linalg.norm(T[:3, 3] - scan_p) > 0.02 or T[2, 0] < 0.999:
            # the free arm goes to its first forearm view while the holder moves and the shirt
            # comes to rest (no idle waiting)
            try:
                plans = {a: self.motion.plan(a, scan_p, scan_rotation(ph, a), roll_symmetric=True)}
                if use_free:
                    first = self._forearm_view_plan(free, scan_p - below, 0)
                    if first is not None:
                        plans[free] = first
                self.motion.execute(plans)
                placed = free in plans
            except Unreachable:
                pass
            ph.settle_hanging()
        held_at = ph.gripper_pose(a)[:3, 3]
        centre = held_at - below
        # a view planned for the scan pose serves if the holder got there
        placed = placed and bool(np.linalg.norm(held_at - scan_p) <= 0.02)
        ph.look_at(centre)
        views: list[View] = []
        for k in range(n):
            extra: dict[str, MotionPlan] = {}
            if use_free and not (k == 0 and placed):
                plan = self._forearm_view_plan(free, centre, k)
                if plan is not None:
                    extra[free] = plan
            turn = 0.0  # how long the holder's turn took [s]
            if k > 0:
                turn = self.rotate(a, 2 * np.pi / n, extra)
            elif extra:
                self.motion.execute(extra)
            # the shirt rests view_settle_time after the holder's turn; the time the free arm
            # went on moving after the turn counts towards it
            moved = max([turn] + [p.duration for p in extra.values()])
            rest = cfg.view_settle_time - (moved - turn)
            if rest > 0:
                ph.run(int(np.ceil(rest / cfg.timestep - 1e-9)))
            if cfg.scan_shadows:
                views.extend(self.cameras.view_pair("head", arm=a))
            else:
                views.append(self.cameras.view("head", arm=a))
            if use_free:
                views.append(self.cameras.view(f"{free}_forearm", arm=a))
        return views  # the last stop is (n - 1) / n of the turn: the closing step adds no view

    def _forearm_view_plan(self, free: str, centre: NDArray, k: int) -> MotionPlan | None:
        """A motion of the free arm that points its forearm camera at the shirt.

        The target height cycles through ``SimConfig.forearm_heights``: IK over a few candidate
        TCP poses beside the shirt, keeping the one whose camera axis passes closest to the
        target.
        """
        ph = self.p
        cfg = ph.config
        side = 1.0 if free == "left" else -1.0
        target = centre + np.array([0.0, 0.0, cfg.forearm_heights[k % len(cfg.forearm_heights)]])
        best: tuple[float, NDArray[np.float64]] | None = None
        q0 = ph.arms[free].q
        for az in np.deg2rad([100.0, 120.0, 140.0]):
            d = np.array([np.cos(az), side * np.sin(az), 0.0])
            p = target + cfg.forearm_distance * d
            R = frame_from_axes(-d, _UP)
            res = ph.kinematics.solve_ik(
                free, p, R, q_init=q0, rng=ph.rng, roll_symmetric=True, restarts=4
            )
            if not res.success or res.q is None:
                continue
            Tc = ph.kinematics.forearm_camera_pose(free, res.q)
            v = target - Tc[:3, 3]
            ang = float(np.arccos(np.clip(-Tc[:3, 2] @ v / np.linalg.norm(v), -1.0, 1.0)))
            if best is None or ang < best[0]:
                best = (ang, res.q)
        if best is None:
            return None
        try:
            return self.motion.plan_q(free, best[1])
        except Unreachable:
            return None
