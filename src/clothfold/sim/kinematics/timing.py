"""Trajectory timing: rest-to-rest quintic joint-space motions within the joint speed limits.

:meth:`MotionPlanner.plan_to_pose` solves IK at key poses, then :meth:`MotionPlanner.plan_motion`
interpolates between the key configurations with the quintic time scaling
``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` whose duration is the shortest that honours every
joint's speed limit, so that simulated time is a fair robot time (the paper reports robot times,
Sec. VII-B: 19 min per fold, 2 min 20 s per scan). Keyframe IK plus joint-space interpolation
is used instead of IK along a Cartesian line because warm-started IK along a line gets stuck at
joint limits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import (
    as_array,
    as_rng,
    as_rotation,
    as_vector,
    check_nonnegative,
    check_positive,
)
from clothfold.errors import InvalidInputError

from .ik import IKSolver
from .model import PR2Model, check_arm, check_q

__all__ = [
    "QUINTIC_PEAK_VELOCITY",
    "MotionPlan",
    "MotionPlanner",
    "check_timing_options",
]

QUINTIC_PEAK_VELOCITY = 1.875
"""Peak of ds/dtau for the quintic rest-to-rest profile s = 10 tau^3 - 15 tau^4 + 6 tau^5."""

_FLIP = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True, eq=False)
class MotionPlan:
    """A rest-to-rest joint-space motion of one arm through key configurations.

    Each segment between consecutive ``keyframes`` uses the quintic time scaling
    ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` (zero velocity and acceleration at both ends), with
    the shortest duration that keeps every joint within its speed limit (see
    :meth:`MotionPlanner.plan_motion`).
    """

    arm: str
    """Which arm moves."""
    keyframes: NDArray[np.float64]
    """(K, 7) configurations [rad]: the start, any via configurations, the goal."""
    segment_durations: NDArray[np.float64]
    """(K - 1,) duration of each segment [s]."""
    dt: float
    """Sampling step of :attr:`times` [s]."""
    _kinematics: PR2Model = field(repr=False)

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(self.segment_durations.sum())

    @property
    def segment_starts(self) -> NDArray[np.float64]:
        """(K - 1,) start time of each segment [s]."""
        return np.concatenate([[0.0], np.cumsum(self.segment_durations)[:-1]])

    @property
    def times(self) -> NDArray[np.float64]:
        """(T,) sample times ``0, dt, 2 dt, ...`` with the last one exactly :attr:`duration` [s]."""
        n = int(np.ceil(self.duration / self.dt - 1e-9))
        t = np.arange(n + 1, dtype=np.float64) * self.dt
        t[-1] = self.duration
        return t

    @property
    def q_start(self) -> NDArray[np.float64]:
        """(7,) start configuration [rad]."""
        return self.keyframes[0].copy()

    @property
    def q_goal(self) -> NDArray[np.float64]:
        """(7,) final configuration [rad]."""
        return self.keyframes[-1].copy()

    def _segment(self, times: ArrayLike) -> tuple[NDArray[Any], ...]:
        t = as_array(times, "times", None)
        scalar = t.ndim == 0
        t = np.atleast_1d(t)
        if t.ndim != 1:
            raise InvalidInputError(f"times: expected a scalar or shape (N,), got {t.shape}")
        t = np.clip(t, 0.0, self.duration)
        starts = self.segment_starts
        k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(starts) - 1)
        T = self.segment_durations[k]
        safe_T = np.where(T > 0, T, 1.0)
        tau = np.where(T > 0, np.clip((t - starts[k]) / safe_T, 0.0, 1.0), 1.0)
        delta = self.keyframes[k + 1] - self.keyframes[k]
        return t, k, tau, safe_T, delta, np.array(scalar)

    def q(self, times: ArrayLike) -> NDArray[np.float64]:
        """Joint angles at ``times``.

        Parameters
        ----------
        times : float or (T,) array_like of float
            Times [s]; clipped to ``[0, duration]``.

        Returns
        -------
        (7,) or (T, 7) ndarray of float64
            Joint angles [rad].
        """
        _, k, tau, _, delta, scalar = self._segment(times)
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        out = self.keyframes[k] + s[:, None] * delta
        return out[0] if scalar else out

    def qd(self, times: ArrayLike) -> NDArray[np.float64]:
        """Joint velocities at ``times`` [rad/s], shape (7,) or (T, 7); zero at every keyframe."""
        _, _, tau, safe_T, delta, scalar = self._segment(times)
        sd = 30.0 * tau**2 * (1.0 - tau) ** 2 / safe_T
        out = sd[:, None] * delta
        return out[0] if scalar else out

    def tcp_poses(self, times: ArrayLike | None = None) -> NDArray[np.float64]:
        """TCP poses along the motion (forward kinematics at :meth:`q`).

        Parameters
        ----------
        times : (T,) array_like of float, optional
            Times [s]; default :attr:`times`.

        Returns
        -------
        (T, 4, 4) ndarray of float64
            ``T_world_tcp`` at each time.
        """
        t = self.times if times is None else np.atleast_1d(as_array(times, "times", None))
        return self._kinematics.fk_batch(self.arm, np.atleast_2d(self.q(t)))


def check_timing_options(speed_scale: float, min_duration: float) -> tuple[float, float]:
    """Validated ``(speed_scale, min_duration)`` of :class:`MotionPlanner`.

    Raises
    ------
    InvalidInputError
        ``speed_scale`` outside (0, 1] or ``min_duration`` negative.
    """
    scale = check_positive(speed_scale, "speed_scale")
    if scale > 1.0:
        raise InvalidInputError(f"speed_scale: expected a value in (0, 1], got {speed_scale!r}")
    return scale, check_nonnegative(min_duration, "min_duration")


class MotionPlanner:
    """Timed joint-space motions of the arms of one :class:`PR2Model`.

    Parameters
    ----------
    robot : PR2Model
        The kinematic model (joint limits, speed limits, forward kinematics of the plans).
    ik : IKSolver
        Inverse kinematics of ``robot``, for :meth:`plan_to_pose`.
    speed_scale : float, optional
        Fraction (0, 1] of the URDF joint speed limits that planned motions use; default 1.
    min_duration : float, optional
        Shortest duration of a motion segment that moves at all [s]; default 0.5 (a clothfold
        choice: the PR2 arm controllers are not meant for shorter point-to-point moves, and it
        bounds the accelerations of short moves).
    """

    def __init__(
        self,
        robot: PR2Model,
        ik: IKSolver,
        *,
        speed_scale: float = 1.0,
        min_duration: float = 0.5,
    ) -> None:
        self._speed_scale, self._min_duration = check_timing_options(speed_scale, min_duration)
        self._robot = robot
        self._ik = ik
        self._limits = {arm: robot.joint_limits(arm) for arm in robot.ARMS}
        self._vel = {arm: robot.velocity_limits(arm) for arm in robot.ARMS}

    @property
    def speed_scale(self) -> float:
        """Fraction of the URDF joint speed limits that planned motions use."""
        return self._speed_scale

    @property
    def min_duration(self) -> float:
        """Shortest duration of a motion segment that moves at all [s]."""
        return self._min_duration

    def segment_duration(self, arm: str, q_from: ArrayLike, q_to: ArrayLike) -> float:
        """Shortest duration [s] of a quintic rest-to-rest move within the joint speed limits.

        ``T = max(min_duration, max_i 1.875 |q_to,i - q_from,i| / (speed_scale v_i))``; 0 when
        nothing moves. 1.875 is the peak of ds/dtau of the quintic profile.
        """
        arm = check_arm(arm)
        a = check_q(q_from, "q_from")
        b = check_q(q_to, "q_to")
        return self._segment_duration(arm, a, b)

    def _segment_duration(self, arm: str, a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
        delta = np.abs(b - a)
        if not np.any(delta > 0):
            return 0.0
        v = self._vel[arm] * self._speed_scale
        return max(self._min_duration, float(np.max(QUINTIC_PEAK_VELOCITY * delta / v)))

    def plan_motion(
        self,
        arm: str,
        q_from: ArrayLike,
        q_to: ArrayLike,
        *,
        via: ArrayLike | None = None,
        dt: float = 0.002,
    ) -> MotionPlan:
        """Joint-space motion from ``q_from`` to ``q_to``, optionally through via configurations.

        Every segment is a rest-to-rest quintic (zero velocity and acceleration at its ends)
        lasting :meth:`segment_duration`, so no joint exceeds ``speed_scale`` times its URDF speed
        limit and the motion starts and ends at rest.

        Parameters
        ----------
        arm : {"left", "right"}
        q_from, q_to : (7,) array_like of float
            Start and goal [rad], within :meth:`PR2Model.joint_limits`.
        via : (K, 7) array_like of float, optional
            Intermediate configurations [rad], visited in order (the arm stops at each).
        dt : float, optional
            Sampling step of :attr:`MotionPlan.times` [s] (the simulator passes its own step).

        Returns
        -------
        MotionPlan
        """
        arm = check_arm(arm)
        limits = self._limits[arm]
        a = check_q(q_from, "q_from", limits)
        b = check_q(q_to, "q_to", limits)
        dt = check_positive(dt, "dt")
        frames = [a]
        if via is not None:
            V = as_array(via, "via", (None, 7))
            for i, v in enumerate(V):
                frames.append(check_q(v, f"via[{i}]", limits))
        frames.append(b)
        K = np.array(frames)
        durations = np.array(
            [self._segment_duration(arm, K[i], K[i + 1]) for i in range(len(K) - 1)]
        )
        return MotionPlan(arm, K, durations, dt, self._robot)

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
        """IK at the key pose(s), then :meth:`plan_motion` through the solutions.

        Each key pose's IK is warm-started at, and picks the solution nearest to, the previous
        key configuration, so consecutive keys stay on the same IK branch (a short joint-space
        segment between close poses gives a nearly straight TCP path).

        Parameters
        ----------
        arm : {"left", "right"}
        q_from : (7,) array_like of float
            Current configuration [rad].
        position : (3,) array_like of float
            Final TCP position, world [m].
        rotation : (3, 3) array_like of float or None
            Final TCP orientation (None: position only).
        via : sequence of (position, rotation) pairs, optional
            Key poses visited before the final one, e.g. a pre-grasp pose 0.1 m back along the
            approach axis: ``[(p - 0.1 * R[:, 0], R)]``.
        rng : numpy.random.Generator or int or None
            For the IK restarts.
        roll_symmetric : bool, optional
            Passed to :meth:`IKSolver.solve`; the flip chosen at the first key pose is kept for
            the others.
        avoid_collisions, other_q, restarts
            Passed to :meth:`IKSolver.solve` (the key configurations are checked, not the motion
            between them).
        dt : float, optional
            Sampling step [s].

        Returns
        -------
        MotionPlan or None
            ``None`` when a key pose is unreachable.
        """
        arm = check_arm(arm)
        q_prev = check_q(q_from, "q_from", self._limits[arm])
        rng = as_rng(rng)
        keys: list[tuple[Any, Any]] = []
        if via is not None:
            for i, pair in enumerate(via):
                if not isinstance(pair, tuple | list) or len(pair) != 2:
                    raise InvalidInputError(
                        f"via[{i}]: expected a (position, rotation) pair, got {type(pair).__name__}"
                    )
                keys.append((pair[0], pair[1]))
        keys.append((position, rotation))
        qs = []
        flip = None
        for i, (p, R) in enumerate(keys):
            name = "position" if i == len(keys) - 1 else f"via[{i}]"
            p = as_vector(p, name, 3)
            R = None if R is None else as_rotation(R, f"{name} rotation")
            if flip is not None and R is not None and flip:
                R = R @ _FLIP
            res = self._ik.solve(
                arm,
                p,
                R,
                q_init=q_prev,
                rng=rng,
                restarts=restarts,
                roll_symmetric=roll_symmetric and flip is None,
                avoid_collisions=avoid_collisions,
                other_q=other_q,
            )
            if not res.success or res.q is None:
                return None
            if flip is None and R is not None:
                flip = res.flipped
            qs.append(res.q)
            q_prev = res.q
        via_q = np.array(qs[:-1]) if len(qs) > 1 else None
        start = check_q(q_from, "q_from")
        return self.plan_motion(arm, start, qs[-1], via=via_q, dt=dt)
