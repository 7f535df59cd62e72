"""Which planned pose the free arm reaches, turning the held shirt if that helps (Sec. III-B)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from clothfold.errors import InvalidInputError
from clothfold.interface import Arm, PoseLike, Robot
from clothfold.transforms import make_pose, rotate_about_z

__all__ = ["WorldPose", "rotate_pose_about_z", "first_reachable_pose"]

rotate_pose_about_z = rotate_about_z
"""(4, 4) pose turned by ``angle`` about the vertical axis through ``centre`` (world); the same
function as :func:`clothfold.transforms.rotate_about_z`."""


@dataclass
class WorldPose:
    """A planned gripper pose in the world frame (a :class:`~clothfold.interface.PoseLike`)."""

    position: NDArray[np.float64]
    """(3,) TCP position, world frame [m]."""
    rotation: NDArray[np.float64]
    """(3, 3) gripper axes as columns, world frame."""
    opening: float
    """Finger opening before closing [m]."""
    source: Any = None
    """The planned pose (holding gripper frame) this one was made from."""


def first_reachable_pose(
    robot: Robot,
    arm: Arm,
    poses: Sequence[PoseLike],
    gripper_pose: NDArray[np.float64],
    *,
    turn_angles: Sequence[float] = (),
    max_poses: int | None = None,
) -> tuple[WorldPose | None, float]:
    """The first pose (best first) that ``arm`` reaches, as is or after turning the held shirt.

    Sec. III-B step 6: "The T-shirt may be rotated by the holding gripper such that the other
    grasping gripper can reach the computed pose." Every pose is tried unturned first, then
    turned about the vertical axis through the holding gripper by each of ``turn_angles`` in
    turn.

    Parameters
    ----------
    robot : Robot
        Answers :meth:`~clothfold.interface.Robot.reachable`.
    arm : {"left", "right"}
        The free arm that is to grasp.
    poses : sequence of PoseLike
        Candidate poses in the holding gripper's frame, best first.
    gripper_pose : (4, 4) ndarray of float
        World pose of the holding gripper (``T_world_gripper``).
    turn_angles : sequence of float
        Turns [rad] of the held shirt to try when no pose is reachable unturned.
    max_poses : int, optional
        Check only the first ``max_poses`` poses (``None``: all). Every check is an inverse
        kinematics problem, and sampled poses come in many near-duplicates.

    Returns
    -------
    (pose, angle)
        The reachable pose in the world frame and the turn [rad] it needs, or ``(None, 0.0)``.
    """
    if max_poses is not None:
        if isinstance(max_poses, bool) or not isinstance(max_poses, int | np.integer):
            raise InvalidInputError(
                f"max_poses: expected an integer >= 1 or None, got {max_poses!r}"
            )
        if max_poses < 1:
            raise InvalidInputError(f"max_poses: expected an integer >= 1 or None, got {max_poses}")
        poses = list(poses)[: int(max_poses)]
    T_world_gripper = np.asarray(gripper_pose, dtype=float)
    world = [
        (
            T_world_gripper
            @ make_pose(np.asarray(p.rotation, dtype=float), np.asarray(p.position, dtype=float)),
            float(p.opening),
            p,
        )
        for p in poses
    ]
    for angle in (0.0, *turn_angles):
        for T, opening, src in world:
            Tr = T if angle == 0.0 else rotate_about_z(T, T_world_gripper[:3, 3], angle)
            cand = WorldPose(Tr[:3, 3].copy(), Tr[:3, :3].copy(), opening, src)
            if robot.reachable(arm, cand):
                return cand, float(angle)
    return None, 0.0
