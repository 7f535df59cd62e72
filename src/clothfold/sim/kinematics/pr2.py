"""The PR2-like robot's kinematics in one object: :class:`PR2Kinematics`.

A facade over the three parts of :mod:`clothfold.sim.kinematics`: the model and its forward
kinematics and camera poses (:class:`~clothfold.sim.kinematics.model.PR2Model`, which it
extends), the damped-least-squares IK (:class:`~clothfold.sim.kinematics.ik.IKSolver`) and the
trajectory timing (:class:`~clothfold.sim.kinematics.timing.MotionPlanner`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .ik import IKResult, IKSolver
from .model import PR2Model
from .timing import MotionPlan, MotionPlanner, check_timing_options

__all__ = ["PR2Kinematics"]


class PR2Kinematics(PR2Model):
    """Kinematic PR2-like robot (Sec. III-A): forward kinematics, IK and motion timing.

    Everything of :class:`PR2Model` (state, limits, forward kinematics, camera poses), plus
    :meth:`solve_ik`, :meth:`reachable` and :meth:`collides` from :attr:`ik` and
    :meth:`segment_duration`, :meth:`plan_motion` and :meth:`plan_to_pose` from :attr:`planner`.
    In the cloth scene (:mod:`clothfold.sim`) the grippers are mocap bodies whose pose is the TCP
    pose of this model along a :class:`MotionPlan`; the arm links may be drawn from
    :meth:`link_poses` and :meth:`link_visuals`.

    Parameters
    ----------
    torso_lift : float, optional
        Torso lift [m] in ``[0, 0.31]``; default 0.2 (keyframe ``home`` of ``pr2.xml``), which
        puts the shoulders at z = 0.99 m, about 0.25 m above a 0.74 m table.
    speed_scale : float, optional
        Fraction (0, 1] of the URDF joint speed limits that planned motions use; default 1.
    min_duration : float, optional
        Shortest duration of a motion segment that moves at all [s]; default 0.5 (a clothfold
        choice: the PR2 arm controllers are not meant for shorter point-to-point moves, and it
        bounds the accelerations of short moves).

    Notes
    -----
    IK rejects configurations in which the arm's primitive geoms intersect the base, torso or
    head (and the other arm when its configuration is passed); motions between key
    configurations are not collision-checked, and nothing here knows about the cloth or table.
    """

    def __init__(
        self,
        *,
        torso_lift: float | None = None,
        speed_scale: float = 1.0,
        min_duration: float = 0.5,
    ) -> None:
        speed_scale, min_duration = check_timing_options(speed_scale, min_duration)
        super().__init__(torso_lift=torso_lift)
        self._ik = IKSolver(self)
        self._planner = MotionPlanner(
            self, self._ik, speed_scale=speed_scale, min_duration=min_duration
        )

    @property
    def ik(self) -> IKSolver:
        """The inverse kinematics (shares this object's ``MjData``)."""
        return self._ik

    @property
    def planner(self) -> MotionPlanner:
        """The trajectory timing (``speed_scale``, ``min_duration``)."""
        return self._planner

    # ---------------------------------------------------------------- inverse kinematics

    def solve_ik(
        self,
        arm: str,
        position: ArrayLike,
        rotation: ArrayLike | None = None,
        *,
        q_init: ArrayLike | None = None,
        rng: np.random.Generator | int | None = None,
        restarts: int = 20,
        n_solutions: int = 3,
        roll_symmetric: bool = False,
        avoid_collisions: bool = True,
        other_q: ArrayLike | None = None,
        tol_pos: float = 1e-3,
        tol_rot: float = 1e-2,
        max_iterations: int = 100,
    ) -> IKResult:
        """Joint angles that bring the TCP of ``arm`` to a pose: :meth:`IKSolver.solve`."""
        return self._ik.solve(
            arm,
            position,
            rotation,
            q_init=q_init,
            rng=rng,
            restarts=restarts,
            n_solutions=n_solutions,
            roll_symmetric=roll_symmetric,
            avoid_collisions=avoid_collisions,
            other_q=other_q,
            tol_pos=tol_pos,
            tol_rot=tol_rot,
            max_iterations=max_iterations,
        )

    def reachable(
        self,
        arm: str,
        position: ArrayLike,
        rotation: ArrayLike | None = None,
        *,
        q_init: ArrayLike | None = None,
        rng: np.random.Generator | int | None = None,
        roll_symmetric: bool = False,
        avoid_collisions: bool = True,
        other_q: ArrayLike | None = None,
        restarts: int = 20,
    ) -> bool:
        """Whether IK reaches the TCP pose (collision-free): :meth:`IKSolver.reachable`."""
        return self._ik.reachable(
            arm,
            position,
            rotation,
            q_init=q_init,
            rng=rng,
            roll_symmetric=roll_symmetric,
            avoid_collisions=avoid_collisions,
            other_q=other_q,
            restarts=restarts,
        )

    def collides(self, arm: str, q: ArrayLike, *, other_q: ArrayLike | None = None) -> bool:
        """Whether ``arm`` at ``q`` hits the body (or other arm): :meth:`IKSolver.collides`."""
        return self._ik.collides(arm, q, other_q=other_q)

    # ---------------------------------------------------------------- motion timing

    def segment_duration(self, arm: str, q_from: ArrayLike, q_to: ArrayLike) -> float:
        """Shortest quintic rest-to-rest duration [s]: :meth:`MotionPlanner.segment_duration`."""
        return self._planner.segment_duration(arm, q_from, q_to)

    def plan_motion(
        self,
        arm: str,
        q_from: ArrayLike,
        q_to: ArrayLike,
        *,
        via: ArrayLike | None = None,
        dt: float = 0.002,
    ) -> MotionPlan:
        """Joint-space motion through key configurations: :meth:`MotionPlanner.plan_motion`."""
        return self._planner.plan_motion(arm, q_from, q_to, via=via, dt=dt)

    def plan_to_pose(
        self,
        arm: str,
        q_from: ArrayLike,
        position: ArrayLike,
        rotation: ArrayLike | None,
        *,
        via: Sequence[tuple[ArrayLike, ArrayLike | None]] | None = None,
        rng: np.random.Generator | int | None = None,
        roll_symmetric: bool = False,
        avoid_collisions: bool = True,
        other_q: ArrayLike | None = None,
        restarts: int = 20,
        dt: float = 0.002,
    ) -> MotionPlan | None:
        """IK at the key pose(s), then a timed motion: :meth:`MotionPlanner.plan_to_pose`."""
        return self._planner.plan_to_pose(
            arm,
            q_from,
            position,
            rotation,
            via=via,
            rng=rng,
            roll_symmetric=roll_symmetric,
            avoid_collisions=avoid_collisions,
            other_q=other_q,
            restarts=restarts,
            dt=dt,
        )
