"""The simulation state and its stepping: the layer every other part of the simulator builds on.

:class:`Physics` owns the compiled scene, ``MjData``, the robot kinematics, the grasp slots,
the episode's random generator and the per-arm state (joint configuration, opening, what the
gripper holds). It moves the mocap grippers, fingers and camera bodies, steps MuJoCo, checks
every few steps that the cloth is still sane and calls the step callbacks (video frames).

The skills (:mod:`clothfold.sim.pickup`, ``scan``, ``verification``, ``fold``), the motions
(:mod:`clothfold.sim.motion`), the grasp mechanics (:mod:`clothfold.sim.hands`), the reset
(:mod:`clothfold.sim.reset`), the views (:mod:`clothfold.sim.views`) and the ground truth
(:mod:`clothfold.sim.truth`) all share one :class:`Physics` (as dm_control's tasks share one
``Physics``); :class:`clothfold.sim.SimRobot` is the facade over them.

Robustness: a NaN, a MuJoCo bad-acceleration warning or a cloth vertex faster than
``SimConfig.max_speed`` raises :class:`SimFault` inside the simulator; :meth:`Physics.guard`
turns it into :attr:`Physics.fault` at the public boundary, so no exception from the simulator
reaches the caller. :class:`Unreachable` is a motion that could not be planned.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import mujoco
import numpy as np
from numpy.typing import NDArray

from clothfold._validation import check_positive
from clothfold.errors import InvalidInputError
from clothfold.interface import ARMS, Arm
from clothfold.transforms import make_pose

from .grasp import ClosingRegionContents, GraspSlots
from .kinematics import PR2Kinematics
from .scene import Scene, SceneIds, SimConfig, build_scene

__all__ = ["ArmState", "Physics", "SimFault", "Unreachable", "check_arm", "quat"]


class SimFault(Exception):
    """The simulation became invalid (caught at every public method of the robot)."""


class Unreachable(Exception):
    """A motion could not be planned (IK failed or too long)."""


def quat(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """(4,) ``wxyz`` quaternion of a (3, 3) rotation (``mujoco.mju_mat2Quat``)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).reshape(-1))
    return q


def check_arm(arm: Any) -> Arm:
    """``arm`` if it is ``"left"`` or ``"right"``, else :class:`InvalidInputError`."""
    if arm not in ARMS:
        raise InvalidInputError(f"arm: expected one of {list(ARMS)}, got {arm!r}")
    return cast(Arm, str(arm))


@dataclass
class ArmState:
    """What the simulator knows about one arm."""

    q: NDArray[np.float64]
    """(7,) joint configuration at the end of the last motion [rad]."""
    opening: float
    """Current finger opening [m]."""
    closed: bool = False
    """Whether the gripper closed on something (or on nothing) and has not opened since."""
    sensed: float = 0.0
    """Sensed opening after closing [m] (0 when open or closed on nothing)."""
    contents: ClosingRegionContents | None = None
    """What the last closing found between the pads (ground truth)."""


class Physics:
    """The compiled scene, its ``MjData`` and everything that steps it.

    Parameters
    ----------
    config : SimConfig
        The scene variant.
    kinematics : PR2Kinematics
        The robot kinematics.

    Attributes
    ----------
    config : SimConfig
        May be replaced between calls (the skills read it on every call).
    scene, model, data, kinematics, ids
        The compiled scene, ``scene.model``, its ``MjData``, the kinematics and
        ``scene.ids``.
    faces : (F, 3) ndarray of int64
        The shirt's triangles.
    slots : dict
        Arm -> :class:`~clothfold.sim.grasp.GraspSlots`.
    arms : dict
        Arm -> :class:`ArmState`.
    rng : numpy.random.Generator
        The episode's generator (IK restarts, crumpling, depth noise); replaced on reset.
    fault : str
        Empty while the simulation is healthy, else why it stopped.
    grasp_truth : dict
        Arm -> ground truth of that arm's latest grasp attempt (cleared on reset).
    t0 : float
        ``data.time`` at the last reset (robot time counts from it) [s].
    warn0 : int
        :meth:`warnings` at the last reset (more is a fault).
    owner : object
        What the step callbacks receive (the :class:`~clothfold.sim.SimRobot`).
    """

    _BAD = (
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADQPOS,
    )

    def __init__(self, config: SimConfig, kinematics: PR2Kinematics) -> None:
        self.config = config
        self.scene: Scene = build_scene(config)
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self.kinematics = kinematics
        ids = self.scene.ids
        self.ids: SceneIds = ids
        self.faces = np.asarray(self.scene.mesh.faces, dtype=np.int64)
        self.nv = len(self.scene.rest_vertices)
        self.slots: dict[str, GraspSlots] = {
            a: GraspSlots(self.model, ids.gripper_body[a], ids.slots[a], ids.vert_body)
            for a in ARMS
        }
        self._pad_contype: dict[str, tuple[Any, Any]] = {
            a: (
                self.model.geom_contype[list(ids.finger_geoms[a])].copy(),
                self.model.geom_conaffinity[list(ids.finger_geoms[a])].copy(),
            )
            for a in ARMS
        }
        self._palm_contype: dict[str, tuple[int, int]] = {
            a: (
                int(self.model.geom_contype[ids.palm_geom[a]]),
                int(self.model.geom_conaffinity[ids.palm_geom[a]]),
            )
            for a in ARMS
        }
        self.rng = np.random.default_rng(0)
        self.fault = ""
        self.t0 = 0.0
        self._step_callbacks: list[list[Any]] = []  # [callback, period in steps, steps to go]
        self.arms: dict[str, ArmState] = {}
        self.grasp_truth: dict[str, dict[str, Any]] = {}
        self.owner: Any = self
        self.warn0 = 0

    @property
    def time(self) -> float:
        """Simulated robot time since the last reset [s]."""
        return float(self.data.time - self.t0)

    # ------------------------------------------------------------------ state set-up

    def park_pose(self, arm: str) -> NDArray[np.float64]:
        """(4, 4) TCP pose of ``arm`` at its home configuration."""
        return self.kinematics.fk(arm, self.kinematics.home_q(arm))

    def init_state(self) -> None:
        """Reset ``MjData``, open and park both grippers, look at the table."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        for a in ARMS:
            self.slots[a].release(d)
            self.set_collisions(a, fingers=True, palm=True)
            self.arms[a] = ArmState(
                q=self.kinematics.home_q(a), opening=self.config.gripper.max_opening
            )
            self.apply_gripper(a, self.park_pose(a), self.arms[a].opening)
            self.update_forearm_camera(a)
        self.look_at(self.table_point())
        mujoco.mj_forward(m, d)
        self.fault = ""
        self.grasp_truth = {}
        self.t0 = float(d.time)
        self.warn0 = self.warnings()

    def warnings(self) -> int:
        """MuJoCo's count of bad-acceleration / velocity / position warnings so far."""
        return sum(int(self.data.warning[w].number) for w in self._BAD)

    def table_point(self) -> NDArray[np.float64]:
        """(3,) centre of the table top [m]."""
        c = np.asarray(self.config.table_center, float)
        return np.array([c[0], c[1], self.config.table_top])

    def set_collisions(self, arm: str, *, fingers: bool, palm: bool) -> None:
        """Switch the finger pads' and the palm's collisions with the cloth on or off."""
        g = list(self.ids.finger_geoms[arm])
        ct, ca = self._pad_contype[arm]
        self.model.geom_contype[g] = ct if fingers else 0
        self.model.geom_conaffinity[g] = ca if fingers else 0
        p = self.ids.palm_geom[arm]
        self.model.geom_contype[p] = self._palm_contype[arm][0] if palm else 0
        self.model.geom_conaffinity[p] = self._palm_contype[arm][1] if palm else 0

    # ------------------------------------------------------------------ mocap bodies

    def apply_gripper(self, arm: str, T: NDArray[np.float64], opening: float) -> None:
        """Place the gripper of ``arm`` at TCP pose ``T`` (4, 4), fingers ``opening`` [m] apart."""
        d, ids, g = self.data, self.ids, self.config.gripper
        R, p = T[:3, :3], T[:3, 3]
        q = quat(R)
        d.mocap_pos[ids.gripper_mocap[arm]] = p
        d.mocap_quat[ids.gripper_mocap[arm]] = q
        off = opening / 2 + g.finger_thickness / 2
        for k, sign in zip(ids.finger_mocap[arm], (1.0, -1.0), strict=True):
            d.mocap_pos[k] = p + R @ np.array([-g.finger_length / 2, sign * off, 0.0])
            d.mocap_quat[k] = q

    def update_forearm_camera(self, arm: str) -> None:
        """Move the forearm camera of ``arm`` to where the arm's joints put it."""
        T = self.kinematics.forearm_camera_pose(arm, self.arms[arm].q)
        self.data.mocap_pos[self.ids.forearm_mocap[arm]] = T[:3, 3]
        self.data.mocap_quat[self.ids.forearm_mocap[arm]] = quat(T[:3, :3])

    def look_at(self, point: NDArray[np.float64]) -> None:
        """Pan and tilt the head so that its camera looks at ``point`` (3,) [m]."""
        cam = self.config.head_camera
        pan, tilt = self.kinematics.look_at(point, camera=cam)
        T = self.kinematics.head_camera_pose(pan, tilt, camera=cam)
        self.data.mocap_pos[self.ids.head_mocap] = T[:3, 3]
        self.data.mocap_quat[self.ids.head_mocap] = quat(T[:3, :3])

    def gripper_pose(self, arm: Any) -> NDArray[np.float64]:
        """(4, 4) current TCP pose of ``arm`` (world)."""
        a = check_arm(arm)
        i = self.ids.gripper_mocap[a]
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, self.data.mocap_quat[i])
        return make_pose(R.reshape(3, 3), self.data.mocap_pos[i])

    def vertices(self) -> NDArray[np.float64]:
        """(V, 3) current cloth vertex positions (rest position + slide-joint displacement)."""
        return self.scene.rest_vertices + self.data.qpos[self.ids.vert_qpos]

    # ------------------------------------------------------------------ stepping

    def check(self) -> None:
        """Raise :class:`SimFault` if the cloth state is NaN, too fast, or MuJoCo warned."""
        d = self.data
        qv = d.qvel[self.ids.vert_dof]
        x = d.flexvert_xpos
        if not (np.all(np.isfinite(qv)) and np.all(np.isfinite(x))):
            raise SimFault("simulation unstable: NaN in the cloth state")
        vmax = float(np.max(np.abs(qv))) if qv.size else 0.0
        if vmax > self.config.max_speed:
            raise SimFault(f"simulation unstable: cloth speed {vmax:.1f} m/s")
        if self.warnings() > self.warn0:
            raise SimFault("simulation unstable: MuJoCo reported NaN / huge values (auto-reset)")

    def run(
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
                self.apply_gripper(a, poses[i], float(openings[i]))
            mujoco.mj_step(m, d)
            if self._step_callbacks:
                self._tick()
            if (i + 1) % check_every == 0:
                self.check()
        self.check()

    def _tick(self) -> None:
        for entry in self._step_callbacks:
            entry[2] -= 1
            if entry[2] <= 0:
                entry[2] = entry[1]
                entry[0](self.owner)

    def add_step_callback(self, callback: Callable[[Any], Any], period: float) -> None:
        """Call ``callback(owner)`` every ``period`` seconds of simulated time."""
        if not callable(callback):
            raise InvalidInputError(f"callback: expected a callable, got {type(callback).__name__}")
        n = max(1, round(check_positive(period, "period") / self.config.timestep))
        self._step_callbacks.append([callback, n, n])

    def remove_step_callback(self, callback: Callable[[Any], Any]) -> None:
        """Stop calling ``callback`` (no error if it was not registered)."""
        self._step_callbacks = [e for e in self._step_callbacks if e[0] is not callback]

    def step(self, duration: float) -> None:
        """Let the simulation run for ``duration`` [s] with the grippers still."""
        t = check_positive(duration, "duration")
        if self.fault:
            return
        try:
            self.run(int(np.ceil(t / self.config.timestep)))
        except SimFault as exc:
            self.fault = str(exc)

    def settle(
        self,
        max_time: float,
        *,
        min_time: float = 0.0,
        speed: float = 0.05,
        rms_window: float | None = None,
    ) -> float:
        """Let the cloth come to rest; returns the time run [s].

        Runs in chunks of 25 steps for at least ``min_time`` and at most ``max_time`` [s]. With
        ``rms_window=None`` it ends at the first check where every cloth vertex is slower than
        ``speed`` [m/s] (a shirt lying on the table). With a window [s] it ends once the RMS
        vertex speed has stayed below ``speed`` at every check for that long: a hanging,
        swinging shirt is slow only briefly at the turning points of its swing, so an instant
        criterion would end there.
        """
        dt = self.config.timestep
        chunk = 25
        t = 0.0
        calm = 0.0
        vel = self.ids.vert_dof
        while t < max_time - 1e-12:
            self.run(chunk)
            t += chunk * dt
            v = self.data.qvel[vel]
            if rms_window is None:
                if t >= min_time and np.max(np.abs(v)) < speed:
                    break
                continue
            calm = calm + chunk * dt if np.sqrt(np.mean(np.sum(v * v, axis=-1))) < speed else 0.0
            if t >= min_time and calm >= rms_window - 1e-12:
                break
        return t

    def settle_hanging(self) -> float:
        """Settle the hanging shirt: :meth:`settle` with the ``SimConfig.hang_settle_*`` limits.

        At least 0.2 s, at most ``hang_settle_time``; ends once the RMS vertex speed has been
        below ``hang_settle_speed`` for 0.2 s.
        """
        cfg = self.config
        return self.settle(
            cfg.hang_settle_time, min_time=0.2, speed=cfg.hang_settle_speed, rms_window=0.2
        )

    def guard(self, failure: Any, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)``, or ``failure`` after a fault (now or before) or an unreachable motion."""
        if self.fault:
            return failure
        try:
            return fn(*args)
        except SimFault as exc:
            self.fault = str(exc)
            return failure
        except Unreachable:
            return failure
