"""Motions: planning with the PR2-like kinematics and execution along the arms' paths.

Every motion goes through :mod:`clothfold.sim.kinematics`: IK at the key poses (random restarts from
the episode's generator), then rest-to-rest joint-space interpolation within the joint speed
limits. Each gripper (a mocap body) follows the TCP path of its arm's plan step by step, so
simulated time is robot time. A motion longer than ``SimConfig.max_motion_time`` is refused
(:class:`~clothfold.sim.physics.Unreachable`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold.transforms import rot_z

from .kinematics import QUINTIC_PEAK_VELOCITY, MotionPlan
from .physics import Physics, Unreachable

__all__ = ["Motion"]


class Motion:
    """Plans and runs the arms' motions on a :class:`~clothfold.sim.physics.Physics`.

    Parameters
    ----------
    physics : Physics
        The shared simulation state.
    """

    def __init__(self, physics: Physics) -> None:
        self.p = physics

    def plan(
        self,
        arm: str,
        position: ArrayLike,
        rotation: ArrayLike,
        *,
        via: list[tuple[Any, Any]] | None = None,
        roll_symmetric: bool = False,
    ) -> MotionPlan:
        """Plan ``arm`` from its current joints to the TCP pose ``(position, rotation)``.

        Raises
        ------
        Unreachable
            If IK fails or the motion would take longer than ``SimConfig.max_motion_time``.
        """
        p = self.p
        plan = p.kinematics.plan_to_pose(
            arm,
            p.arms[arm].q,
            position,
            rotation,
            via=via,
            rng=p.rng,
            roll_symmetric=roll_symmetric,
            dt=p.config.timestep,
        )
        if plan is None:
            raise Unreachable("unreachable")
        if plan.duration > p.config.max_motion_time:
            raise Unreachable(
                f"motion time limit: {plan.duration:.1f} s > {p.config.max_motion_time} s"
            )
        return plan

    def plan_q(self, arm: str, q_to: NDArray[np.float64]) -> MotionPlan:
        """Plan ``arm`` from its current joints to ``q_to`` (7,) [rad]."""
        p = self.p
        plan = p.kinematics.plan_motion(arm, p.arms[arm].q, q_to, dt=p.config.timestep)
        if plan.duration > p.config.max_motion_time:
            raise Unreachable(
                f"motion time limit: {plan.duration:.1f} s > {p.config.max_motion_time} s"
            )
        return plan

    def plan_from(self, a: str, first: MotionPlan, p: NDArray, R: NDArray) -> MotionPlan:
        """Plan from the end of ``first`` to ``(p, R)`` (no roll flip: R is already chosen)."""
        arms = self.p.arms
        saved = arms[a].q
        arms[a].q = first.q_goal
        try:
            return self.plan(a, p, R)
        finally:
            arms[a].q = saved

    def execute(
        self,
        plans: dict[str, MotionPlan],
        openings: dict[str, tuple[float, float]] | None = None,
        *,
        min_duration: float = 0.0,
    ) -> float:
        """Run the plans of several arms at once (and finger motions); returns the duration."""
        ph = self.p
        openings = openings or {}
        dt = ph.config.timestep
        dur = max([p.duration for p in plans.values()] + [min_duration, 0.0])
        n = int(np.ceil(dur / dt - 1e-9))
        if n == 0:
            return 0.0
        t = np.minimum((np.arange(n) + 1) * dt, dur)
        tracks = {}
        for a in set(plans) | set(openings):
            if a in plans:
                poses = plans[a].tcp_poses(np.minimum(t, plans[a].duration))
            else:
                poses = np.broadcast_to(ph.gripper_pose(a), (n, 4, 4))
            o0, o1 = openings.get(a, (ph.arms[a].opening, ph.arms[a].opening))
            s = np.clip(t / max(dur, 1e-9), 0.0, 1.0)
            tracks[a] = (poses, o0 + (o1 - o0) * s)
        ph.run(n, tracks)
        for a, p in plans.items():
            ph.arms[a].q = p.q_goal
            ph.update_forearm_camera(a)
        for a, (_, o1) in openings.items():
            ph.arms[a].opening = float(o1)
        return dur

    def execute_path(self, plans: dict[str, MotionPlan], speed: float) -> float:
        """Run the plans as one smooth motion through their key configurations; the duration.

        :meth:`execute` stops at every via pose (each segment is rest-to-rest); here each arm
        moves along the piecewise-linear joint path through its plan's keyframes without
        stopping, one quintic time scaling over the whole path, so that the TCP's peak speed is
        about ``speed`` [m/s] (never faster than the plans themselves: joint speed limits hold).
        Both arms take the same time. For cloth: a garment dragged or laid along a path follows
        a steady motion, not a series of jerks.
        """
        ph = self.p
        dt = ph.config.timestep
        if not plans:
            return 0.0
        paths = {}
        dur = max(p.duration for p in plans.values())
        for a, plan in plans.items():
            K = plan.keyframes
            tcp = plan._kinematics.fk_batch(a, K)[:, :3, 3]
            seg = np.linalg.norm(np.diff(tcp, axis=0), axis=1)
            # a segment with no TCP motion (a pure turn) still takes its joint travel's share
            seg = np.maximum(seg, 1e-3 * np.abs(np.diff(K, axis=0)).max(axis=1))
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            paths[a] = (K, cum)
            dur = max(dur, QUINTIC_PEAK_VELOCITY * float(cum[-1]) / float(speed))
        n = int(np.ceil(dur / dt - 1e-9))
        if n == 0:
            return 0.0
        tau = np.minimum((np.arange(n) + 1) * dt / dur, 1.0)
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        tracks = {}
        for a, (K, cum) in paths.items():
            u = s * cum[-1]
            q = np.stack([np.interp(u, cum, K[:, j]) for j in range(K.shape[1])], axis=1)
            poses = plans[a]._kinematics.fk_batch(a, q)
            o = ph.arms[a].opening
            tracks[a] = (poses, np.full(n, o))
        ph.run(n, tracks)
        for a, plan in plans.items():
            ph.arms[a].q = plan.q_goal
            ph.update_forearm_camera(a)
        return float(dur)

    def move(self, arm: str, position: ArrayLike, rotation: ArrayLike, **kw: Any) -> float:
        """Plan and run one arm's motion to a TCP pose; returns its duration [s]."""
        return self.execute({arm: self.plan(arm, position, rotation, **kw)})

    def fingers(self, arm: str, opening: float, duration: float | None = None) -> float:
        """Open or close the fingers of ``arm`` to ``opening`` [m].

        The motion takes ``duration`` [s] (default ``SimConfig.gripper_time``).
        """
        o0 = self.p.arms[arm].opening
        t = self.p.config.gripper_time if duration is None else duration
        return self.execute({}, {arm: (o0, float(opening))}, min_duration=t)

    def pair_plans(
        self, centre: NDArray, width: float, yaw: float, R: dict[str, NDArray]
    ) -> dict[str, MotionPlan]:
        """Plans of both grippers side by side about ``centre`` (3,) [m].

        The grippers are ``width`` [m] apart along the turned y axis, with rotations ``R[arm]``
        turned by ``yaw`` [rad] about the vertical.
        """
        off = rot_z(yaw) @ np.array([0.0, width / 2, 0.0])
        return {
            "left": self.plan("left", centre + off, rot_z(yaw) @ R["left"]),
            "right": self.plan("right", centre - off, rot_z(yaw) @ R["right"]),
        }
