"""The small robot interface that the folding procedure talks to (DESIGN.md, "The robot interface").

The procedure (:mod:`clothfold.procedure`) only ever calls a :class:`Robot`, so it runs unchanged on
the MuJoCo backend (:class:`clothfold.sim.SimRobot`), on a scripted fake in the tests, or on a real
robot driver. Everything here is plain data; nothing imports the simulator.

Frames and conventions
----------------------
* World frame: z up, metres.
* Gripper frame (the tool centre point, TCP): origin at the midpoint between the two fingertips;
  ``x`` the approach axis (from the palm towards the fingertips), ``y`` the closing axis,
  ``z = x × y`` the finger-height axis. A pose's ``rotation`` has these three axes as columns.
* Camera frame (OpenGL / MuJoCo): the camera looks along its ``-z`` axis, ``y`` points up in the
  image, ``x`` to the right. ``camera_pose`` maps camera coordinates to world coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

__all__ = ["ARMS", "Arm", "GraspOutcome", "PoseLike", "Robot", "View", "other_arm"]

Arm = Literal["left", "right"]
"""One of the robot's two arms."""

ARMS: tuple[Arm, Arm] = ("left", "right")


def other_arm(arm: Arm) -> Arm:
    """The arm that is not ``arm``."""
    if arm not in ARMS:
        from .errors import InvalidInputError

        raise InvalidInputError(f"arm: expected one of {list(ARMS)}, got {arm!r}")
    return "right" if arm == "left" else "left"


@runtime_checkable
class PoseLike(Protocol):
    """Anything with a gripper pose: :class:`clothfold.grasping.GraspPose` is one."""

    @property
    def position(self) -> NDArray[np.float64]:
        """(3,) TCP position, world frame [m]."""
        ...

    @property
    def rotation(self) -> NDArray[np.float64]:
        """(3, 3) columns: approach, closing and finger-height axes, world frame."""
        ...

    @property
    def opening(self) -> float:
        """Distance between the finger pads before closing [m]."""
        ...


@dataclass(frozen=True, eq=False)
class View:
    """One camera image of the scene, with everything needed to reason about it.

    ``truth`` holds the simulator's ground truth where there is one (e.g. cloth vertex
    positions, the visible marker ids); the algorithms never read it, only evaluation does.
    """

    rgb: NDArray[np.uint8]
    """(H, W, 3) RGB image."""
    depth: NDArray[np.float32] | NDArray[np.float64]
    """(H, W) metric depth along the optical axis [m]; ``nan`` or 0 where invalid."""
    mask: NDArray[np.bool_]
    """(H, W) cloth pixels."""
    intrinsics: NDArray[np.float64]
    """(3, 3) pinhole matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` [px]."""
    camera_pose: NDArray[np.float64]
    """(4, 4) camera-to-world transform (camera looks along its -z)."""
    gripper_pose: NDArray[np.float64]
    """(4, 4) pose of the holding gripper's TCP (world) when the image was taken."""
    arm: Arm | None = None
    """The arm whose gripper ``gripper_pose`` is (the holding arm during a scan)."""
    gripper_poses: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    """(4, 4) TCP pose of every gripper that holds cloth, by arm (both during verification)."""
    camera: str = "head"
    """Which camera took the image."""
    shadows: bool = False
    """Whether the image was rendered / lit with cast shadows (fold detection needs them)."""
    truth: dict[str, Any] = field(default_factory=dict)
    """Ground truth, evaluation only."""


@dataclass(frozen=True)
class GraspOutcome:
    """The result of one grasp attempt.

    ``success`` is what the robot senses (something between the pads, the gripper stopped short of
    closing); ``truth`` is the simulator's ground truth (``held_vertices``, ``n_layers``), kept
    apart for evaluation and for training labels.
    """

    success: bool
    """Sensed success."""
    opening: float = float("nan")
    """Sensed gripper opening after closing [m]."""
    reason: str = ""
    """Why it failed ("unreachable", "nothing between the pads", "simulation unstable", ...)."""
    duration: float = 0.0
    """Robot time the attempt took [s]."""
    truth: dict[str, Any] = field(default_factory=dict)
    """Ground truth, evaluation only."""


@runtime_checkable
class Robot(Protocol):
    """What the folding procedure (paper Fig. 1, Sec. III-B) needs from a robot.

    Failures of the robot (a simulator fault, a dropped shirt) are reported, never raised:
    :attr:`fault` turns non-empty and :meth:`holding` tells which grippers still hold cloth.
    """

    @property
    def fault(self) -> str:
        """Empty while the robot works; otherwise the reason it stopped working."""
        ...

    @property
    def time(self) -> float:
        """Robot (simulated) time elapsed since the start of the episode [s]."""
        ...

    def pick_up_highest_point(self) -> Arm | None:
        """Sec. III-B step 1: grasp the shirt on the table at its highest point and lift it.

        Returns the arm that now holds it, or ``None`` when the pick-up failed.
        """
        ...

    def holding(self, arm: Arm) -> bool:
        """Whether the gripper of ``arm`` senses cloth between its pads."""
        ...

    def scan(self, arm: Arm, n_views: int) -> list[View]:
        """Sec. III-B step 2 / IV-B: turn the shirt held by ``arm`` 360° and capture views.

        The stops are at ``k · 360° / n_views``; ``n_views = 1`` is one stop without a turn: the
        procedure uses it to look at the shirt as it hangs now before grasping
        (``ProcedureConfig.reobserve``).
        """
        ...

    def rotate_held(self, arm: Arm, angle: float) -> None:
        """Turn the holding gripper of ``arm`` by ``angle`` [rad] about the vertical axis."""
        ...

    def reachable(self, arm: Arm, pose: PoseLike) -> bool:
        """Whether ``arm`` can bring its gripper to ``pose`` (world frame)."""
        ...

    def grasp(self, arm: Arm, pose: PoseLike) -> GraspOutcome:
        """Sec. III-B step 6: approach ``pose`` with ``arm``, close, sense success."""
        ...

    def release(self, arm: Arm) -> None:
        """Open the gripper of ``arm`` and move it clear of the cloth."""
        ...

    def present_for_verification(self) -> list[View]:
        """Sec. III-B step 7: with both grippers holding, rotate and capture views."""
        ...

    def fold(self) -> bool:
        """Sec. III-B step 8: the open-loop fold onto the table. Returns whether it ran."""
        ...
