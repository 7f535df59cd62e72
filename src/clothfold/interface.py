"""The small robot interface that the folding procedure talks to.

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

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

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


@dataclass(frozen=True, eq=False, init=False)
class View:
    """One camera image of the scene, with the camera and gripper poses it was taken at.

    The gripper poses are stored once, in :attr:`gripper_poses`; :attr:`gripper_pose` is the pose
    of the gripper named by :attr:`arm` (the one holding the shirt during a scan, the one whose
    frame the view is read in during verification). A view carries no ground truth: evaluation
    gets it from the simulator (``clothfold.sim.SimRobot.truth``, ``clothfold.sim.TruthRecorder``).

    Parameters
    ----------
    rgb, depth, mask, intrinsics, camera_pose
        As the attributes.
    gripper_pose : (4, 4) array_like of float, optional
        TCP pose (world) of the gripper of ``arm``; stored as ``gripper_poses[arm]``. Needs
        ``arm``.
    arm : {"left", "right"}, optional
        The arm whose gripper ``gripper_pose`` is.
    gripper_poses : mapping of arm to (4, 4) array_like, optional
        TCP pose of every gripper that holds cloth (both during verification).
    camera : str
        Which camera took the image.
    shadows : bool
        Whether the image was rendered with cast shadows.

    Raises
    ------
    InvalidInputError
        If ``gripper_pose`` is given without ``arm``, or ``arm`` is not an arm.
    """

    rgb: NDArray[np.uint8]
    """(H, W, 3) RGB image."""
    depth: NDArray[np.float32] | NDArray[np.float64]
    """(H, W) metric depth along the optical axis [m] (uint16: [mm]); ``nan`` or 0 where invalid."""
    mask: NDArray[np.bool_]
    """(H, W) cloth pixels."""
    intrinsics: NDArray[np.float64]
    """(3, 3) pinhole matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` [px]."""
    camera_pose: NDArray[np.float64]
    """(4, 4) camera-to-world transform (camera looks along its -z)."""
    gripper_poses: Mapping[Arm, NDArray[np.float64]]
    """(4, 4) TCP pose (world) of every gripper that holds cloth, by arm."""
    arm: Arm | None
    """The arm whose gripper :attr:`gripper_pose` is (the holding arm during a scan)."""
    camera: str
    """Which camera took the image."""
    shadows: bool
    """Whether the image was rendered / lit with cast shadows (fold detection needs them)."""

    def __init__(
        self,
        rgb: NDArray[np.uint8],
        depth: NDArray[np.float32] | NDArray[np.float64],
        mask: NDArray[np.bool_],
        intrinsics: NDArray[np.float64],
        camera_pose: NDArray[np.float64],
        gripper_pose: NDArray[np.float64] | None = None,
        arm: Arm | None = None,
        gripper_poses: Mapping[Arm, NDArray[np.float64]] | None = None,
        camera: str = "head",
        shadows: bool = False,
    ) -> None:
        if arm is not None and arm not in ARMS:
            from .errors import InvalidInputError

            raise InvalidInputError(f"arm: expected one of {list(ARMS)} or None, got {arm!r}")
        poses: dict[Arm, NDArray[np.float64]] = dict(gripper_poses or {})
        if gripper_pose is not None:
            if arm is None:
                from .errors import InvalidInputError

                raise InvalidInputError(
                    "arm: expected the arm whose gripper is at gripper_pose, got None"
                )
            poses[arm] = gripper_pose
        object.__setattr__(self, "rgb", rgb)
        object.__setattr__(self, "depth", depth)
        object.__setattr__(self, "mask", mask)
        object.__setattr__(self, "intrinsics", intrinsics)
        object.__setattr__(self, "camera_pose", camera_pose)
        object.__setattr__(self, "gripper_poses", poses)
        object.__setattr__(self, "arm", arm)
        object.__setattr__(self, "camera", camera)
        object.__setattr__(self, "shadows", shadows)

    @property
    def gripper_pose(self) -> NDArray[np.float64]:
        """(4, 4) TCP pose (world) of the gripper of :attr:`arm` when the image was taken.

        ``gripper_poses[arm]``; the identity when no arm is named or its pose is not recorded
        (a view taken while no gripper holds cloth).
        """
        if self.arm is None or self.arm not in self.gripper_poses:
            return np.eye(4)
        return self.gripper_poses[self.arm]


@dataclass(frozen=True)
class GraspOutcome:
    """The result of one grasp attempt, as the robot senses it.

    ``success`` is what the robot senses (something between the pads, the gripper stopped short of
    closing). The simulator's ground truth of the attempt (vertices held, layers) is not here:
    evaluation reads it from ``clothfold.sim.SimRobot.truth()["grasp"]``.
    """

    success: bool
    """Sensed success."""
    opening: float = float("nan")
    """Sensed gripper opening after closing [m]."""
    reason: str = ""
    """Why it failed ("unreachable", "nothing between the pads", "simulation unstable", ...)."""
    duration: float = 0.0
    """Robot time the attempt took [s]."""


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
