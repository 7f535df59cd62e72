"""PR2-like robot kinematics: forward kinematics, inverse kinematics and motion timing.

The paper's robot is a stock PR2 (Bersch et al. 2011, Sec. III-A): two 7-DOF arms with parallel-jaw
grippers on a rotating wrist, a head with cameras, and mono cameras in the forearms. Here it is a
standalone, purely kinematic MuJoCo model (``assets/pr2.xml``, PR2 URDF link lengths, joint ranges
and joint speed limits; see the comments there) with Python on top:

* :meth:`PR2Kinematics.fk` and friends: tool-centre-point (TCP), link and camera poses;
* :meth:`PR2Kinematics.solve_ik`: damped-least-squares IK with ``mj_jacSite``, joint-limit clamping
  and random restarts from an explicit ``rng`` (the paper only says the grasp pose must be
  reachable, Sec. III-B step 6; how that is checked is ours);
* :meth:`PR2Kinematics.plan_motion` / :meth:`PR2Kinematics.plan_to_pose`: IK at key poses, then
  rest-to-rest quintic joint-space interpolation whose duration is the shortest that honours every
  joint's speed limit, so that simulated time is a fair robot time (the paper reports robot times,
  Sec. VII-B: 19 min per fold, 2 min 20 s per scan);
* :meth:`PR2Kinematics.collides`: a coarse arm-versus-body (and arm-versus-arm) check on the
  model's primitive geoms, which IK uses to reject solutions (a clothfold addition).

In the cloth scene (:mod:`clothfold.sim`) the grippers are mocap bodies whose pose is the TCP pose
of this model along a :class:`MotionPlan`; the arm links may be drawn from :meth:`link_poses` and
:meth:`link_visuals`. Why keyframe IK plus joint-space interpolation instead of IK along a
Cartesian line: warm-started IK along a line gets stuck at joint limits (notes/mujoco-flex.md §4).

Frames: world z up, base at the origin facing +x. TCP frame as :mod:`clothfold.interface`
(x approach, y closing, z finger height); cameras look along their -z (MuJoCo / OpenGL).
"""

from __future__ import annotations

import importlib.resources
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import (
    as_array,
    as_rng,
    as_rotation,
    as_vector,
    check_choice,
    check_nonnegative,
    check_positive,
)
from clothfold.errors import InvalidInputError

__all__ = [
    "ARMS",
    "ARM_JOINTS",
    "ARM_LINKS",
    "HEAD_CAMERAS",
    "QUINTIC_PEAK_VELOCITY",
    "IKResult",
    "LinkVisual",
    "MotionPlan",
    "PR2Kinematics",
    "pr2_model_path",
]

ARMS: tuple[str, str] = ("left", "right")
"""The two arms; model names are prefixed ``left/`` and ``right/``."""

ARM_JOINTS: tuple[str, ...] = (
    "shoulder_pan",
    "shoulder_lift",
    "upper_arm_roll",
    "elbow_flex",
    "forearm_roll",
    "wrist_flex",
    "wrist_roll",
)
"""The seven arm joints in chain order (joint ``"<arm>/<name>"`` in the model)."""

ARM_LINKS: tuple[str, ...] = (
    "shoulder_pan_link",
    "shoulder_lift_link",
    "upper_arm_link",
    "elbow_flex_link",
    "forearm_link",
    "wrist_flex_link",
    "wrist_roll_link",
)
"""The link (body ``"<arm>/<name>"``) that each of ``ARM_JOINTS`` moves, in chain order."""

HEAD_CAMERAS: tuple[str, ...] = ("head_rgbd", "head_stereo_left", "head_stereo_right")
"""Cameras on the head tilt link."""

QUINTIC_PEAK_VELOCITY = 1.875
"""Peak of ds/dtau for the quintic rest-to-rest profile s = 10 tau^3 - 15 tau^4 + 6 tau^5."""

_CONTINUOUS = np.array([False, False, False, False, True, False, True])
_TWO_PI = 2.0 * np.pi


def pr2_model_path() -> str:
    """Filesystem path of the packaged ``pr2.xml``."""
    return str(importlib.resources.files("clothfold.sim") / "assets" / "pr2.xml")


# --------------------------------------------------------------------------------------------
# small SE(3) helpers (batched)


def _quat_to_mat(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """(4,) wxyz unit quaternion -> (3, 3)."""
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, dtype=np.float64))
    return out.reshape(3, 3)


def _mat_to_quat(R: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.zeros(4)
    mujoco.mju_mat2Quat(out, np.ascontiguousarray(R, dtype=np.float64).reshape(9))
    return out


def _transform(R: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def _axis_rotations(axis: NDArray[np.float64], angles: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rodrigues: (3,) unit axis, (T,) angles -> (T, 3, 3)."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    s = np.sin(angles)[:, None, None]
    c = np.cos(angles)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def _rotation_error(R_target: NDArray[np.float64], R: NDArray[np.float64]) -> NDArray[np.float64]:
    """(3,) rotation vector of ``R_target @ R.T`` (world frame) [rad]."""
    q = _mat_to_quat(R_target @ R.T)
    v = np.zeros(3)
    mujoco.mju_quat2Vel(v, q, 1.0)
    return v


# --------------------------------------------------------------------------------------------
# result types


@dataclass(frozen=True)
class IKResult:
    """Outcome of :meth:`PR2Kinematics.solve_ik`. Failing to find a solution is a normal result."""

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


@dataclass(frozen=True)
class LinkVisual:
    """One primitive geom of a robot link, for drawing a visual-only copy of the robot."""

    link: str
    """Body name, e.g. ``"left/forearm_link"`` (its pose comes from :meth:`link_poses`)."""
    name: str
    """Geom name in ``pr2.xml``."""
    type: str
    """MuJoCo geom type: ``"box"``, ``"sphere"``, ``"capsule"`` or ``"cylinder"``."""
    size: NDArray[np.float64]
    """(3,) MuJoCo geom ``size`` (half sizes / radius, half length) [m]."""
    pos: NDArray[np.float64]
    """(3,) geom position in the link frame [m]."""
    quat: NDArray[np.float64]
    """(4,) geom orientation in the link frame, wxyz."""
    rgba: NDArray[np.float64]
    """(4,) colour."""

    @property
    def local_pose(self) -> NDArray[np.float64]:
        """(4, 4) geom-to-link transform."""
        return _transform(_quat_to_mat(self.quat), self.pos)


@dataclass(frozen=True, eq=False)
class MotionPlan:
    """A rest-to-rest joint-space motion of one arm through key configurations.

    Each segment between consecutive ``keyframes`` uses the quintic time scaling
    ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` (zero velocity and acceleration at both ends), with
    the shortest duration that keeps every joint within its speed limit (see
    :meth:`PR2Kinematics.plan_motion`).
    """

    arm: str
    """Which arm moves."""
    keyframes: NDArray[np.float64]
    """(K, 7) configurations [rad]: the start, any via configurations, the goal."""
    segment_durations: NDArray[np.float64]
    """(K - 1,) duration of each segment [s]."""
    dt: float
    """Sampling step of :attr:`times` [s]."""
    _kinematics: PR2Kinematics = field(repr=False)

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

    def _segment(self, times: ArrayLike) -> tuple[NDArray[np.float64], ...]:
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
            TCP-to-world transforms.
        """
        t = self.times if times is None else np.atleast_1d(as_array(times, "times", None))
        return self._kinematics.fk_batch(self.arm, np.atleast_2d(self.q(t)))


# --------------------------------------------------------------------------------------------
# the kinematic model


class _Chain:
    """Fixed transforms and joint axes of one arm, read from the compiled model once."""

    def __init__(self, m: mujoco.MjModel, arm: str) -> None:
        self.body_ids = [m.body(f"{arm}/{b}").id for b in ARM_LINKS]
        self.fixed = []  # parent-to-body transform at q = 0
        self.axes = []
        self.anchors = []
        for name, bid in zip(ARM_JOINTS, self.body_ids, strict=True):
            j = m.joint(f"{arm}/{name}")
            if m.jnt_type[j.id] != mujoco.mjtJoint.mjJNT_HINGE or m.jnt_bodyid[j.id] != bid:
                raise RuntimeError(f"pr2.xml: {arm}/{name} is not a hinge of {m.body(bid).name}")
            self.fixed.append(_transform(_quat_to_mat(m.body_quat[bid]), m.body_pos[bid]))
            self.axes.append(np.array(m.jnt_axis[j.id], dtype=np.float64))
            self.anchors.append(np.array(m.jnt_pos[j.id], dtype=np.float64))
        self.root_parent = int(m.body_parentid[self.body_ids[0]])
        site = m.site(f"{arm}/tcp")
        self.tcp_local = _transform(_quat_to_mat(m.site_quat[site.id]), m.site_pos[site.id])
        cam = m.camera(f"{arm}/forearm_cam")
        self.cam_body = int(m.cam_bodyid[cam.id])
        self.cam_local = _transform(_quat_to_mat(m.cam_quat[cam.id]), m.cam_pos[cam.id])

    def link_frames(self, root: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
        """(4, 4) root pose, (T, 7) angles -> (T, 7, 4, 4) link-to-world transforms."""
        n = q.shape[0]
        out = np.empty((n, 7, 4, 4))
        T = np.broadcast_to(root, (n, 4, 4))
        for i in range(7):
            T = T @ self.fixed[i]
            Rj = _axis_rotations(self.axes[i], q[:, i])
            J = np.tile(np.eye(4), (n, 1, 1))
            J[:, :3, :3] = Rj
            J[:, :3, 3] = self.anchors[i] - Rj @ self.anchors[i]
            T = T @ J
            out[:, i] = T
        return out


class PR2Kinematics:
    """Kinematic PR2-like robot (paper Sec. III-A: a PR2 with two 7-DOF arms and a head camera).

    One ``MjModel`` / ``MjData`` pair, built once from ``assets/pr2.xml``. The torso lift and head
    angles are state of this object (``torso_lift``, :meth:`set_head`); arm configurations are
    always passed explicitly, so calls do not interfere with each other.

    Parameters
    ----------
    torso_lift : float, optional
        Torso lift [m] in ``[0, 0.31]``; default 0.2 (``torso/default_lift`` in ``pr2.xml``), which
        puts the shoulders at z = 0.99 m, about 0.25 m above a 0.74 m table.
    speed_scale : float, optional
        Fraction (0, 1] of the URDF joint speed limits that planned motions use; default 1.
    min_duration : float, optional
        Shortest duration of a motion segment that moves at all [s]; default 0.5 (a documented
        clothfold choice: the PR2 arm controllers are not meant for shorter point-to-point moves,
        and it bounds the accelerations of short moves).

    Notes
    -----
    IK rejects configurations in which the arm's primitive geoms intersect the base, torso or
    head (and the other arm when its configuration is passed); motions between key
    configurations are not collision-checked, and nothing here knows about the cloth or table.
    """

    ARMS = ARMS

    def __init__(
        self,
        *,
        torso_lift: float | None = None,
        speed_scale: float = 1.0,
        min_duration: float = 0.5,
    ) -> None:
        self._model = mujoco.MjModel.from_xml_path(pr2_model_path())
        self._data = mujoco.MjData(self._model)
        m = self._model
        self._speed_scale = check_positive(speed_scale, "speed_scale")
        if self._speed_scale > 1.0:
            raise InvalidInputError(f"speed_scale: expected a value in (0, 1], got {speed_scale!r}")
        self._min_duration = check_nonnegative(min_duration, "min_duration")
        self._torso_adr = int(m.jnt_qposadr[m.joint("torso_lift").id])
        self._torso_range = m.jnt_range[m.joint("torso_lift").id].copy()
        self._head_adr = [int(m.jnt_qposadr[m.joint(n).id]) for n in ("head_pan", "head_tilt")]
        self._head_ranges = np.array(
            [m.jnt_range[m.joint(n).id] for n in ("head_pan", "head_tilt")]
        )
        self._qadr: dict[str, NDArray[np.int64]] = {}
        self._dofadr: dict[str, NDArray[np.int64]] = {}
        self._limits: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        self._vel: dict[str, NDArray[np.float64]] = {}
        self._home: dict[str, NDArray[np.float64]] = {}
        self._site: dict[str, int] = {}
        self._chains: dict[str, _Chain] = {}
        for arm in ARMS:
            ids = [m.joint(f"{arm}/{j}").id for j in ARM_JOINTS]
            self._qadr[arm] = np.array([m.jnt_qposadr[i] for i in ids], dtype=np.int64)
            self._dofadr[arm] = np.array([m.jnt_dofadr[i] for i in ids], dtype=np.int64)
            lo = m.jnt_range[ids, 0].copy()
            hi = m.jnt_range[ids, 1].copy()
            if np.any(hi - lo < np.deg2rad(10)):
                raise RuntimeError("pr2.xml: joint ranges look like degrees; need angle='radian'")
            self._limits[arm] = (lo, hi)
            self._vel[arm] = np.array(m.numeric(f"{arm}/velocity_limits").data, dtype=np.float64)
            self._home[arm] = np.array(m.numeric(f"{arm}/home").data, dtype=np.float64)
            self._site[arm] = int(m.site(f"{arm}/tcp").id)
            self._chains[arm] = _Chain(m, arm)
        self._torso_velocity = float(m.numeric("torso/velocity_limit").data[0])
        self._head_velocity = np.array(m.numeric("head/velocity_limits").data, dtype=np.float64)
        self._cam_ids = {name: int(m.camera(name).id) for name in HEAD_CAMERAS}
        for arm in ARMS:
            self._cam_ids[f"{arm}/forearm_cam"] = int(m.camera(f"{arm}/forearm_cam").id)
        # which part each geom belongs to: 0 body (base, torso, head), 1 left arm, 2 right arm
        self._geom_part = np.zeros(m.ngeom, dtype=np.int64)
        for i, arm in enumerate(ARMS, start=1):
            self._geom_part[np.isin(m.geom_bodyid, self._chains[arm].body_ids)] = i
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        pan, tilt = m.numeric("head/default").data
        self._data.qpos[self._head_adr] = (pan, tilt)
        default_lift = float(m.numeric("torso/default_lift").data[0])
        self.torso_lift = default_lift if torso_lift is None else torso_lift
        for arm in ARMS:
            self._data.qpos[self._qadr[arm]] = self._home[arm]
        self._forward()

    # ---------------------------------------------------------------- state and constants

    @property
    def model(self) -> mujoco.MjModel:
        """The compiled kinematic model (treat as read-only)."""
        return self._model

    @property
    def torso_lift(self) -> float:
        """Torso lift [m], in ``[0, 0.31]`` (PR2 URDF)."""
        return float(self._data.qpos[self._torso_adr])

    @torso_lift.setter
    def torso_lift(self, value: float) -> None:
        v = float(as_array(value, "torso_lift", ()))
        lo, hi = self._torso_range
        if not lo <= v <= hi:
            raise InvalidInputError(
                f"torso_lift: expected a value in [{lo}, {hi}] m, got {value!r}"
            )
        self._data.qpos[self._torso_adr] = v
        self._forward()
        torso = self._model.body("torso").id
        self._torso_pose = _transform(
            self._data.xmat[torso].reshape(3, 3).copy(), self._data.xpos[torso].copy()
        )

    @property
    def torso_velocity_limit(self) -> float:
        """Torso lift speed limit [m/s] (PR2 URDF: 0.013)."""
        return self._torso_velocity

    @property
    def head_pan(self) -> float:
        """Current head pan [rad]."""
        return float(self._data.qpos[self._head_adr[0]])

    @property
    def head_tilt(self) -> float:
        """Current head tilt [rad] (positive looks down)."""
        return float(self._data.qpos[self._head_adr[1]])

    def head_limits(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper (pan, tilt) limits [rad], each shape (2,)."""
        return self._head_ranges[:, 0].copy(), self._head_ranges[:, 1].copy()

    def head_velocity_limits(self) -> NDArray[np.float64]:
        """(2,) head pan and tilt speed limits [rad/s] (PR2 URDF: 6, 5)."""
        return self._head_velocity.copy()

    def set_head(self, pan: float, tilt: float) -> None:
        """Set the head pan and tilt [rad] (within :meth:`head_limits`)."""
        self._data.qpos[self._head_adr] = self._check_head(pan, tilt)
        self._forward()

    def home_q(self, arm: str) -> NDArray[np.float64]:
        """(7,) home configuration of ``arm`` [rad] (``<arm>/home`` in ``pr2.xml``)."""
        return self._home[self._arm(arm)].copy()

    def joint_limits(self, arm: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper joint limits of ``arm`` [rad], each shape (7,).

        Continuous joints (forearm roll, wrist roll) report the model's range of +-4 pi; use
        :meth:`wrap` to bring them back after many turns.
        """
        lo, hi = self._limits[self._arm(arm)]
        return lo.copy(), hi.copy()

    def wrap(self, arm: str, q: ArrayLike) -> NDArray[np.float64]:
        """(7,) ``q`` with the continuous joints (forearm roll, wrist roll) wrapped to [-pi, pi).

        The TCP pose is unchanged; use it on the current configuration between motions, e.g.
        after a 360° scan turn, to stay inside the finite model range.
        """
        arm = self._arm(arm)
        v = self._q(arm, q).copy()
        v[_CONTINUOUS] = (v[_CONTINUOUS] + np.pi) % _TWO_PI - np.pi
        return v

    def velocity_limits(self, arm: str) -> NDArray[np.float64]:
        """(7,) joint speed limits of ``arm`` [rad/s], from the PR2 URDF ``velocity`` attributes."""
        return self._vel[self._arm(arm)].copy()

    def camera_fovy(self, camera: str) -> float:
        """Vertical field of view [deg] of a camera: ``HEAD_CAMERAS`` or ``"<arm>/forearm_cam"``."""
        check_choice(camera, "camera", list(self._cam_ids))
        return float(self._model.cam_fovy[self._cam_ids[camera]])

    # ---------------------------------------------------------------- validation helpers

    def _arm(self, arm: str) -> str:
        return check_choice(arm, "arm", ARMS)

    def _q(self, arm: str, q: ArrayLike, name: str = "q", *, check_limits: bool = False):
        v = as_vector(q, name, 7)
        if check_limits:
            lo, hi = self._limits[arm]
            bad = np.flatnonzero((v < lo - 1e-9) | (v > hi + 1e-9))
            if bad.size:
                i = int(bad[0])
                raise InvalidInputError(
                    f"{name}: joint {ARM_JOINTS[i]} = {v[i]:.4f} rad outside its limits "
                    f"[{lo[i]:.4f}, {hi[i]:.4f}]"
                )
        return v

    def _check_head(self, pan: float, tilt: float) -> NDArray[np.float64]:
        v = np.array([float(as_array(pan, "pan", ())), float(as_array(tilt, "tilt", ()))])
        for i, name in enumerate(("pan", "tilt")):
            lo, hi = self._head_ranges[i]
            if not lo <= v[i] <= hi:
                raise InvalidInputError(f"{name}: expected a value in [{lo}, {hi}] rad, got {v[i]}")
        return v

    def _forward(self) -> None:
        mujoco.mj_kinematics(self._model, self._data)
        mujoco.mj_camlight(self._model, self._data)  # camera poses are not set by mj_kinematics

    # ---------------------------------------------------------------- forward kinematics

    def fk(self, arm: str, q: ArrayLike) -> NDArray[np.float64]:
        """TCP pose of ``arm`` at joint angles ``q`` (MuJoCo ``mj_kinematics``).

        Parameters
        ----------
        arm : {"left", "right"}
        q : (7,) array_like of float
            Arm joint angles [rad].

        Returns
        -------
        (4, 4) ndarray of float64
            TCP-to-world transform; rotation columns are the approach, closing and finger-height
            axes (:mod:`clothfold.interface`).
        """
        arm = self._arm(arm)
        q = self._q(arm, q)
        d = self._data
        d.qpos[self._qadr[arm]] = q
        self._forward()
        sid = self._site[arm]
        return _transform(d.site_xmat[sid].reshape(3, 3).copy(), d.site_xpos[sid].copy())

    def fk_batch(self, arm: str, qs: ArrayLike) -> NDArray[np.float64]:
        """TCP poses for many configurations at once (vectorised numpy chain from the model).

        Parameters
        ----------
        arm : {"left", "right"}
        qs : (T, 7) array_like of float
            Joint angles [rad].

        Returns
        -------
        (T, 4, 4) ndarray of float64
            TCP-to-world transforms (equal to :meth:`fk` row by row).
        """
        arm = self._arm(arm)
        qs = as_array(qs, "qs", (None, 7), min_len=1)
        ch = self._chains[arm]
        frames = ch.link_frames(self._torso_pose, qs)
        return frames[:, 6] @ ch.tcp_local

    def link_poses(self, arm: str, q: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """Pose of every link of ``arm`` at ``q``.

        Parameters
        ----------
        arm : {"left", "right"}
        q : (7,) array_like of float
            Arm joint angles [rad].

        Returns
        -------
        dict of str to (4, 4) ndarray of float64
            Link-to-world transform by body name (``"<arm>/shoulder_pan_link"``, ...,
            ``"<arm>/wrist_roll_link"``), in chain order.
        """
        arm = self._arm(arm)
        q = self._q(arm, q)
        frames = self._chains[arm].link_frames(self._torso_pose, q[None])[0]
        return {f"{arm}/{b}": frames[i].copy() for i, b in enumerate(ARM_LINKS)}

    def body_link_poses(self) -> dict[str, NDArray[np.float64]]:
        """Poses of the non-arm links (base, torso, head) at the current torso lift and head angles.

        Returns
        -------
        dict of str to (4, 4) ndarray of float64
            Link-to-world transform by body name (``"base"``, ``"torso"``, ``"head/pan_link"``,
            ``"head/tilt_link"``).
        """
        self._forward()
        d = self._data
        out = {}
        for name in ("base", "torso", "head/pan_link", "head/tilt_link"):
            b = self._model.body(name).id
            out[name] = _transform(d.xmat[b].reshape(3, 3).copy(), d.xpos[b].copy())
        return out

    def link_visuals(self, part: str) -> tuple[LinkVisual, ...]:
        """The primitive geoms of one part of the robot, to draw visual-only copies of it.

        Parameters
        ----------
        part : {"left", "right", "body"}
            An arm (links of :meth:`link_poses`) or ``"body"`` (links of :meth:`body_link_poses`).

        Returns
        -------
        tuple of LinkVisual
            Geoms with their link, type, size, link-frame pose and colour.
        """
        check_choice(part, "part", [*ARMS, "body"])
        m = self._model
        if part == "body":
            links = {m.body(n).id for n in ("base", "torso", "head/pan_link", "head/tilt_link")}
        else:
            links = set(self._chains[part].body_ids)
        out = []
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            if b not in links:
                continue
            out.append(
                LinkVisual(
                    link=m.body(b).name,
                    name=m.geom(g).name,
                    type=mujoco.mjtGeom(m.geom_type[g]).name.removeprefix("mjGEOM_").lower(),
                    size=m.geom_size[g].copy(),
                    pos=m.geom_pos[g].copy(),
                    quat=m.geom_quat[g].copy(),
                    rgba=m.geom_rgba[g].astype(np.float64),
                )
            )
        return tuple(out)

    # ---------------------------------------------------------------- cameras

    def _camera_pose(self, cam_id: int) -> NDArray[np.float64]:
        d = self._data
        return _transform(d.cam_xmat[cam_id].reshape(3, 3).copy(), d.cam_xpos[cam_id].copy())

    def head_camera_pose(
        self, pan: float | None = None, tilt: float | None = None, *, camera: str = "head_rgbd"
    ) -> NDArray[np.float64]:
        """Camera-to-world pose of a head camera (the camera looks along its -z, image up = +y).

        Parameters
        ----------
        pan, tilt : float, optional
            Head angles [rad]; default the current ones (:meth:`set_head`). Not stored.
        camera : str, optional
            One of ``HEAD_CAMERAS``; default ``"head_rgbd"``.

        Returns
        -------
        (4, 4) ndarray of float64
        """
        check_choice(camera, "camera", HEAD_CAMERAS)
        d = self._data
        saved = d.qpos[self._head_adr].copy()
        pan = saved[0] if pan is None else pan
        tilt = saved[1] if tilt is None else tilt
        d.qpos[self._head_adr] = self._check_head(pan, tilt)
        self._forward()
        T = self._camera_pose(self._cam_ids[camera])
        d.qpos[self._head_adr] = saved
        self._forward()
        return T

    def look_at(self, point: ArrayLike, *, camera: str = "head_rgbd") -> tuple[float, float]:
        """Head pan and tilt that put ``point`` on a head camera's optical axis.

        Solved in closed form: pan turns the camera's vertical plane through the point (the
        camera sits in the pan joint's x-z plane, y offset 0 for ``head_rgbd``; for the stereo
        cameras the pan is corrected for their y offset), tilt solves
        ``p_x sin(t) + p_z cos(t) = c_z`` in the tilt joint frame, ``c_z`` being the height of
        the optical axis above the tilt axis.

        Parameters
        ----------
        point : (3,) array_like of float
            Target, world frame [m].
        camera : str, optional
            One of ``HEAD_CAMERAS``.

        Returns
        -------
        pan, tilt : float
            [rad], clipped to the head limits (then the point is only as central as the limits
            allow).
        """
        p = as_vector(point, "point", 3)
        check_choice(camera, "camera", HEAD_CAMERAS)
        m = self._model
        pan_body = m.body("head/pan_link").id
        tilt_body = m.body("head/tilt_link").id
        cam = self._cam_ids[camera]
        # pan axis (vertical, through the pan body origin) in the torso frame
        torso_R = self._torso_pose[:3, :3]
        p_t = torso_R.T @ (p - self._torso_pose[:3, 3])
        pan_origin = m.body_pos[pan_body]
        rel = p_t - pan_origin
        cam_pos = m.cam_pos[cam]  # in the tilt frame
        tilt_off = m.body_pos[tilt_body]  # tilt origin in the pan frame
        horiz = np.hypot(rel[0], rel[1])
        y_off = tilt_off[1] + cam_pos[1]
        if horiz < abs(y_off) + 1e-9:
            raise InvalidInputError("point: too close to the head's pan axis to look at")
        pan = np.arctan2(rel[1], rel[0]) - np.arcsin(y_off / horiz)
        # in the pan frame, the point relative to the tilt axis (x forward, z up)
        c, s = np.cos(pan), np.sin(pan)
        px = c * rel[0] + s * rel[1] - tilt_off[0]
        pz = rel[2] - tilt_off[2]
        # optical axis is the tilt-frame line z = cam_pos[2]; R_y(t): local z = x sin t + z cos t
        r = np.hypot(px, pz)
        cz = cam_pos[2]
        if r <= abs(cz) + 1e-9:
            raise InvalidInputError("point: too close to the head to look at")
        phi = np.arctan2(px, pz)
        cands = [phi + np.arccos(cz / r), phi - np.arccos(cz / r)]
        best = None
        for t in cands:
            t = (t + np.pi) % _TWO_PI - np.pi
            x_local = px * np.cos(t) - pz * np.sin(t)
            if x_local > cam_pos[0] and (best is None or abs(t) < abs(best)):
                best = t
        if best is None:  # pragma: no cover - geometry guarantees one candidate in front
            best = cands[0]
        lo, hi = self._head_ranges[:, 0], self._head_ranges[:, 1]
        return float(np.clip(pan, lo[0], hi[0])), float(np.clip(best, lo[1], hi[1]))

    def forearm_camera_pose(self, arm: str, q: ArrayLike) -> NDArray[np.float64]:
        """Camera-to-world pose of the forearm camera of ``arm`` at ``q`` (looks along its -z).

        The camera sits at the PR2 mount point on the forearm (0.135 m beyond the elbow,
        0.044 m above the forearm axis) and looks along the forearm, i.e. along the approach
        axis when the wrist is straight (a clothfold simplification; see ``pr2.xml``).

        Parameters
        ----------
        arm : {"left", "right"}
        q : (7,) array_like of float
            Arm joint angles [rad].

        Returns
        -------
        (4, 4) ndarray of float64
        """
        arm = self._arm(arm)
        q = self._q(arm, q)
        ch = self._chains[arm]
        frames = ch.link_frames(self._torso_pose, q[None])[0]
        return frames[ARM_LINKS.index("forearm_link")] @ ch.cam_local

    # ---------------------------------------------------------------- inverse kinematics

    def _tcp(self, arm: str, q: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        d = self._data
        d.qpos[self._qadr[arm]] = q
        mujoco.mj_kinematics(self._model, d)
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
        m, d = self._model, self._data
        lo, hi = self._limits[arm]
        dofs = self._dofadr[arm]
        sid = self._site[arm]
        w_rot = self._ROT_WEIGHT
        lam2 = self._DAMPING**2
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
                e_r = _rotation_error(R_target, R)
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
            if score <= 1.0 or stall >= self._STALL:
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
            if step > self._MAX_STEP:
                dq *= self._MAX_STEP / step
            q = np.clip(q + dq, lo, hi)
        return best[0], best[1], best[2], it

    _ROT_WEIGHT = 0.3  # [m/rad] weight of the orientation rows
    _DAMPING = 0.05  # DLS damping lambda [m]
    _MAX_STEP = 0.4  # largest joint step per iteration [rad]
    _STALL = 12  # iterations without 1 % progress before giving up an attempt

    def _unwrap(self, arm: str, q: NDArray[np.float64], ref: NDArray[np.float64]):
        """Shift continuous joints by multiples of 2 pi towards ``ref`` (within the range)."""
        lo, hi = self._limits[arm]
        out = q.copy()
        for i in np.flatnonzero(_CONTINUOUS):
            k = np.round((ref[i] - q[i]) / _TWO_PI)
            cand = q[i] + k * _TWO_PI
            while cand > hi[i]:
                cand -= _TWO_PI
            while cand < lo[i]:
                cand += _TWO_PI
            out[i] = cand
        return out

    def _motion_cost(self, arm: str, q_from: NDArray, q_to: NDArray) -> float:
        """Time-like distance max_i |dq_i| / v_i [s] (the duration :meth:`plan_motion` needs)."""
        return float(np.max(np.abs(q_to - q_from) / self._vel[arm]))

    def _random_q(self, arm: str, rng: np.random.Generator) -> NDArray[np.float64]:
        lo, hi = self._limits[arm]
        lo = np.where(_CONTINUOUS, -np.pi, lo)
        hi = np.where(_CONTINUOUS, np.pi, hi)
        return rng.uniform(lo, hi)

    def _collides(self, arm: str, q: NDArray, other_q: NDArray | None) -> bool:
        m, d = self._model, self._data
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
        arm = self._arm(arm)
        q = self._q(arm, q)
        other = "right" if arm == "left" else "left"
        oq = None if other_q is None else self._q(other, other_q, "other_q")
        return self._collides(arm, q, oq)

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
            Warm start and reference for choosing among solutions; default :meth:`home_q`.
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
        arm = self._arm(arm)
        p = as_vector(position, "position", 3)
        R = None if rotation is None else as_rotation(rotation, "rotation")
        q_ref = self.home_q(arm) if q_init is None else self._q(arm, q_init, "q_init")
        rng = as_rng(rng)
        restarts = int(check_nonnegative(restarts, "restarts"))
        n_solutions = int(check_positive(n_solutions, "n_solutions"))
        tol_pos = check_positive(tol_pos, "tol_pos")
        tol_rot = check_positive(tol_rot, "tol_rot")
        max_iterations = int(check_positive(max_iterations, "max_iterations"))
        other = "right" if arm == "left" else "left"
        oq = None if other_q is None else self._q(other, other_q, "other_q")
        targets: list[tuple[NDArray[np.float64] | None, bool]] = [(R, False)]
        if roll_symmetric and R is not None:
            targets.append((R @ np.diag([1.0, -1.0, -1.0]), True))

        solutions: list[tuple[float, NDArray[np.float64], float, float, bool]] = []
        best_fail = (np.inf, np.inf, np.inf)
        iterations = 0
        attempts = 0
        saved = self._data.qpos[self._qadr[arm]].copy()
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
            self._data.qpos[self._qadr[arm]] = saved
            self._forward()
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

        See :meth:`solve_ik` for the parameters.
        """
        res = self.solve_ik(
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

    # ---------------------------------------------------------------- motion timing

    def segment_duration(self, arm: str, q_from: ArrayLike, q_to: ArrayLike) -> float:
        """Shortest duration [s] of a quintic rest-to-rest move within the joint speed limits.

        ``T = max(min_duration, max_i 1.875 |q_to,i - q_from,i| / (speed_scale v_i))``; 0 when
        nothing moves. 1.875 is the peak of ds/dtau of the quintic profile.
        """
        arm = self._arm(arm)
        a = self._q(arm, q_from, "q_from")
        b = self._q(arm, q_to, "q_to")
        return self._segment_duration(arm, a, b)

    def _segment_duration(self, arm: str, a: NDArray, b: NDArray) -> float:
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
            Start and goal [rad], within :meth:`joint_limits`.
        via : (K, 7) array_like of float, optional
            Intermediate configurations [rad], visited in order (the arm stops at each).
        dt : float, optional
            Sampling step of :attr:`MotionPlan.times` [s]; default the simulator's 2 ms.

        Returns
        -------
        MotionPlan
        """
        arm = self._arm(arm)
        a = self._q(arm, q_from, "q_from", check_limits=True)
        b = self._q(arm, q_to, "q_to", check_limits=True)
        dt = check_positive(dt, "dt")
        frames = [a]
        if via is not None:
            V = as_array(via, "via", (None, 7))
            for i, v in enumerate(V):
                frames.append(self._q(arm, v, f"via[{i}]", check_limits=True))
        frames.append(b)
        K = np.array(frames)
        durations = np.array(
            [self._segment_duration(arm, K[i], K[i + 1]) for i in range(len(K) - 1)]
        )
        return MotionPlan(arm, K, durations, dt, self)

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
            Passed to :meth:`solve_ik`; the flip chosen at the first key pose is kept for the
            others.
        avoid_collisions, other_q, restarts
            Passed to :meth:`solve_ik` (the key configurations are checked, not the motion
            between them).
        dt : float, optional
            Sampling step [s].

        Returns
        -------
        MotionPlan or None
            ``None`` when a key pose is unreachable.
        """
        arm = self._arm(arm)
        q_prev = self._q(arm, q_from, "q_from", check_limits=True)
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
                R = R @ np.diag([1.0, -1.0, -1.0])
            res = self.solve_ik(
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
        start = self._q(arm, q_from, "q_from")
        return self.plan_motion(arm, start, qs[-1], via=via_q, dt=dt)
