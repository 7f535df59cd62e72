"""The PR2-like kinematic model: joints, limits, home poses, forward kinematics and camera poses.

The paper's robot is a stock PR2 (Sec. III-A): two 7-DOF arms with parallel-jaw grippers on a
rotating wrist, a head with cameras, and mono cameras in the forearms. Here it is a standalone,
purely kinematic MuJoCo model (``assets/pr2.xml``: PR2 URDF link lengths, joint ranges and joint
speed limits, the home poses as the keyframe ``home``) wrapped by :class:`PR2Model`.

Frames: world z up, base at the origin facing +x. TCP frame as :mod:`clothfold.interface`
(x approach, y closing, z finger height); cameras look along their -z (MuJoCo / OpenGL).
"""

from __future__ import annotations

import importlib.resources
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import as_array, as_vector, check_choice
from clothfold.errors import InvalidInputError
from clothfold.transforms import axis_angle_matrices, make_pose

from ._quat import quat_to_mat

__all__ = [
    "ARMS",
    "ARM_JOINTS",
    "ARM_LINKS",
    "BODY_LINKS",
    "CONTINUOUS_JOINTS",
    "HEAD_CAMERAS",
    "HOME_KEYFRAME",
    "LinkVisual",
    "PR2Model",
    "check_arm",
    "check_q",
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

BODY_LINKS: tuple[str, ...] = ("base", "torso", "head/pan_link", "head/tilt_link")
"""The non-arm links (bodies of ``pr2.xml``), in tree order."""

HEAD_CAMERAS: tuple[str, ...] = ("head_rgbd", "head_stereo_left", "head_stereo_right")
"""Cameras on the head tilt link."""

HOME_KEYFRAME = "home"
"""Name of the ``pr2.xml`` keyframe with the default torso lift, head angles and arm poses."""

CONTINUOUS_JOINTS = np.array([False, False, False, False, True, False, True])
"""(7,) mask of the continuous arm joints (forearm roll, wrist roll), ``ARM_JOINTS`` order."""

_TWO_PI = 2.0 * np.pi


def pr2_model_path() -> str:
    """Filesystem path of the packaged ``pr2.xml``."""
    return str(importlib.resources.files("clothfold.sim") / "assets" / "pr2.xml")


def check_arm(arm: str) -> str:
    """``arm`` if it is one of ``ARMS``; :class:`~clothfold.errors.InvalidInputError` otherwise."""
    return str(check_choice(arm, "arm", ARMS))


def check_q(
    q: ArrayLike,
    name: str = "q",
    limits: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> NDArray[np.float64]:
    """(7,) float64 arm configuration ``q`` [rad], validated.

    Parameters
    ----------
    q : (7,) array_like of float
        Arm joint angles [rad]; NaN and infinity are rejected.
    name : str, optional
        Argument name for the error message.
    limits : tuple of two (7,) ndarray, optional
        Lower and upper joint limits [rad]; when given, ``q`` must lie within them (1e-9 rad
        slack) and the error names the first joint outside.

    Raises
    ------
    InvalidInputError
        Wrong shape, non-finite values or a joint outside ``limits``.
    """
    v = as_vector(q, name, 7)
    if limits is not None:
        lo, hi = limits
        bad = np.flatnonzero((v < lo - 1e-9) | (v > hi + 1e-9))
        if bad.size:
            i = int(bad[0])
            raise InvalidInputError(
                f"{name}: joint {ARM_JOINTS[i]} = {v[i]:.4f} rad outside its limits "
                f"[{lo[i]:.4f}, {hi[i]:.4f}]"
            )
    return v


@dataclass(frozen=True)
class LinkVisual:
    """One primitive geom of a robot link, for drawing a visual-only copy of the robot."""

    link: str
    """Body name, e.g. ``"left/forearm_link"`` (its pose comes from :meth:`PR2Model.link_poses`)."""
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
        """(4, 4) geom-to-link transform ``T_link_geom``."""
        return make_pose(quat_to_mat(self.quat), self.pos)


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
            self.fixed.append(make_pose(quat_to_mat(m.body_quat[bid]), m.body_pos[bid]))
            self.axes.append(np.array(m.jnt_axis[j.id], dtype=np.float64))
            self.anchors.append(np.array(m.jnt_pos[j.id], dtype=np.float64))
        site = m.site(f"{arm}/tcp")
        self.tcp_local = make_pose(quat_to_mat(m.site_quat[site.id]), m.site_pos[site.id])
        cam = m.camera(f"{arm}/forearm_cam")
        self.cam_local = make_pose(quat_to_mat(m.cam_quat[cam.id]), m.cam_pos[cam.id])

    def link_frames(self, root: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
        """(4, 4) root pose, (T, 7) angles -> (T, 7, 4, 4) link-to-world transforms."""
        n = q.shape[0]
        out = np.empty((n, 7, 4, 4))
        T = np.broadcast_to(root, (n, 4, 4))
        for i in range(7):
            T = T @ self.fixed[i]
            Rj = axis_angle_matrices(self.axes[i], q[:, i])
            J = np.tile(np.eye(4), (n, 1, 1))
            J[:, :3, :3] = Rj
            J[:, :3, 3] = self.anchors[i] - Rj @ self.anchors[i]
            T = T @ J
            out[:, i] = T
        return out


class PR2Model:
    """Kinematic PR2-like robot (Sec. III-A: a PR2 with two 7-DOF arms and a head camera).

    One ``MjModel`` / ``MjData`` pair, built once from ``assets/pr2.xml``. The torso lift and head
    angles are state of this object (``torso_lift``, :meth:`set_head`); arm configurations are
    always passed explicitly, so calls do not interfere with each other. The defaults (torso
    lift, head angles, arm home poses) are the model's keyframe ``home`` (:data:`HOME_KEYFRAME`).

    Parameters
    ----------
    torso_lift : float, optional
        Torso lift [m] in ``[0, 0.31]``; default 0.2 (keyframe ``home``), which puts the
        shoulders at z = 0.99 m, about 0.25 m above a 0.74 m table.
    """

    ARMS = ARMS

    def __init__(self, *, torso_lift: float | None = None) -> None:
        self._model = mujoco.MjModel.from_xml_path(pr2_model_path())
        self._data = mujoco.MjData(self._model)
        m = self._model
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, HOME_KEYFRAME)
        if key < 0:
            raise RuntimeError(f"pr2.xml: no keyframe named {HOME_KEYFRAME!r}")
        home = m.key_qpos[key]
        self._torso_adr = int(m.jnt_qposadr[m.joint("torso_lift").id])
        self._torso_range = m.jnt_range[m.joint("torso_lift").id].copy()
        self._head_adr = [int(m.jnt_qposadr[m.joint(n).id]) for n in ("head_pan", "head_tilt")]
        self._head_ranges = np.array(
            [m.jnt_range[m.joint(n).id] for n in ("head_pan", "head_tilt")]
        )
        self._qadr: dict[str, NDArray[np.int64]] = {}
        self._limits: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        self._vel: dict[str, NDArray[np.float64]] = {}
        self._home: dict[str, NDArray[np.float64]] = {}
        self._site: dict[str, int] = {}
        self._chains: dict[str, _Chain] = {}
        for arm in ARMS:
            ids = [m.joint(f"{arm}/{j}").id for j in ARM_JOINTS]
            self._qadr[arm] = np.array([m.jnt_qposadr[i] for i in ids], dtype=np.int64)
            lo = m.jnt_range[ids, 0].copy()
            hi = m.jnt_range[ids, 1].copy()
            if np.any(hi - lo < np.deg2rad(10)):
                raise RuntimeError("pr2.xml: joint ranges look like degrees; need angle='radian'")
            self._limits[arm] = (lo, hi)
            self._vel[arm] = np.array(m.numeric(f"{arm}/velocity_limits").data, dtype=np.float64)
            self._home[arm] = np.array(home[self._qadr[arm]], dtype=np.float64)
            self._site[arm] = int(m.site(f"{arm}/tcp").id)
            self._chains[arm] = _Chain(m, arm)
        self._torso_velocity = float(m.numeric("torso/velocity_limit").data[0])
        self._head_velocity = np.array(m.numeric("head/velocity_limits").data, dtype=np.float64)
        self._cam_ids = {name: int(m.camera(name).id) for name in HEAD_CAMERAS}
        for arm in ARMS:
            self._cam_ids[f"{arm}/forearm_cam"] = int(m.camera(f"{arm}/forearm_cam").id)
        pan, tilt = home[self._head_adr]
        self._data.qpos[self._head_adr] = (pan, tilt)
        default_lift = float(home[self._torso_adr])
        self.torso_lift = default_lift if torso_lift is None else torso_lift
        for arm in ARMS:
            self._data.qpos[self._qadr[arm]] = self._home[arm]
        self.forward()

    # ---------------------------------------------------------------- state and constants

    @property
    def model(self) -> mujoco.MjModel:
        """The compiled kinematic model (treat as read-only)."""
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        """The model's ``MjData``: torso lift and head angles are this object's state.

        The arm entries of ``qpos`` are scratch space of the methods that take an arm
        configuration (forward kinematics, :mod:`~clothfold.sim.kinematics.ik`); write the torso
        and head through ``torso_lift`` and :meth:`set_head`, and call :meth:`forward` after
        writing ``qpos`` directly.
        """
        return self._data

    def forward(self) -> None:
        """Recompute every body, site and camera pose of :attr:`data` from its ``qpos``."""
        mujoco.mj_kinematics(self._model, self._data)
        mujoco.mj_camlight(self._model, self._data)  # camera poses are not set by mj_kinematics

    def qpos_indices(self, arm: str) -> NDArray[np.int64]:
        """(7,) indices of the joints of ``arm`` in ``data.qpos``, in ``ARM_JOINTS`` order."""
        return self._qadr[check_arm(arm)].copy()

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
        self.forward()
        torso = self._model.body("torso").id
        self._torso_pose = make_pose(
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
        self.forward()

    def home_q(self, arm: str) -> NDArray[np.float64]:
        """(7,) home configuration of ``arm`` [rad] (keyframe ``home`` of ``pr2.xml``)."""
        return self._home[check_arm(arm)].copy()

    def joint_limits(self, arm: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper joint limits of ``arm`` [rad], each shape (7,).

        Continuous joints (forearm roll, wrist roll) report the model's range of +-4 pi; use
        :meth:`wrap` to bring them back after many turns.
        """
        lo, hi = self._limits[check_arm(arm)]
        return lo.copy(), hi.copy()

    def wrap(self, arm: str, q: ArrayLike) -> NDArray[np.float64]:
        """(7,) ``q`` with the continuous joints (forearm roll, wrist roll) wrapped to [-pi, pi).

        The TCP pose is unchanged; use it on the current configuration between motions, e.g.
        after a 360° scan turn, to stay inside the finite model range.
        """
        check_arm(arm)
        v = check_q(q).copy()
        v[CONTINUOUS_JOINTS] = (v[CONTINUOUS_JOINTS] + np.pi) % _TWO_PI - np.pi
        return v

    def velocity_limits(self, arm: str) -> NDArray[np.float64]:
        """(7,) joint speed limits of ``arm`` [rad/s], from the PR2 URDF ``velocity`` attributes."""
        return self._vel[check_arm(arm)].copy()

    def camera_fovy(self, camera: str) -> float:
        """Vertical field of view [deg] of a camera: ``HEAD_CAMERAS`` or ``"<arm>/forearm_cam"``."""
        check_choice(camera, "camera", list(self._cam_ids))
        return float(self._model.cam_fovy[self._cam_ids[camera]])

    def _check_head(self, pan: float, tilt: float) -> NDArray[np.float64]:
        v = np.array([float(as_array(pan, "pan", ())), float(as_array(tilt, "tilt", ()))])
        for i, name in enumerate(("pan", "tilt")):
            lo, hi = self._head_ranges[i]
            if not lo <= v[i] <= hi:
                raise InvalidInputError(f"{name}: expected a value in [{lo}, {hi}] rad, got {v[i]}")
        return v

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
            ``T_world_tcp``; rotation columns are the approach, closing and finger-height axes
            (:mod:`clothfold.interface`).
        """
        arm = check_arm(arm)
        v = check_q(q)
        d = self._data
        d.qpos[self._qadr[arm]] = v
        self.forward()
        sid = self._site[arm]
        return make_pose(d.site_xmat[sid].reshape(3, 3).copy(), d.site_xpos[sid].copy())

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
            ``T_world_tcp`` per row (equal to :meth:`fk` row by row).
        """
        arm = check_arm(arm)
        Q = as_array(qs, "qs", (None, 7), min_len=1)
        ch = self._chains[arm]
        frames = ch.link_frames(self._torso_pose, Q)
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
        arm = check_arm(arm)
        v = check_q(q)
        frames = self._chains[arm].link_frames(self._torso_pose, v[None])[0]
        return {f"{arm}/{b}": frames[i].copy() for i, b in enumerate(ARM_LINKS)}

    def body_link_poses(self) -> dict[str, NDArray[np.float64]]:
        """Poses of the non-arm links (base, torso, head) at the current torso lift and head angles.

        Returns
        -------
        dict of str to (4, 4) ndarray of float64
            Link-to-world transform by body name (``BODY_LINKS``: ``"base"``, ``"torso"``,
            ``"head/pan_link"``, ``"head/tilt_link"``).
        """
        self.forward()
        d = self._data
        out = {}
        for name in BODY_LINKS:
            b = self._model.body(name).id
            out[name] = make_pose(d.xmat[b].reshape(3, 3).copy(), d.xpos[b].copy())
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
            links = {m.body(n).id for n in BODY_LINKS}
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

    def head_camera_pose(
        self, pan: float | None = None, tilt: float | None = None, *, camera: str = "head_rgbd"
    ) -> NDArray[np.float64]:
        """``T_world_camera`` of a head camera (the camera looks along its -z, image up = +y).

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
        self.forward()
        cam_id = self._cam_ids[camera]
        T = make_pose(d.cam_xmat[cam_id].reshape(3, 3).copy(), d.cam_xpos[cam_id].copy())
        d.qpos[self._head_adr] = saved
        self.forward()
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

        Raises
        ------
        InvalidInputError
            ``point`` malformed, or so close to the head that no head pose looks at it.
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
        """``T_world_camera`` of the forearm camera of ``arm`` at ``q`` (looks along its -z).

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
        arm = check_arm(arm)
        v = check_q(q)
        ch = self._chains[arm]
        frames = ch.link_frames(self._torso_pose, v[None])[0]
        return frames[ARM_LINKS.index("forearm_link")] @ ch.cam_local
