"""``SimRobot``: the folding procedure's robot (paper Fig. 1, Sec. III-B) in MuJoCo.

:class:`SimRobot` implements :class:`clothfold.interface.Robot` on the scene of
:mod:`clothfold.sim.scene`, plus :meth:`SimRobot.reset` (a random crumpled shirt on the table,
all randomness from the seed) and :meth:`SimRobot.truth` (the simulator's ground truth, for
evaluation only). It is a facade over the simulator's layers, each shared state in one
:class:`~clothfold.sim.physics.Physics`:

========================================  =================================================
:mod:`~clothfold.sim.physics`             state, stepping, fault checks, step callbacks,
                                          mocap grippers, collisions, grasp slots
:mod:`~clothfold.sim.motion`              planning and execution along the arms' paths
:mod:`~clothfold.sim.hands`               reach, grasp (closing mechanics), release
:mod:`~clothfold.sim.reset`               the crumpled reset
:mod:`~clothfold.sim.pickup`,             the skills of Sec. III-B steps 1, 2, 7 and 8
:mod:`~clothfold.sim.scan`,
:mod:`~clothfold.sim.verification`,
:mod:`~clothfold.sim.fold`
:mod:`~clothfold.sim.views`               capturing views (:mod:`~clothfold.sim.cameras`)
:mod:`~clothfold.sim.truth`               ground truth and its observers
========================================  =================================================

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

import os
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from clothfold._validation import as_array, check_int
from clothfold.errors import InvalidInputError
from clothfold.interface import ARMS, Arm, GraspOutcome, PoseLike, View

from .cameras import CameraRig, DepthNoise
from .fold import Fold
from .hands import Hands
from .kinematics import PR2Kinematics
from .motion import Motion
from .physics import Physics, check_arm
from .pickup import PickUp
from .reset import reset
from .scan import Scan
from .scene import Scene, SimConfig
from .state import SimState, capture_state, restore_state
from .truth import GroundTruth
from .verification import Verification
from .views import Cameras, TruthObserver

__all__ = ["SimRobot"]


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

    Attributes
    ----------
    physics, motion, hands, cameras, ground_truth, pickup, scanning, verification, folding
        The layers (see the module docstring).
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
        kin = PR2Kinematics() if kinematics is None else kinematics
        self.physics = ph = Physics(cfg, kin)
        ph.owner = self
        rig = CameraRig(ph.model, cfg.image_width, cfg.image_height, ph.ids.cloth_render)
        self.ground_truth = GroundTruth(ph, rig)
        self.cameras = Cameras(ph, rig, self.ground_truth)
        self.motion = Motion(ph)
        self.hands = Hands(ph, self.motion)
        self.pickup = PickUp(ph, self.motion, self.hands, self.cameras)
        self.scanning = Scan(ph, self.motion, self.cameras)
        self.verification = Verification(ph, self.motion, self.cameras)
        self.folding = Fold(ph, self.motion, self.cameras)
        ph.init_state()
        if seed is not None:
            self.reset(seed)

    # ------------------------------------------------------------------ state

    @property
    def config(self) -> SimConfig:
        """The scene variant (may be replaced; the skills read it on every call)."""
        return self.physics.config

    @config.setter
    def config(self, value: SimConfig) -> None:
        if not isinstance(value, SimConfig):
            raise InvalidInputError(f"config: expected a SimConfig, got {type(value).__name__}")
        self.physics.config = value

    @property
    def scene(self) -> Scene:
        """The compiled scene."""
        return self.physics.scene

    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model."""
        return self.physics.model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data (read it; writing changes the run)."""
        return self.physics.data

    @property
    def kinematics(self) -> PR2Kinematics:
        """The robot kinematics."""
        return self.physics.kinematics

    @property
    def fault(self) -> str:
        """Empty while the simulation is healthy, else why it stopped."""
        return self.physics.fault

    @property
    def time(self) -> float:
        """Simulated robot time since the last :meth:`reset` [s]."""
        return self.physics.time

    def reset(self, seed: int | None = None) -> None:
        """Drop the shirt onto the table in a random crumpled configuration and let it settle.

        See :mod:`clothfold.sim.reset`; the same seed gives the same shirt.

        Parameters
        ----------
        seed : int, optional
            Seed of the episode's random generator (crumpling and IK restarts).
        """
        reset(self.physics, seed)

    def step(self, duration: float) -> None:
        """Let the simulation run for ``duration`` [s] with the grippers still."""
        self.physics.step(duration)

    def add_step_callback(self, callback: Callable[[Any], Any], period: float) -> None:
        """Call ``callback(robot)`` every ``period`` seconds of simulated time (e.g. video frames).

        The callback must only read the simulation (render, record); it runs between physics
        steps, so anything it changes would change the run.
        """
        self.physics.add_step_callback(callback, period)

    def remove_step_callback(self, callback: Callable[[Any], Any]) -> None:
        """Stop calling ``callback`` (no error if it was not registered)."""
        self.physics.remove_step_callback(callback)

    def save_state(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        name: str = "",
        info: dict[str, Any] | None = None,
    ) -> SimState:
        """The complete simulator state now (:mod:`clothfold.sim.state`), written to ``path``.

        Parameters
        ----------
        path : path-like, optional
            Also write it there (``.npz``, atomically).
        name : str
            What the moment is (e.g. ``"after pickup"``).
        info : dict, optional
            JSON-compatible extras stored with it (seed, step, labels).
        """
        state = capture_state(self.physics, name, info)
        if path is not None:
            state.save(path)
        return state

    def load_state(self, state: SimState | str | os.PathLike[str]) -> None:
        """Continue from a saved state (a :class:`SimState` or a file from :meth:`save_state`).

        The robot must have been built with the same scene (mesh and scene fields of
        :class:`SimConfig`); the run then continues bit-identically to the one that saved it.
        Step callbacks and truth observers stay registered.

        Raises
        ------
        InvalidInputError
            If the state is not a saved state or belongs to another scene.
        """
        if not isinstance(state, SimState):
            state = SimState.load(state)
        restore_state(self.physics, state)

    # ------------------------------------------------------------------ sensing

    def gripper_pose(self, arm: Arm) -> NDArray[np.float64]:
        """(4, 4) current TCP pose of ``arm`` (world)."""
        return self.physics.gripper_pose(arm)

    def holding(self, arm: Arm) -> bool:
        """Whether the gripper of ``arm`` is closed with its opening above the success threshold."""
        return self.hands.holding(arm)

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
        return self.cameras.render_view(camera, shadows=shadows, noise=noise)

    # ------------------------------------------------------------------ ground truth

    def truth(self, *, markers: bool = True) -> dict[str, Any]:
        """The simulator's ground truth (evaluation only, never for the algorithms).

        See :meth:`clothfold.sim.truth.GroundTruth.truth` for the keys; ``markers=False`` skips
        the render that finds the visible markers (the simulation is the same either way).
        """
        return self.ground_truth.truth(markers=markers)

    def marker_positions(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Marker ids (M,) and their current centres on the cloth (M, 3), world [m]."""
        return self.ground_truth.marker_positions()

    def add_truth_observer(self, observer: TruthObserver) -> None:
        """Call ``observer(view, truth)`` at every view captured from now on (evaluation only).

        ``truth`` holds ``cloth_vertices``, ``held_vertices`` and the markers of that view
        (:meth:`clothfold.sim.truth.GroundTruth.visible_markers`); a
        :class:`~clothfold.sim.truth.TruthRecorder` keeps them by view.
        """
        self.cameras.add_truth_observer(observer)

    def remove_truth_observer(self, observer: TruthObserver) -> None:
        """Stop calling ``observer`` (no error if it was not registered)."""
        self.cameras.remove_truth_observer(observer)

    # ------------------------------------------------------------------ the Robot protocol

    def pick_up_highest_point(self) -> Arm | None:
        """Sec. III-B step 1: grasp the shirt at its highest point and lift it to the scan pose.

        See :mod:`clothfold.sim.pickup`. Returns the arm that holds the shirt, or ``None``.
        """
        return self.pickup()

    def scan(self, arm: Arm, n_views: int) -> list[View]:
        """Sec. III-B step 2 / IV-B: turn the shirt held by ``arm`` 360° in ``n_views`` stops.

        See :mod:`clothfold.sim.scan`: per stop a head view, a shadowed head view (if
        ``SimConfig.scan_shadows``) and, while the other arm is free, a forearm view
        (``View.camera`` says which camera). Returns ``[]`` if ``arm`` does not hold the shirt,
        or on a fault.
        """
        a = check_arm(arm)
        n = check_int(n_views, "n_views", 1)
        if not self.holding(a):
            return []
        return self.physics.guard([], self.scanning.scan, a, n)

    def rotate_held(self, arm: Arm, angle: float) -> None:
        """Turn the gripper of ``arm`` by ``angle`` [rad] about the vertical through its TCP."""
        a = check_arm(arm)
        ang = float(as_array(angle, "angle", ()))
        self.physics.guard(None, self.scanning.rotate, a, ang)

    def reachable(self, arm: Arm, pose: PoseLike) -> bool:
        """Whether IK reaches ``pose`` and its pre-grasp pose (10 cm back) with ``arm``."""
        return self.hands.reachable(arm, pose)

    def grasp(self, arm: Arm, pose: PoseLike) -> GraspOutcome:
        """Sec. III-B step 6: pre-grasp 10 cm back, approach, close, pull back a little, sense.

        See :mod:`clothfold.sim.hands`. The attempt's ground truth (vertices held, layers) is in
        ``truth()["grasp"][arm]``, not in the outcome.

        Parameters
        ----------
        arm : {"left", "right"}
            The (free) arm that grasps.
        pose : PoseLike
            Target TCP pose (world) and the opening before closing [m].

        Returns
        -------
        GraspOutcome
            ``success`` as sensed, the sensed ``opening``, ``reason`` on failure and the robot
            time it took.
        """
        return self.hands.grasp(arm, pose)

    def release(self, arm: Arm) -> None:
        """Open the gripper of ``arm`` and move it 10 cm back along its approach axis."""
        self.hands.release(arm)

    def present_for_verification(self) -> list[View]:
        """Sec. III-B step 7: with both grippers holding, spread them, turn the pair, capture.

        See :mod:`clothfold.sim.verification`. Returns ``[]`` unless both grippers hold cloth.
        """
        if not all(self.holding(a) for a in ARMS):
            return []
        return self.physics.guard([], self.verification.present)

    def fold(self) -> bool:
        """Sec. III-B step 8: the open-loop fold (both grippers must hold the shoulders).

        See :mod:`clothfold.sim.fold`. Returns whether the motion ran.
        """
        if not all(self.holding(a) for a in ARMS):
            return False
        return bool(self.physics.guard(False, self.folding.fold))
