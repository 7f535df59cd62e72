"""``SimRobot``: the folding procedure's robot (paper Fig. 1, Sec. III-B) in MuJoCo.

:class:`SimRobot` implements :class:`clothfold.interface.Robot` on the scene of
:mod:`clothfold.sim.scene`, plus :meth:`SimRobot.reset` (a random crumpled shirt on the table,
all randomness from the seed) and :meth:`SimRobot.truth` (the simulator's ground truth, for
evaluation only).

Motion. Every motion goes through the PR2-like kinematics of :mod:`clothfold.sim.robot`: IK at
the key poses (random restarts from the episode's generator), then rest-to-rest joint-space
interpolation within the joint speed limits; each gripper (a mocap body) follows the TCP path of
its arm's plan step by step, so simulated time is robot time. A motion longer than
``SimConfig.max_motion_time`` is refused; every settling loop has a time limit.

Robustness. A NaN, a MuJoCo bad-acceleration warning or a cloth vertex faster than
``SimConfig.max_speed`` stops the robot: :attr:`SimRobot.fault` gives the reason, the failing call
returns its failure value (``None``, ``[]``, a failed :class:`~clothfold.interface.GraspOutcome`,
``False``) and every later call does nothing until :meth:`SimRobot.reset`. No exception from the
simulator reaches the caller.

Deviations from the paper (documented choices): the arms are kinematic (no arm links in the
physics), grasps are kinematic ``connect`` patches (:mod:`clothfold.sim.grasp`), the held shirt is
turned with the gripper pointing up (the PR2-like arm reaches 1.4 m only that way), and the
stereo pair is a depth buffer with optional noise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import as_array, as_rotation, as_vector, check_positive
from clothfold.errors import InvalidInputError
from clothfold.grasping.gripper import GripperModel, count_points_in_boxes
from clothfold.interface import ARMS, Arm, GraspOutcome, PoseLike, View, other_arm

from .cameras import CameraRig, DepthNoise, Frame, project_points
from .grasp import ClosingRegionContents, GraspSlots, cloth_in_closing_region, sensed_opening
from .kinematics import MotionPlan, PR2Kinematics
from .scene import Scene, SimConfig, build_scene

__all__ = ["SimRobot"]

_UP = np.array([0.0, 0.0, 1.0])


class _Fault(Exception):
    """Internal: the simulation became invalid (caught at every public method)."""


class _Unreachable(Exception):
    """Internal: a motion could not be planned (IK failed or too long)."""


def _pose(R: NDArray[np.float64], p: ArrayLike) -> NDArray[np.float64]:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def _rot_z(angle: float) -> NDArray[np.float64]:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _frame(approach: ArrayLike, closing: ArrayLike) -> NDArray[np.float64]:
    """Rotation with columns approach, closing (orthogonalised), approach × closing."""
    a = np.asarray(approach, float)
    a = a / np.linalg.norm(a)
    c = np.asarray(closing, float)
    c = c - a * (a @ c)
    c = c / np.linalg.norm(c)
    return np.stack([a, c, np.cross(a, c)], axis=1)


def _quat(R: NDArray[np.float64]) -> NDArray[np.float64]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).reshape(-1))
    return q


@dataclass
class _ArmState:
    q: NDArray[np.float64]
    opening: float
    closed: bool = False
    sensed: float = 0.0
    contents: ClosingRegionContents | None = None


class SimRobot:
    """The simulated PR2-like robot with a flex T-shirt (implements ``clothfold.interface.Robot``).

    Parameters
    ----------
    config : SimConfig, optional
        Scene variant (mesh, stiffness, cameras, self-collision); default ``SimConfig()``.
    seed : int, optional
        If given, :meth:`reset` is called with it. Otherwise the shirt stays at its flat rest
        shape (the mesh coordinates, standing at the origin) until :meth:`reset` is called.
    kinematics : PR2Kinematics, optional
        The robot kinematics (default ``PR2Kinematics()``).

    Notes
    -----
    Public API: :attr:`fault`, :attr:`time`, :meth:`reset`, :meth:`truth`,
    :meth:`pick_up_highest_point`, :meth:`holding`, :meth:`scan`, :meth:`rotate_held`,
    :meth:`reachable`, :meth:`grasp`, :meth:`release`, :meth:`present_for_verification`,
    :meth:`fold`, :meth:`gripper_pose`, :meth:`marker_positions`, :meth:`render_view`,
    :meth:`step` and the attributes
    ``config``, ``scene``, ``model``, ``data``, ``kinematics``.
    """

    def __init__(
        self,
        config: SimConfig | None = None,
        *,
        seed: int | None = None,
        kinematics: PR2Kinematics | None = None,
    ) -> None:
        cfg = SimConfig() if config is None else config
        if not isinstance(cfg, SimConfig):
            raise InvalidInputError(f"config: expected a SimConfig, got {type(cfg).__name__}")
        self.config = cfg
        self.scene: Scene = build_scene(cfg)
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self.kinematics = PR2Kinematics() if kinematics is None else kinematics
        ids = self.scene.ids
        self._ids = ids
        self._faces = np.asarray(self.scene.mesh.faces, dtype=np.int64)
        self._nv = len(self.scene.rest_vertices)
        self._rig = CameraRig(self.model, cfg.image_width, cfg.image_height, ids.flex)
        self._slots = {
            a: GraspSlots(self.model, ids.gripper_body[a], ids.slots[a], ids.vert_body)
            for a in ARMS
        }
        self._pad_contype = {
            a: (
                self.model.geom_contype[list(ids.finger_geoms[a])].copy(),
                self.model.geom_conaffinity[list(ids.finger_geoms[a])].copy(),
            )
            for a in ARMS
        }
        self._palm_contype = {
            a: (
                int(self.model.geom_contype[ids.palm_geom[a]]),
                int(self.model.geom_conaffinity[ids.palm_geom[a]]),
            )
            for a in ARMS
        }
        self._markers = self._marker_table()
        self._rng = np.random.default_rng(0)
        self._fault = ""
        self._t0 = 0.0
        self._step_callbacks: list[list[Any]] = []  # [callback, period in steps, steps to go]
        self._arms: dict[str, _ArmState] = {}
        self._init_state()
        if seed is not None:
            self.reset(seed)

    # ------------------------------------------------------------------ protocol properties

    @property
    def fault(self) -> str:
        """Empty while the simulation is healthy, else why it stopped."""
        return self._fault

    @property
    def time(self) -> float:
        """Simulated robot time since the last :meth:`reset` [s]."""
        return float(self.data.time - self._t0)

    # ------------------------------------------------------------------ state set-up

    def _park_pose(self, arm: str) -> NDArray[np.float64]:
        return self.kinematics.fk(arm, self.kinematics.home_q(arm))

    def _init_state(self) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        for a in ARMS:
            self._slots[a].release(d)
            self._set_collisions(a, fingers=True, palm=True)
            self._arms[a] = _ArmState(
                q=self.kinematics.home_q(a), opening=self.config.gripper.max_opening
            )
            self._apply_gripper(a, self._park_pose(a), self._arms[a].opening)
            self._update_forearm_camera(a)
        self._look_at(self._table_point())
        mujoco.mj_forward(m, d)
        self._fault = ""
        self._t0 = float(d.time)
        self._warn0 = self._warnings()

    _BAD = (
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADQPOS,
    )

    def _warnings(self) -> int:
        return sum(int(self.data.warning[w].number) for w in self._BAD)

    def _table_point(self) -> NDArray[np.float64]:
        c = np.asarray(self.config.table_center, float)
        return np.array([c[0], c[1], self.config.table_top])

    def _set_collisions(self, arm: str, *, fingers: bool, palm: bool) -> None:
        g = list(self._ids.finger_geoms[arm])
        ct, ca = self._pad_contype[arm]
        self.model.geom_contype[g] = ct if fingers else 0
        self.model.geom_conaffinity[g] = ca if fingers else 0
        p = self._ids.palm_geom[arm]
        self.model.geom_contype[p] = self._palm_contype[arm][0] if palm else 0
        self.model.geom_conaffinity[p] = self._palm_contype[arm][1] if palm else 0

    # ------------------------------------------------------------------ low level: mocap, step

    def _apply_gripper(self, arm: str, T: NDArray[np.float64], opening: float) -> None:
        d, ids, g = self.data, self._ids, self.config.gripper
        R, p = T[:3, :3], T[:3, 3]
        q = _quat(R)
        d.mocap_pos[ids.gripper_mocap[arm]] = p
        d.mocap_quat[ids.gripper_mocap[arm]] = q
        off = opening / 2 + g.finger_thickness / 2
        for k, sign in zip(ids.finger_mocap[arm], (1.0, -1.0), strict=True):
            d.mocap_pos[k] = p + R @ np.array([-g.finger_length / 2, sign * off, 0.0])
            d.mocap_quat[k] = q

    def _update_forearm_camera(self, arm: str) -> None:
        T = self.kinematics.forearm_camera_pose(arm, self._arms[arm].q)
        self.data.mocap_pos[self._ids.forearm_mocap[arm]] = T[:3, 3]
        self.data.mocap_quat[self._ids.forearm_mocap[arm]] = _quat(T[:3, :3])

    def _look_at(self, point: NDArray[np.float64]) -> None:
        cam = self.config.head_camera
        pan, tilt = self.kinematics.look_at(point, camera=cam)
        T = self.kinematics.head_camera_pose(pan, tilt, camera=cam)
        self.data.mocap_pos[self._ids.head_mocap] = T[:3, 3]
        self.data.mocap_quat[self._ids.head_mocap] = _quat(T[:3, :3])

    def gripper_pose(self, arm: Arm) -> NDArray[np.float64]:
        """(4, 4) current TCP pose of ``arm`` (world)."""
        a = self._arm(arm)
        i = self._ids.gripper_mocap[a]
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, self.data.mocap_quat[i])
        return _pose(R.reshape(3, 3), self.data.mocap_pos[i])

    def _check(self) -> None:
        d = self.data
        qv = d.qvel[self._ids.vert_dof]
        x = d.flexvert_xpos
        if not (np.all(np.isfinite(qv)) and np.all(np.isfinite(x))):
            raise _Fault("simulation unstable: NaN in the cloth state")
        vmax = float(np.max(np.abs(qv))) if qv.size else 0.0
        if vmax > self.config.max_speed:
            raise _Fault(f"simulation unstable: cloth speed {vmax:.1f} m/s")
        if self._warnings() > self._warn0:
            raise _Fault("simulation unstable: MuJoCo reported NaN / huge values (auto-reset)")

    def _run(
        self,
        n_steps: int,
        tracks: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] | None = None,
        *,
        check_every: int = 10,
    ) -> None:
        """Step ``n_steps``; ``tracks[arm] = (poses (n,4,4), openings (n,))`` per step."""
        m, d = self.model, self.data
        tracks = tracks or {}
        for i in range(n_steps):
            for a, (poses, openings) in tracks.items():
                self._apply_gripper(a, poses[i], float(openings[i]))
            mujoco.mj_step(m, d)
            if self._step_callbacks:
                self._tick()
            if (i + 1) % check_every == 0:
                self._check()
        self._check()

    def _tick(self) -> None:
        for entry in self._step_callbacks:
            entry[2] -= 1
            if entry[2] <= 0:
                entry[2] = entry[1]
                entry[0](self)

    def add_step_callback(self, callback: Any, period: float) -> None:
        """Call ``callback(robot)`` every ``period`` seconds of simulated time (e.g. video frames).

        The callback must only read the simulation (render, record); it runs between physics
        steps, so anything it changes would change the run.
        """
        if not callable(callback):
            raise InvalidInputError(f"callback: expected a callable, got {type(callback).__name__}")
        n = max(1, round(check_positive(period, "period") / self.config.timestep))
        self._step_callbacks.append([callback, n, n])

    def remove_step_callback(self, callback: Any) -> None:
        """Stop calling ``callback`` (no error if it was not registered)."""
        self._step_callbacks = [e for e in self._step_callbacks if e[0] is not callback]

    def step(self, duration: float) -> None:
        """Let the simulation run for ``duration`` [s] with the grippers still."""
        t = check_positive(duration, "duration")
        if self._fault:
            return
        try:
            self._run(int(np.ceil(t / self.config.timestep)))
        except _Fault as exc:
            self._fault = str(exc)

    def _settle(self, max_time: float, *, min_time: float = 0.0, speed: float = 0.05) -> float:
        """Run until every cloth vertex is slower than ``speed`` [m/s] or ``max_time`` [s]."""
        dt = self.config.timestep
        chunk = 25
        t = 0.0
        while t < max_time - 1e-12:
            self._run(chunk)
            t += chunk * dt
            if t >= min_time and np.max(np.abs(self.data.qvel[self._ids.vert_dof])) < speed:
                break
        return t

    # ------------------------------------------------------------------ motion

    def _plan(
        self,
        arm: str,
        position: ArrayLike,
        rotation: ArrayLike,
        *,
        via: list[tuple[Any, Any]] | None = None,
        roll_symmetric: bool = False,
    ) -> MotionPlan:
        plan = self.kinematics.plan_to_pose(
            arm,
            self._arms[arm].q,
            position,
            rotation,
            via=via,
            rng=self._rng,
            roll_symmetric=roll_symmetric,
            dt=self.config.timestep,
        )
        if plan is None:
            raise _Unreachable("unreachable")
        if plan.duration > self.config.max_motion_time:
            raise _Unreachable(
                f"motion time limit: {plan.duration:.1f} s > {self.config.max_motion_time} s"
            )
        return plan

    def _plan_q(self, arm: str, q_to: NDArray[np.float64]) -> MotionPlan:
        plan = self.kinematics.plan_motion(arm, self._arms[arm].q, q_to, dt=self.config.timestep)
        if plan.duration > self.config.max_motion_time:
            raise _Unreachable(
                f"motion time limit: {plan.duration:.1f} s > {self.config.max_motion_time} s"
            )
        return plan

    def _execute(
        self,
        plans: dict[str, MotionPlan],
        openings: dict[str, tuple[float, float]] | None = None,
        *,
        min_duration: float = 0.0,
    ) -> float:
        """Run the plans of several arms at once (and finger motions); returns the duration."""
        openings = openings or {}
        dt = self.config.timestep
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
                poses = np.broadcast_to(self.gripper_pose(a), (n, 4, 4))
            o0, o1 = openings.get(a, (self._arms[a].opening, self._arms[a].opening))
            s = np.clip(t / max(dur, 1e-9), 0.0, 1.0)
            tracks[a] = (poses, o0 + (o1 - o0) * s)
        self._run(n, tracks)
        for a, p in plans.items():
            self._arms[a].q = p.q_goal
            self._update_forearm_camera(a)
        for a, (_, o1) in openings.items():
            self._arms[a].opening = float(o1)
        return dur

    def _move(self, arm: str, position: ArrayLike, rotation: ArrayLike, **kw: Any) -> float:
        return self._execute({arm: self._plan(arm, position, rotation, **kw)})

    def _fingers(self, arm: str, opening: float, duration: float | None = None) -> float:
        o0 = self._arms[arm].opening
        t = self.config.gripper_time if duration is None else duration
        return self._execute({}, {arm: (o0, float(opening))}, min_duration=t)

    # ------------------------------------------------------------------ helpers

    @staticmethod
    def _arm(arm: Any) -> str:
        if arm not in ARMS:
            raise InvalidInputError(f"arm: expected one of {list(ARMS)}, got {arm!r}")
        return str(arm)

    def _check_pose(self, pose: Any) -> tuple[NDArray, NDArray, float]:
        for attr in ("position", "rotation", "opening"):
            if not hasattr(pose, attr):
                raise InvalidInputError(
                    f"pose: expected a PoseLike with .position, .rotation, .opening; "
                    f"{type(pose).__name__} has no .{attr}"
                )
        p = as_vector(pose.position, "pose.position")
        R = as_rotation(pose.rotation, "pose.rotation")
        o = float(as_array(pose.opening, "pose.opening", ()))
        if not 0.0 < o <= self.config.gripper.max_opening + 1e-9:
            raise InvalidInputError(
                f"pose.opening: expected a value in (0, {self.config.gripper.max_opening}], got {o}"
            )
        return p, R, o

    def _guard(self, failure: Any, fn: Any, *args: Any) -> Any:
        if self._fault:
            return failure
        try:
            return fn(*args)
        except _Fault as exc:
            self._fault = str(exc)
            return failure
        except _Unreachable:
            return failure

    def _vertices(self) -> NDArray[np.float64]:
        """(V, 3) current cloth vertex positions (rest position + slide-joint displacement)."""
        return self.scene.rest_vertices + self.data.qpos[self._ids.vert_qpos]

    # ------------------------------------------------------------------ reset

    def reset(self, seed: int | None = None) -> None:
        """Drop the shirt onto the table in a random crumpled configuration and let it settle.

        The flat shirt is turned so that a random vertex is on top (random yaw), hung from that
        vertex for a moment, then laid down onto the table along a random direction while the
        hanging point descends (which folds and crumples it), released and left to settle. All
        randomness comes from ``seed``; the same seed gives the same shirt.

        Parameters
        ----------
        seed : int, optional
            Seed of the episode's random generator (crumpling and IK restarts).
        """
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)):
            raise InvalidInputError(f"seed: expected an int or None, got {type(seed).__name__}")
        self._rng = np.random.default_rng(seed)
        self._init_state()
        try:
            self._crumple()
        except _Fault as exc:
            self._fault = str(exc)
        self._t0 = float(self.data.time)

    def _crumple(self) -> None:
        cfg, rng, d = self.config, self._rng, self.data
        rest = self.scene.rest_vertices
        v0 = int(rng.integers(self._nv))
        X = rest - rest[v0]
        down = rest.mean(axis=0) - rest[v0]
        # Rotate so that v0 is on top (its direction to the centroid points down), random yaw.
        a = down / np.linalg.norm(down)
        b = -_UP
        v = np.cross(a, b)
        s, c = np.linalg.norm(v), float(a @ b)
        if s < 1e-9:
            R0 = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
        else:
            K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]) / s
            ang = np.arctan2(s, c)
            R0 = np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K
        R = _rot_z(float(rng.uniform(0, 2 * np.pi))) @ R0
        X = X @ R.T
        hang = float(-X[:, 2].min())
        top = self.config.table_top
        dc = np.asarray(cfg.drop_center, float)
        centre = np.array([dc[0], dc[1], 0.0]) + np.array(
            [rng.uniform(-0.04, 0.04), rng.uniform(-0.08, 0.08), 0.0]
        )
        # Lay it down along a random direction within 30° of the table's long (y) axis.
        heading = float(rng.choice([-1.0, 1.0])) * np.pi / 2 + float(rng.uniform(-0.5, 0.5))
        sweep_dir = _rot_z(heading)[:, 0]
        sweep = float(rng.uniform(0.25, 0.4))
        start = centre - sweep_dir * sweep / 2
        start[2] = top + hang + 0.04
        X = X + start
        d.qpos[self._ids.vert_qpos] = X - self.scene.rest_vertices
        d.qvel[:] = 0.0
        mujoco.mj_forward(self.model, d)
        # Hold the top vertex and its neighbours (a patch) with the left gripper's slots; the
        # gripper's geoms do not collide during the reset.
        patch = np.unique(self._faces[np.any(self._faces == v0, axis=1)])
        patch = patch[: self._slots["left"].capacity]
        holder = "left"
        for a in ARMS:
            self._set_collisions(a, fingers=False, palm=False)
        T = _pose(np.eye(3), start)
        self._apply_gripper(holder, T, cfg.gripper.max_opening)
        mujoco.mj_forward(self.model, d)
        self._slots[holder].attach(d, patch)
        dt = cfg.timestep
        self._run(int(0.3 / dt))
        n = round(float(rng.uniform(0.5, 0.8)) / dt)
        s = (np.arange(n) + 1) / n
        s = s * s * (3 - 2 * s)
        end = centre.copy()
        end[2] = top + 0.03
        poses = np.repeat(T[None], n, axis=0)
        poses[:, :3, 3] = start + s[:, None] * (end - start)
        self._run(n, {holder: (poses, np.full(n, cfg.gripper.max_opening))})
        self._slots[holder].release(d)
        # Park the gripper again (it never collided) and let the cloth settle.
        self._apply_gripper(holder, self._park_pose(holder), cfg.gripper.max_opening)
        self._settle(cfg.settle_time, min_time=0.5, speed=cfg.settle_speed)
        for a in ARMS:
            self._set_collisions(a, fingers=True, palm=True)
        self._look_at(self._table_point())
        mujoco.mj_forward(self.model, d)

    # ------------------------------------------------------------------ truth and rendering

    def _marker_table(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
        mesh = self.scene.mesh
        if hasattr(mesh, "marker_faces") and hasattr(mesh, "marker_barycentric"):
            ids = np.asarray(mesh.marker_ids, dtype=np.int64)
            faces = np.asarray(mesh.marker_faces, dtype=np.int64)
            bary = np.asarray(mesh.marker_barycentric, dtype=np.float64)
            return ids, self._faces[faces], bary
        mv = dict(getattr(mesh, "marker_vertices", {}))
        ids = np.array(sorted(mv), dtype=np.int64)
        tri = np.array([[mv[i]] * 3 for i in ids], dtype=np.int64).reshape(-1, 3)
        return ids, tri, np.full((len(ids), 3), 1.0 / 3.0)

    def marker_positions(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Marker ids (M,) and their current centres on the cloth (M, 3), world [m]."""
        ids, tri, bary = self._markers
        X = self._vertices()
        return ids.copy(), np.einsum("mk,mkd->md", bary, X[tri])

    def _visible_markers(self, frame: Frame) -> dict[str, Any]:
        ids, pos = self.marker_positions()
        uv, z = project_points(pos, frame.intrinsics, frame.camera_pose)
        H, W = frame.mask.shape
        inside = np.isfinite(uv).all(axis=1)
        inside &= (uv[:, 0] >= 0) & (uv[:, 0] <= W - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= H - 1)
        vis = np.zeros(len(ids), dtype=bool)
        idx = np.flatnonzero(inside)
        if idx.size:
            r = np.round(uv[idx, 1]).astype(int)
            c = np.round(uv[idx, 0]).astype(int)
            dz = frame.depth[r, c]
            tol = self.config.radius + 0.008
            vis[idx] = frame.mask[r, c] & (np.abs(dz - z[idx]) < tol)
        return {
            "marker_ids": ids,
            "marker_positions": pos,
            "marker_pixels": uv,
            "marker_visible": vis,
            "visible_marker_ids": ids[vis],
        }

    def _held_truth(self) -> dict[str, list[int]]:
        return {a: self._slots[a].held.tolist() for a in ARMS}

    def truth(self) -> dict[str, Any]:
        """The simulator's ground truth (evaluation only, never for the algorithms).

        Returns
        -------
        dict
            ``cloth_vertices`` (V, 3) [m]; ``held_vertices`` {arm: list of vertex ids};
            ``n_layers`` {arm: layers held}; ``marker_ids`` (M,), ``marker_positions`` (M, 3),
            ``marker_visible`` (M,) bool (from the head camera now); ``time`` [s]; ``fault``.
        """
        out: dict[str, Any] = {
            "cloth_vertices": self._vertices(),
            "held_vertices": self._held_truth(),
            "n_layers": {
                a: (self._arms[a].contents.n_layers if self._arms[a].contents else 0) for a in ARMS
            },
            "time": self.time,
            "fault": self._fault,
        }
        try:
            mujoco.mj_fwdPosition(self.model, self.data)
            frame = self._rig.render(self.data, self._ids.cameras["head"], rgb=False)
            out.update(self._visible_markers(frame))
        except Exception as exc:  # rendering must never break evaluation
            out["render_error"] = repr(exc)
        return out

    def render_view(
        self,
        camera: str = "head",
        *,
        shadows: bool = False,
        noise: DepthNoise | None = None,
    ) -> View:
        """Capture one :class:`~clothfold.interface.View` from ``camera`` now.

        Parameters
        ----------
        camera : {"head", "left_forearm", "right_forearm"}
            Which camera.
        shadows : bool
            Render the RGB image with cast shadows.
        noise : DepthNoise, optional
            Depth noise (drawn from the episode's generator); default ``SimConfig.depth_noise``.
        """
        if camera not in self._ids.cameras:
            raise InvalidInputError(
                f"camera: expected one of {sorted(self._ids.cameras)}, got {camera!r}"
            )
        return self._view(camera, shadows=shadows, noise=noise)

    def _view(
        self,
        camera: str,
        *,
        shadows: bool = False,
        noise: DepthNoise | None = None,
        arm: str | None = None,
    ) -> View:
        mujoco.mj_fwdPosition(self.model, self.data)  # positions only: no solver warm start
        frame = self._rig.render(
            self.data,
            self._ids.cameras[camera],
            shadows=shadows,
            depth_noise=self.config.depth_noise if noise is None else noise,
            rng=self._rng,
        )
        holders = [a for a in ARMS if self._arms[a].closed]
        if arm is None:
            arm = holders[0] if holders else None
        truth = {"cloth_vertices": self._vertices(), "held_vertices": self._held_truth()}
        truth.update(self._visible_markers(frame))
        return View(
            rgb=frame.rgb,
            depth=frame.depth,
            mask=frame.mask,
            intrinsics=frame.intrinsics,
            camera_pose=frame.camera_pose,
            gripper_pose=self.gripper_pose(arm) if arm is not None else np.eye(4),
            arm=arm,
            gripper_poses={a: self.gripper_pose(a) for a in holders},
            camera=camera,
            shadows=bool(shadows),
            truth=truth,
        )

    # ------------------------------------------------------------------ sensing

    def holding(self, arm: Arm) -> bool:
        """Whether the gripper of ``arm`` is closed with its opening above the success threshold."""
        a = self._arm(arm)
        st = self._arms[a]
        return bool(st.closed and st.sensed > self.config.success_opening)

    def reachable(self, arm: Arm, pose: PoseLike) -> bool:
        """Whether IK reaches ``pose`` and its pre-grasp pose (10 cm back) with ``arm``."""
        a = self._arm(arm)
        p, R, _ = self._check_pose(pose)
        pre = p - self.config.pregrasp_distance * R[:, 0]
        k = self.kinematics
        q = self._arms[a].q
        return bool(
            k.reachable(a, pre, R, q_init=q, rng=self._rng, roll_symmetric=True)
            and k.reachable(a, p, R, q_init=q, rng=self._rng, roll_symmetric=True)
        )

    # ------------------------------------------------------------------ grasping

    def grasp(self, arm: Arm, pose: PoseLike) -> GraspOutcome:
        """Sec. III-B step 6: pre-grasp 10 cm back, approach, close, pull back a little, sense.

        The fingers and the palm collide with the cloth on the way in (the cloth is pushed away).
        On closing, the cloth triangles crossing the space box are attached (a patch, through the
        gripper's ``connect`` slots); nothing inside means nothing attached. The sensed opening is
        ``layers × 2 radius``; success is an opening above ``SimConfig.success_opening``.

        Parameters
        ----------
        arm : {"left", "right"}
            The (free) arm that grasps.
        pose : PoseLike
            Target TCP pose (world) and the opening before closing [m].

        Returns
        -------
        GraspOutcome
            ``success`` as sensed, the sensed ``opening``, ``reason`` on failure, the robot time
            it took, and ``truth`` (``held_vertices``, ``n_layers``, ``n_components``).
        """
        a = self._arm(arm)
        p, R, o = self._check_pose(pose)
        if self._fault:
            return GraspOutcome(False, reason=f"robot fault: {self._fault}")
        if self._arms[a].closed:
            return GraspOutcome(False, reason="gripper already closed")
        t0 = self.time
        try:
            return self._grasp(a, p, R, o, t0)
        except _Unreachable as exc:
            return GraspOutcome(False, reason=str(exc), duration=self.time - t0)
        except _Fault as exc:
            self._fault = str(exc)
            return GraspOutcome(
                False,
                reason=self._fault,
                duration=self.time - t0,
                truth={"held_vertices": self._slots[a].held.tolist()},
            )

    def _grasp(self, a: str, p: NDArray, R: NDArray, o: float, t0: float) -> GraspOutcome:
        cfg = self.config
        pre = p - cfg.pregrasp_distance * R[:, 0]
        plan = self._plan(a, pre, R, roll_symmetric=True)
        Rg = plan.tcp_poses([plan.duration])[0][:3, :3]  # the roll-symmetric choice
        approach = self._plan_from(a, plan, p, Rg)
        self._execute({a: plan}, {a: (self._arms[a].opening, o)})
        self._execute({a: approach})
        contents = self._close(a)
        # Pull back a little along the approach axis (the cloth comes along if held).
        T = self.gripper_pose(a)
        back = T[:3, 3] - cfg.pullback_distance * T[:3, 0]
        try:
            self._move(a, back, T[:3, :3])
        except _Unreachable:
            pass
        st = self._arms[a]
        truth = {
            "held_vertices": self._slots[a].held.tolist(),
            "n_layers": contents.n_layers,
            "n_components": contents.n_components,
            "crossing_faces": contents.faces.tolist(),
        }
        ok = self.holding(a)
        if not ok:
            self._open_and_retreat(a)
        return GraspOutcome(
            success=ok,
            opening=st.sensed,
            reason="" if ok else "nothing between the pads",
            duration=self.time - t0,
            truth=truth,
        )

    def _plan_from(self, a: str, first: MotionPlan, p: NDArray, R: NDArray) -> MotionPlan:
        """Plan from the end of ``first`` to ``(p, R)`` (no roll flip: R is already chosen)."""
        saved = self._arms[a].q
        self._arms[a].q = first.q_goal
        try:
            return self._plan(a, p, R)
        finally:
            self._arms[a].q = saved

    def _close(self, a: str) -> ClosingRegionContents:
        cfg = self.config
        st = self._arms[a]
        mujoco.mj_fwdPosition(self.model, self.data)
        T = self.gripper_pose(a)
        g = cfg.gripper
        contents = cloth_in_closing_region(
            self._vertices(),
            self._faces,
            T[:3, 3],
            T[:3, :3],
            max(st.opening, 1e-4),
            finger_length=g.finger_length,
            finger_height=g.finger_height,
        )
        st.contents = contents
        if contents.empty:
            st.sensed = 0.0
            self._fingers(a, 0.0)
        else:
            verts = contents.vertices
            if len(verts) > self._slots[a].capacity:
                centre = T[:3, 3] - T[:3, 0] * g.finger_length / 2
                dist = np.linalg.norm(self._vertices()[verts] - centre, axis=1)
                verts = np.sort(verts[np.argsort(dist, kind="stable")[: self._slots[a].capacity]])
            slots = self._slots[a]
            slots.attach(self.data, verts, T)
            st.sensed = sensed_opening(
                contents.n_layers, cfg.layer_thickness, max_opening=g.max_opening
            )
            # The pads stop on the cloth; they no longer push it (the patch is attached). While
            # they close, the held vertices are drawn into the jaw: their anchors move to the
            # nearest point of the closed space box.
            self._set_collisions(a, fingers=False, palm=True)
            a0 = slots.anchors
            final = min(st.sensed, st.opening)
            lo = np.array([-g.finger_length, -final / 2, -g.finger_height / 2])
            a1 = np.clip(a0, lo, -lo * np.array([0.0, 1.0, 1.0]))
            self._squeeze(a, a0, a1, st.opening, final)
        st.closed = True
        return contents

    def _squeeze(self, a: str, a0: NDArray, a1: NDArray, o0: float, o1: float) -> None:
        """Close the fingers from ``o0`` to ``o1`` while the anchors move from ``a0`` to ``a1``."""
        dt = self.config.timestep
        n = max(1, int(np.ceil(self.config.gripper_time / dt)))
        T = self.gripper_pose(a)
        slots = self._slots[a]
        for i in range(n):
            s = (i + 1) / n
            s = s * s * (3 - 2 * s)
            slots.set_anchors(a0 + s * (a1 - a0))
            self._apply_gripper(a, T, o0 + s * (o1 - o0))
            mujoco.mj_step(self.model, self.data)
            if (i + 1) % 10 == 0:
                self._check()
        self._check()
        self._arms[a].opening = float(o1)

    def _open_and_retreat(self, a: str, direction: NDArray[np.float64] | None = None) -> None:
        """Release, open and move ``pregrasp_distance`` along ``direction``.

        The default direction is back along the approach axis; afterwards the gripper's geoms
        collide with the cloth again.
        """
        cfg = self.config
        self._slots[a].release(self.data)
        st = self._arms[a]
        st.closed = False
        st.sensed = 0.0
        st.contents = None
        self._fingers(a, cfg.gripper.max_opening)
        T = self.gripper_pose(a)
        step = -T[:3, 0] if direction is None else np.asarray(direction, float)
        try:
            self._move(a, T[:3, 3] + cfg.pregrasp_distance * step, T[:3, :3])
        except _Unreachable:
            pass
        self._set_collisions(a, fingers=True, palm=True)

    def release(self, arm: Arm) -> None:
        """Open the gripper of ``arm`` and move it 10 cm back along its approach axis."""
        a = self._arm(arm)
        self._guard(None, self._open_and_retreat, a)

    # ------------------------------------------------------------------ pick-up

    def _cloud(self, frame: Frame) -> NDArray[np.float64]:
        """Cloth points of a frame (from depth and mask), world [m]."""
        K, T = frame.intrinsics, frame.camera_pose
        v, u = np.nonzero(frame.mask & np.isfinite(frame.depth))
        z = frame.depth[v, u]
        pc = np.stack([(u - K[0, 2]) * z / K[0, 0], -(v - K[1, 2]) * z / K[1, 1], -z], axis=1)
        return pc @ T[:3, :3].T + T[:3, 3]

    def pick_up_highest_point(self) -> Arm | None:
        """Sec. III-B step 1: grasp the shirt at its highest point and lift it to the scan pose.

        The highest cloth point comes from the head camera's depth image and mask; the gripper
        comes from above, its yaw and depth chosen on the sensed cloud with the gripper box model
        (no points in the finger / palm boxes, most points between the fingers).
        Extension: when the highest point is out of reach (IK) or the grasp misses, the next
        highest points (at least 5 cm apart, up to ``SimConfig.pickup_candidates``) are tried.
        Returns the arm that holds the shirt, or ``None``.
        """
        return self._guard(None, self._pick_up)

    def _pick_up(self) -> Arm | None:
        cfg = self.config
        for a in ARMS:
            if self._arms[a].closed:
                self._open_and_retreat(a)
        self._look_at(self._table_point())
        mujoco.mj_fwdPosition(self.model, self.data)
        frame = self._rig.render(self.data, self._ids.cameras["head"], rgb=False)
        pts = self._cloud(frame)
        if len(pts) < 10:
            return None
        tried = 0
        rejected: list[NDArray[np.float64]] = []
        for i in np.argsort(-pts[:, 2], kind="stable"):
            top = pts[i]
            if any(np.linalg.norm(top[:2] - r[:2]) < 0.05 for r in rejected):
                continue
            if tried >= cfg.pickup_candidates:
                break
            tried += 1
            rejected.append(top)
            arm = self._pick_at(top, pts)
            if arm is not None or self._fault:
                return arm
        return None

    def _pickup_poses(
        self, top: NDArray[np.float64], pts: NDArray[np.float64]
    ) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Top-down grasp poses at ``top``, best first, from the gripper box model (Sec. VI-B).

        Candidate yaws and depths below the point are scored on the sensed cloud as the paper
        scores grasp poses: no points in the finger and palm boxes, as many as possible in the
        space box between the fingers. (How the paper grasps the highest point is not stated;
        this is a clothfold choice.)
        """
        cfg = self.config
        g = cfg.gripper
        model = GripperModel(
            max_opening=g.max_opening,
            finger_length=g.finger_length,
            finger_thickness=g.finger_thickness,
            finger_height=g.finger_height,
            palm_depth=g.palm_depth,
            palm_height=g.palm_height,
        )
        yaws = np.linspace(0.0, np.pi, 12, endpoint=False)
        depths = np.array(cfg.pickup_depths, dtype=float)
        Rs, ps = [], []
        for d in depths:
            z = max(top[2] - d, cfg.table_top + cfg.pickup_clearance)
            for yaw in yaws:
                Rs.append(_frame(-_UP, [np.cos(yaw), np.sin(yaw), 0.0]))
                ps.append([top[0], top[1], z])
        P, R = np.array(ps), np.array(Rs)
        centres, half = model.box_arrays(g.max_opening)
        local = pts[np.linalg.norm(pts - top, axis=1) < 0.25]
        counts = count_points_in_boxes(local, P, R, centres, half)
        collide = counts[:, :3].sum(axis=1)
        space = counts[:, 3]
        order = np.lexsort((np.arange(len(P)), -space, collide))
        return [(P[i], R[i]) for i in order if space[i] > 0][:4]

    def _pick_at(self, top: NDArray[np.float64], pts: NDArray[np.float64]) -> Arm | None:
        """Grasp from above at the sensed point ``top``; ``None`` if unreachable or missed."""
        cfg = self.config
        order = ("left", "right") if top[1] >= 0 else ("right", "left")
        attempts = 0
        for p, R in self._pickup_poses(top, pts):
            for a in order:
                pose = _Pose(p, R, cfg.gripper.max_opening)
                if not self.reachable(a, pose):  # type: ignore[arg-type]
                    continue
                out = self.grasp(a, pose)  # type: ignore[arg-type]
                attempts += 1
                if self._fault:
                    return None
                if out.success:
                    try:
                        self._lift_to_scan(a)
                    except _Unreachable:
                        pass
                    return a  # type: ignore[return-value]
                break  # the same pose with the other arm would meet the same cloth
            if attempts >= cfg.pickup_attempts:
                break
        return None

    def _scan_rotation(self, arm: str) -> NDArray[np.float64]:
        R = self.gripper_pose(arm)[:3, :3]
        c = R[:, 1].copy()
        c[2] = 0.0
        if np.linalg.norm(c) < 1e-6:
            c = np.array([0.0, 1.0, 0.0])
        return _frame(_UP, c)

    def _lift_to_scan(self, a: str) -> None:
        """Lift straight up, then go to the scan pose (gripper pointing up).

        A lower lift and a direct move are tried when the first is out of reach.
        """
        cfg = self.config
        T = self.gripper_pose(a)
        scan_p = np.asarray(cfg.scan_position, float)
        R_scan = self._scan_rotation(a)
        plan = None
        for lift in (cfg.lift_height, 0.5 * cfg.lift_height, 0.0):
            via = [(T[:3, 3] + np.array([0.0, 0.0, lift]), T[:3, :3])] if lift > 0 else None
            try:
                plan = self._plan(a, scan_p, R_scan, via=via, roll_symmetric=True)
                break
            except _Unreachable:
                continue
        if plan is None:
            raise _Unreachable("unreachable")
        self._execute({a: plan})
        self._settle(cfg.hang_settle_time, min_time=0.2, speed=0.1)

    # ------------------------------------------------------------------ scanning

    def rotate_held(self, arm: Arm, angle: float) -> None:
        """Turn the gripper of ``arm`` by ``angle`` [rad] about the vertical through its TCP."""
        a = self._arm(arm)
        ang = float(as_array(angle, "angle", ()))
        self._guard(None, self._rotate, a, ang)

    def _rotation_plan(self, a: str, angle: float) -> MotionPlan:
        T = self.gripper_pose(a)
        if abs(T[2, 0]) > 0.999:  # approach vertical: a pure wrist roll
            sign = 1.0 if T[2, 0] > 0 else -1.0
            q = self._arms[a].q.copy()
            q[6] += sign * angle
            lo, hi = self.kinematics.joint_limits(a)
            if not lo[6] <= q[6] <= hi[6]:
                q[6] -= np.sign(q[6]) * 2 * np.pi
            return self._plan_q(a, q)
        return self._plan(a, T[:3, 3], _rot_z(angle) @ T[:3, :3])

    def _rotate(self, a: str, angle: float, extra: dict[str, MotionPlan] | None = None) -> None:
        plans = {a: self._rotation_plan(a, angle)}
        plans.update(extra or {})
        self._execute(plans, min_duration=abs(angle) / self.config.scan_rate)

    def scan(self, arm: Arm, n_views: int) -> list[View]:
        """Sec. III-B step 2 / IV-B: turn the shirt held by ``arm`` 360° in ``n_views`` stops.

        The stops are at ``k · 360° / n_views``; the shirt is left at the last one (the closing
        turn back to 0° would add no view).

        The holding gripper first goes to ``SimConfig.scan_position``, pointing up. At every stop
        the head camera captures an RGB view without shadows (markers) and, if
        ``SimConfig.scan_shadows``, one with shadows (folds); the free arm, moving up and down
        between stops while the shirt turns, points its forearm camera at the shirt and captures
        a view too (``View.camera`` says which camera). Returns ``[]`` if ``arm`` does not hold
        the shirt, or on a fault.
        """
        a = self._arm(arm)
        if isinstance(n_views, bool) or not isinstance(n_views, int | np.integer) or n_views < 1:
            raise InvalidInputError(f"n_views: expected an integer >= 1, got {n_views!r}")
        if not self.holding(a):
            return []
        return self._guard([], self._scan, a, int(n_views))

    def _scan(self, a: str, n: int) -> list[View]:
        cfg = self.config
        scan_p = np.asarray(cfg.scan_position, float)
        T = self.gripper_pose(a)
        if np.linalg.norm(T[:3, 3] - scan_p) > 0.02 or T[2, 0] < 0.999:
            try:
                self._move(a, scan_p, self._scan_rotation(a), roll_symmetric=True)
            except _Unreachable:
                pass
            self._settle(cfg.hang_settle_time, min_time=0.2, speed=0.1)
        centre = self.gripper_pose(a)[:3, 3] - np.array([0.0, 0.0, cfg.scan_look_below])
        self._look_at(centre)
        free = other_arm(a)  # type: ignore[arg-type]
        use_free = not self._arms[free].closed
        views: list[View] = []
        for k in range(n):
            extra = {}
            if use_free:
                plan = self._forearm_view_plan(free, centre, k)
                if plan is not None:
                    extra[free] = plan
            if k > 0:
                self._rotate(a, 2 * np.pi / n, extra)
            elif extra:
                self._execute(extra)
            self._settle(cfg.view_settle_time, min_time=cfg.view_settle_time)
            views.append(self._view("head", arm=a))
            if cfg.scan_shadows:
                views.append(self._view("head", shadows=True, arm=a))
            if use_free:
                views.append(self._view(f"{free}_forearm", arm=a))
        return views  # the last stop is (n - 1) / n of the turn: the closing step adds no view

    def _forearm_view_plan(self, free: str, centre: NDArray, k: int) -> MotionPlan | None:
        """A motion of the free arm that points its forearm camera at the shirt.

        The target height cycles through ``SimConfig.forearm_heights``: IK over a few candidate
        TCP poses beside the
        shirt, keeping the one whose camera axis passes closest to the target.
        """
        cfg = self.config
        side = 1.0 if free == "left" else -1.0
        target = centre + np.array([0.0, 0.0, cfg.forearm_heights[k % len(cfg.forearm_heights)]])
        best: tuple[float, NDArray[np.float64]] | None = None
        q0 = self._arms[free].q
        for az in np.deg2rad([100.0, 120.0, 140.0]):
            d = np.array([np.cos(az), side * np.sin(az), 0.0])
            p = target + cfg.forearm_distance * d
            R = _frame(-d, _UP)
            res = self.kinematics.solve_ik(
                free, p, R, q_init=q0, rng=self._rng, roll_symmetric=True, restarts=4
            )
            if not res.success or res.q is None:
                continue
            Tc = self.kinematics.forearm_camera_pose(free, res.q)
            v = target - Tc[:3, 3]
            ang = float(np.arccos(np.clip(-Tc[:3, 2] @ v / np.linalg.norm(v), -1.0, 1.0)))
            if best is None or ang < best[0]:
                best = (ang, res.q)
        if best is None:
            return None
        try:
            return self._plan_q(free, best[1])
        except _Unreachable:
            return None

    # ------------------------------------------------------------------ verification and fold

    def present_for_verification(self) -> list[View]:
        """Sec. III-B step 7: with both grippers holding, spread them, turn the pair, capture.

        The grippers go to ``SimConfig.verify_position``, side by side (their current distance or
        ``SimConfig.hold_width``, at most ``SimConfig.verify_width``), pointing up, and the pair
        turns about the vertical through its middle by each angle of ``SimConfig.verify_angles``;
        the head camera captures one view at each.
        Returns ``[]`` unless both grippers hold cloth.
        """
        if not all(self.holding(a) for a in ARMS):
            return []
        return self._guard([], self._verify)

    def _pair_plans(self, centre: NDArray, width: float, yaw: float, R: dict) -> dict:
        off = _rot_z(yaw) @ np.array([0.0, width / 2, 0.0])
        return {
            "left": self._plan("left", centre + off, _rot_z(yaw) @ R["left"]),
            "right": self._plan("right", centre - off, _rot_z(yaw) @ R["right"]),
        }

    def _hold_width(self) -> float:
        """Gripper spacing for verification and the fold (``SimConfig.hold_width``)."""
        cfg = self.config
        if cfg.hold_width is None:
            pl, pr = self.gripper_pose("left")[:3, 3], self.gripper_pose("right")[:3, 3]
            want = float(np.linalg.norm((pl - pr)[:2]))
        else:
            want = float(cfg.hold_width)
        return float(np.clip(want, 0.08, cfg.verify_width))

    def _verify(self) -> list[View]:
        cfg = self.config
        width = self._hold_width()
        centre = np.asarray(cfg.verify_position, float)
        R = {"left": _frame(_UP, [1.0, 0.0, 0.0]), "right": _frame(_UP, [1.0, 0.0, 0.0])}
        views = []
        try:
            self._execute(self._pair_plans(centre, width, 0.0, R))
            self._settle(cfg.hang_settle_time, min_time=0.2, speed=0.1)
            self._look_at(centre - np.array([0.0, 0.0, cfg.scan_look_below]))
            for ang in cfg.verify_angles:
                self._execute(self._pair_plans(centre, width, float(ang), R))
                self._settle(cfg.view_settle_time, min_time=cfg.view_settle_time)
                views.append(self._view("head", arm="left"))
            self._execute(self._pair_plans(centre, width, 0.0, R))
        except _Unreachable:
            pass
        return views

    def fold(self) -> bool:
        """Sec. III-B step 8: the open-loop fold (both grippers must hold the shoulders).

        Sleeves and sides are turned inwards (each gripper turns 60° towards the other while they
        close in), then the shirt is laid onto the table in one motion: the grippers hold it over
        the far part of the table with the hem touching down (``SimConfig.fold_x``,
        ``fold_hem_height``), come back towards the robot and down (``fold_near_x``), so the
        lower half is laid out away from the robot, then go forwards again just above the table,
        laying the upper half over the lower one; they let go and lift straight up. Returns
        whether the motion ran. (The paper gives no more detail than "the sleeves and shirt
        sides are rotated inwards and the shirt is placed on a table with one folding motion";
        the key poses are clothfold's.)
        """
        if not all(self.holding(a) for a in ARMS):
            return False
        return bool(self._guard(False, self._fold))

    def _fold(self) -> bool:
        cfg = self.config
        top = cfg.table_top
        width = self._hold_width()
        fwd = {
            "left": _frame([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            "right": _frame([1.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
        }
        try:
            # 1. hold the shirt up over the table
            c = np.array([cfg.fold_near_x, 0.0, cfg.fold_height])
            self._execute(self._pair_plans(c, width, 0.0, fwd))
            self._settle(cfg.hang_settle_time, min_time=0.2, speed=0.1)
            # 2. sleeves and sides inwards: each gripper turns towards the other, closing in
            turn = np.deg2rad(60.0)
            plans = {
                "left": self._plan(
                    "left", c + np.array([0.0, 0.35 * width, 0.0]), _rot_z(-turn) @ fwd["left"]
                ),
                "right": self._plan(
                    "right", c - np.array([0.0, 0.35 * width, 0.0]), _rot_z(turn) @ fwd["right"]
                ),
            }
            self._execute(plans)
            self._settle(0.3, min_time=0.3)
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
                self._execute(self._pair_plans(target, 0.7 * width, 0.0, fwd))
        except _Unreachable:
            return False
        # Let go and lift straight up (backing out along the approach axis would drag the laid
        # shirt with the palm).
        for a in ARMS:
            self._slots[a].release(self.data)
            self._arms[a].closed = False
            self._arms[a].sensed = 0.0
            self._arms[a].contents = None
            self._set_collisions(a, fingers=False, palm=False)
        self._execute(
            {},
            {a: (self._arms[a].opening, cfg.gripper.max_opening) for a in ARMS},
            min_duration=cfg.gripper_time,
        )
        try:
            self._execute(
                {
                    a: self._plan(
                        a, self.gripper_pose(a)[:3, 3] + 0.15 * _UP, self.gripper_pose(a)[:3, :3]
                    )
                    for a in ARMS
                }
            )
        except _Unreachable:
            pass
        for a in ARMS:
            self._set_collisions(a, fingers=True, palm=True)
        self._settle(cfg.settle_time, min_time=0.2)
        self._look_at(self._table_point())
        return True


@dataclass(frozen=True)
class _Pose:
    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    opening: float
