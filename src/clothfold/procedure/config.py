"""Limits and settings of one folding episode (paper Fig. 1, Sec. III-B)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clothfold._validation import check_positive
from clothfold.errors import InvalidInputError
from clothfold.estimation import DEFAULT_SHOULDER_TOLERANCE

__all__ = ["ProcedureConfig"]


@dataclass(frozen=True)
class ProcedureConfig:
    """Limits and settings of one folding episode.

    The limits (grasp budget, time limits, attempt counts) are extensions: the paper ran until
    the shirt was folded. ``reobserve``, ``keep_shoulder`` and ``target_tolerance`` are
    extensions of the paper's loop, on by default; ``docs/procedure.md`` says why.
    """

    n_views: int = 8
    """Stops of the 360° scan (Sec. IV-B)."""
    max_grasps: int = 20
    """Grasp budget per episode (the paper's worst run needed 15, Sec. VII-B)."""
    max_robot_time: float = 3600.0
    """Robot-time limit per episode [s]."""
    max_wall_time: float = 3600.0
    """Wall-clock limit per episode [s]."""
    max_candidates: int = 8
    """Grasp points tried per cycle before rescanning (Sec. III-B step 5)."""
    max_pickups: int = 3
    """Pick-up attempts (first one and after drops)."""
    max_verifications: int = 3
    """Verification attempts before giving up."""
    max_failed_scans: int = 3
    """Consecutive scans without an estimate before giving up."""
    max_idle_cycles: int = 3
    """Consecutive scan cycles without any reachable valid pose before giving up."""
    shoulder_tolerance: float = DEFAULT_SHOULDER_TOLERANCE
    """Geodesic distance [m] within which a held vertex counts as a shoulder."""
    turn_angles: tuple[float, ...] = (np.pi / 2, -np.pi / 2, np.pi)
    """Turns of the held shirt tried when a pose is out of reach (Sec. III-B step 6) [rad]."""
    max_reach_checks: int = 25
    """Best-ranked poses of a grasp point whose reachability is checked, per turn (each check
    is an inverse-kinematics problem; see :func:`~clothfold.procedure.first_reachable_pose`)."""
    reobserve: bool = True
    """Plan each grasp on what the camera sees now rather than on the cloud registered from all
    scan stops (an extension). The grasp point is planned on the scan's last stop (the shirt as
    it hangs when the grasp starts) when that view sees the point's marker or has cloud around
    its fused position; otherwise the held shirt is first turned so that the point faces the
    camera and looked at again (a one-stop ``robot.scan(arm, 1)``); a point still neither seen
    nor covered is skipped (the step records ``located="lost"``). After a turn for reach
    (Sec. III-B step 6) the point is looked at and planned again. ``False``: the paper's single
    plan on the scan's observation."""
    fresh_radius: float = 0.03
    """``reobserve``: the last view "covers" a point with ``fresh_min_points`` cloud points
    within this distance of it [m]."""
    fresh_min_points: int = 10
    """``reobserve``: see ``fresh_radius``."""
    face_min_angle: float = np.deg2rad(20.0)
    """``reobserve``: smaller turns towards the camera are not worth a new look [rad]."""
    keep_shoulder: bool = True
    """When the holding gripper is believed at a shoulder and the new grasp is not believed at
    the other one, release the *new* grasp instead, keep the shoulder, and do not try that point
    again while the same gripper holds the shirt (an extension). ``False``: the paper, which
    releases the other gripper after every successful grasp."""
    target_tolerance: float = 0.15
    """While one gripper is believed at a shoulder, a successful grasp *aimed* within this
    geodesic distance [m] of the other shoulder goes to verification (Sec. III-B step 7), which
    estimates both held points and decides (an extension: a grasp holds a patch around its aim,
    so the aim alone says too little; the paper's test is the aim at the shoulder)."""

    def __post_init__(self) -> None:
        for name in (
            "n_views",
            "max_grasps",
            "max_candidates",
            "max_pickups",
            "fresh_min_points",
            "max_reach_checks",
        ):
            if int(getattr(self, name)) < 1:
                raise InvalidInputError(
                    f"{name}: expected an integer >= 1, got {getattr(self, name)}"
                )
        for name in (
            "max_robot_time",
            "max_wall_time",
            "shoulder_tolerance",
            "fresh_radius",
            "target_tolerance",
        ):
            check_positive(getattr(self, name), name)
