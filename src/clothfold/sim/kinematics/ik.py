"""Inverse kinematics of the PR2-like arms: damped least squares with random restarts.

The paper only says that the grasp pose must be reachable (Sec. III-B step 6); how that is
checked is clothfold's: :meth:`IKSolver.solve` runs damped-least-squares (DLS) descents on the
stacked position and weighted orientation error, with the site Jacobian from ``mj_jacSite`` and
joint-limit clamping, from a warm start and then from random configurations drawn from an
explicit ``rng``; solutions in which the arm's primitive geoms hit the robot's body (or the other
arm) are rejected (:meth:`IKSolver.collides`, a clothfold addition).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import (
    as_rng,
    as_rotation,
    as_vector,
    check_nonnegative,
    check_positive,
)

from ._quat import rotation_error
from .model import ARM_JOINTS, ARM_LINKS, ARMS, CONTINUOUS_JOINTS, PR2Model, check_arm, check_q

__all__ = [
    "DAMPING",
    "MAX_STEP",
    "ROT_WEIGHT",
    "STALL_ITERATIONS",
    "IKResult",
    "IKSolver",
]

ROT_WEIGHT = 0.3
"""Weight [m/rad] of the orientation rows of the DLS system."""
DAMPING = 0.05
"""DLS damping ``lambda`` [m]."""
MAX_STEP = 0.4
"""Largest joint step of one DLS iteration [rad]."""
STALL_ITERATIONS = 12
"""Iterations without 1 % progress after which an attempt gives up."""

_TWO_PI = 2.0 * np.pi
_FLIP = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class IKResult:
    """Outcome of :meth:`IKSolver.solve`. Failing to find a solution is a normal result."""

    q: NDArray[np.float64] | None
    """(7,) arm joint angles [rad] (continuous joints unwrapped towards ``q_init``), or ``None``."""
    success: bool
    """Whether ``q`` reaches the target within ``tol_pos`` and ``tol_rot``."""
    error: float
    """Position error of the best attempt [m]."""
    rotation_error: float
    """Rotation error of the best attempt [rad]; 0 in position-only mode."""
    iterations: int
    """Total DLS iterations over all attempts."""
    attempts: int = 0
    """Number of starting configurations tried (the warm start plus random restarts)."""
    flipped: bool = False
    """True if the solution reaches ``rotation @ diag(1, -1, -1)`` (``roll_symmetric=True``)."""


class IKSolver:
    """DLS inverse kinematics and the coarse collision check of one :class:`PR2Model`.

    The solver works on the robot's own ``MjData`` (:attr:`PR2Model.data`), so it sees the
    current torso lift and head angles; it restores the arm entries of ``qpos`` it writes.

    Parameters
    ----------
    robot : PR2Model
        The kinematic model.
    """

    def __init__(self, robot: PR2Model) -> None:
        self._robot = robot
        m = robot.model
        self._qadr: dict[str, NDArray[np.int64]] = {}
        self._dofadr: dict[str, NDArray[np.int64]] = {}
        self._limits: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        self._vel: dict[str, NDArray[np.float64]] = {}
        self._site: dict[str, int] = {}
        # which part each geom belongs to: 0 body (base, torso, head), 1 left arm, 2 right arm
        self._geom_part = np.zeros(m.ngeom, dtype=np.int64)
        for i, arm in enumerate(ARMS, start=1):
            ids = [m.joint(f"{arm}/{j}").id for j in ARM_JOINTS]
            self._qadr[arm] = robot.qpos_indices(arm)
            self._dofadr[arm] = np.array([m.jnt_dofadr[j] for j in ids], dtype=np.int64)
            self._limits[arm] = robot.joint_limits(arm)
            self._vel[arm] = robot.velocity_limits(arm)
            self._site[arm] = int(m.site(f"{arm}/tcp").id)
            body_ids = [m.body(f"{arm}/{b}").id for b in ARM_LINKS]
            self._geom_part[np.isin(m.geom_bodyid, body_ids)] = i
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))

    # ---------------------------------------------------------------- public API

    def solve(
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
        """Joint angles that bring the TCP of ``arm`` to a pose (damped least squares).

        Each attempt runs DLS on the stacked position and (weighted) orientation error with the
        site Jacobian from ``mj_jacSite``, clamping to the joint limits after every step. The
        first attempt starts at ``q_init``; if it fails, random configurations drawn uniformly
        within the limits from ``rng`` are tried until ``n_solutions`` successes or ``restarts``
        restarts. Continuous joints are unwrapped towards ``q_init`` and the success that needs the
        shortest motion from ``q_init`` (``max_i |dq_i| / v_i``) is returned.

        Parameters
        ----------
        arm : {"left", "right"}
        position : (3,) array_like of float
            TCP target, world frame [m].
        rotation : (3, 3) array_like of float, optional
            TCP target orientation (columns: approach, closing, finger height). ``None``:
            position only.
        q_init : (7,) array_like of float, optional
            Warm start and reference for choosing among solutions; default
            :meth:`PR2Model.home_q`.
        rng : numpy.random.Generator or int or None
            Source of the random restarts; the same seed gives the same solution.
        restarts : int, optional
            Most random restarts per target orientation.
        n_solutions : int, optional
            Stop restarting after this many successes (only when the warm start fails).
        roll_symmetric : bool, optional
            Also accept ``rotation @ diag(1, -1, -1)`` (the gripper turned 180° about its approach
            axis; a parallel-jaw grasp is symmetric under it) and keep the better solution.
        avoid_collisions : bool, optional
            Reject solutions where :meth:`collides` (arm against base, torso, head, and against
            the other arm at ``other_q`` if given); default True.
        other_q : (7,) array_like of float, optional
            Configuration of the other arm for the collision check.
        tol_pos : float, optional
            Position tolerance [m].
        tol_rot : float, optional
            Orientation tolerance [rad] (1e-2 rad = 0.57°).
        max_iterations : int, optional
            DLS iterations per attempt.

        Returns
        -------
        IKResult
            ``success=False`` (and ``q=None``) when no attempt reached the tolerances, e.g. for an
            unreachable target; this is never an exception.
        """
        arm = check_arm(arm)
        p = as_vector(position, "position", 3)
        R = None if rotation is None else as_rotation(rotation, "rotation")
        q_ref = self._robot.home_q(arm) if q_init is None else check_q(q_init, "q_init")
        rng = as_rng(rng)
        restarts = int(check_nonnegative(restarts, "restarts"))
        n_solutions = int(check_positive(n_solutions, "n_solutions"))
        tol_pos = check_positive(tol_pos, "tol_pos")
        tol_rot = check_positive(tol_rot, "tol_rot")
        max_iterations = int(check_positive(max_iterations, "max_iterations"))
        oq = None if other_q is None else check_q(other_q, "other_q")
        targets: list[tuple[NDArray[np.float64] | None, bool]] = [(R, False)]
        if roll_symmetric and R is not None:
            targets.append((R @ _FLIP, True))

        solutions: list[tuple[float, NDArray[np.float64], float, float, bool]] = []
        best_fail = (np.inf, np.inf, np.inf)
        iterations = 0
        attempts = 0
        data = self._robot.data
        saved = data.qpos[self._qadr[arm]].copy()
        try:
            for R_t, flipped in targets:
                found = 0
                for a in range(restarts + 1):
                    start = q_ref if a == 0 else self._random_q(arm, rng)
                    q, ep, er, it = self._dls(arm, p, R_t, start, tol_pos, tol_rot, max_iterations)
                    iterations += it
                    attempts += 1
                    reached = ep <= tol_pos and er <= tol_rot
                    if reached and avoid_collisions and self._collides(arm, q, oq):
                        reached = False
                    if reached:
                        q = self._unwrap(arm, q, q_ref)
                        cost = self._motion_cost(arm, q_ref, q)
                        solutions.append((cost, q, ep, er, flipped))
                        found += 1
                        if a == 0 or found >= n_solutions:
                            break
                    else:
                        score = max(ep / tol_pos, er / tol_rot, 1.0)
                        if score < best_fail[0]:
                            best_fail = (score, ep, er)
        finally:
            data.qpos[self._qadr[arm]] = saved
            self._robot.forward()
        if not solutions:
            return IKResult(
                None, False, float(best_fail[1]), float(best_fail[2]), iterations, attempts
            )
        cost, q, ep, er, flipped = min(solutions, key=lambda s: s[0])
        return IKResult(q, True, float(ep), float(er), iterations, attempts, flipped)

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
        """Whether IK finds a (collision-free) configuration of ``arm`` for the TCP pose.

        :meth:`solve` with ``n_solutions=1``; see there for the parameters.
        """
        res = self.solve(
            arm,
            position,
            rotation,
            q_init=q_init,
            rng=rng,
            roll_symmetric=roll_symmetric,
            avoid_collisions=avoid_collisions,
            other_q=other_q,
            restarts=restarts,
            n_solutions=1,
        )
        return res.success

    def collides(self, arm: str, q: ArrayLike, *, other_q: ArrayLike | None = None) -> bool:
        """Whether ``arm`` at ``q`` intersects the base, torso or head (or the other arm).

        Uses the primitive geoms of ``pr2.xml`` as a coarse collision model (MuJoCo
        ``mj_collision``); the pairs that overlap by construction at the joints are excluded
        there. A clothfold addition: the paper's planner is not described at this level.

        Parameters
        ----------
        arm : {"left", "right"}
        q : (7,) array_like of float
            Joint angles of ``arm`` [rad].
        other_q : (7,) array_like of float, optional
            Joint angles of the other arm; when given, arm-arm contacts count too.

        Returns
        -------
        bool
        """
        arm = check_arm(arm)
        v = check_q(q)
        oq = None if other_q is None else check_q(other_q, "other_q")
        return self._collides(arm, v, oq)

    # ---------------------------------------------------------------- internals

    def _tcp(
        self, arm: str, q: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        m, d = self._robot.model, self._robot.data
        d.qpos[self._qadr[arm]] = q
        mujoco.mj_kinematics(m, d)
        sid = self._site[arm]
        return d.site_xpos[sid], d.site_xmat[sid].reshape(3, 3)

    def _dls(
        self,
        arm: str,
        p_target: NDArray[np.float64],
        R_target: NDArray[np.float64] | None,
        q0: NDArray[np.float64],
        tol_pos: float,
        tol_rot: float,
        max_iterations: int,
    ) -> tuple[NDArray[np.float64], float, float, int]:
        """One damped-least-squares descent from ``q0``; returns (q, pos err, rot err, iters)."""
        m, d = self._robot.model, self._robot.data
        lo, hi = self._limits[arm]
        dofs = self._dofadr[arm]
        sid = self._site[arm]
        w_rot = ROT_WEIGHT
        lam2 = DAMPING**2
        q = np.clip(q0, lo, hi)
        best = (q.copy(), np.inf, np.inf)
        best_score = np.inf
        stall = 0
        it = 0
        for it in range(1, max_iterations + 1):  # noqa: B007 - it is returned
            p, R = self._tcp(arm, q)
            e_p = p_target - p
            ep = float(np.linalg.norm(e_p))
            if R_target is not None:
                e_r = rotation_error(R_target, R)
                er = float(np.linalg.norm(e_r))
            else:
                er = 0.0
            score = max(ep / tol_pos, er / tol_rot)
            if score < best_score:
                if score < 0.99 * best_score:
                    stall = 0
                best_score = score
                best = (q.copy(), ep, er)
            else:
                stall += 1
            if score <= 1.0 or stall >= STALL_ITERATIONS:
                break
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, self._jacp, self._jacr, sid)
            if R_target is not None:
                J = np.vstack([self._jacp[:, dofs], w_rot * self._jacr[:, dofs]])
                e = np.concatenate([e_p, w_rot * e_r])
            else:
                J = self._jacp[:, dofs]
                e = e_p
            dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(J.shape[0]), e)
            step = np.max(np.abs(dq))
            if step > MAX_STEP:
                dq *= MAX_STEP / step
            q = np.clip(q + dq, lo, hi)
        return best[0], best[1], best[2], it

    def _unwrap(
        self, arm: str, q: NDArray[np.float64], ref: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Shift continuous joints by multiples of 2 pi towards ``ref`` (within the range)."""
        lo, hi = self._limits[arm]
        out = q.copy()
        for i in np.flatnonzero(CONTINUOUS_JOINTS):
            k = np.round((ref[i] - q[i]) / _TWO_PI)
            cand = q[i] + k * _TWO_PI
            while cand > hi[i]:
                cand -= _TWO_PI
            while cand < lo[i]:
                cand += _TWO_PI
            out[i] = cand
        return out

    def _motion_cost(
        self, arm: str, q_from: NDArray[np.float64], q_to: NDArray[np.float64]
    ) -> float:
        """Time-like distance ``max_i |dq_i| / v_i`` [s] (the duration a motion needs)."""
        return float(np.max(np.abs(q_to - q_from) / self._vel[arm]))

    def _random_q(self, arm: str, rng: np.random.Generator) -> NDArray[np.float64]:
        lo, hi = self._limits[arm]
        lo = np.where(CONTINUOUS_JOINTS, -np.pi, lo)
        hi = np.where(CONTINUOUS_JOINTS, np.pi, hi)
        return rng.uniform(lo, hi)

    def _collides(
        self, arm: str, q: NDArray[np.float64], other_q: NDArray[np.float64] | None
    ) -> bool:
        m, d = self._robot.model, self._robot.data
        other = "right" if arm == "left" else "left"
        saved = d.qpos[self._qadr[other]].copy()
        d.qpos[self._qadr[arm]] = q
        if other_q is not None:
            d.qpos[self._qadr[other]] = other_q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        d.qpos[self._qadr[other]] = saved
        if d.ncon == 0:
            return False
        pairs = self._geom_part[np.array(d.contact.geom[: d.ncon])]
        me = ARMS.index(arm) + 1
        mine = (pairs == me).any(axis=1)
        against = (pairs == 0).any(axis=1)
        if other_q is not None:
            against |= (pairs == 3 - me).any(axis=1)
        return bool(np.any(mine & against))
