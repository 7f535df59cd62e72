"""Skill: pick the shirt up at its highest point and lift it to the scan pose (Sec. III-B step 1).

The highest cloth point comes from the head camera's depth image and mask; the gripper comes from
above, its yaw and depth chosen on the sensed cloud with the gripper box model of Sec. VI-B (no
points in the finger / palm boxes, most points between the fingers). How the paper grasps the
highest point is not stated; this is a clothfold choice. Extension: when the highest point is out
of reach (IK) or the grasp misses, the next highest points (at least 5 cm apart, up to
``SimConfig.pickup_candidates``) are tried.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from clothfold.grasping.gripper import GripperModel, count_points_in_boxes
from clothfold.interface import ARMS, Arm
from clothfold.transforms import frame_from_axes

from .cameras import Frame
from .hands import Hands
from .motion import Motion
from .physics import Physics, Unreachable
from .scan import scan_rotation
from .views import Cameras

__all__ = ["PickUp"]

_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class _Pose:
    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    opening: float


def cloud(frame: Frame) -> NDArray[np.float64]:
    """(N, 3) cloth points of a frame (from depth and mask), world [m]."""
    K, T = frame.intrinsics, frame.camera_pose
    v, u = np.nonzero(frame.mask & np.isfinite(frame.depth))
    z = frame.depth[v, u]
    pc = np.stack([(u - K[0, 2]) * z / K[0, 0], -(v - K[1, 2]) * z / K[1, 1], -z], axis=1)
    return pc @ T[:3, :3].T + T[:3, 3]


MAX_PICKUP_POINTS = 40
"""Most distinct candidate points (5 cm apart) a pick-up looks at, reachable or not."""


class PickUp:
    """The pick-up skill.

    Parameters
    ----------
    physics, motion, hands, cameras
        The simulator's layers.
    """

    def __init__(self, physics: Physics, motion: Motion, hands: Hands, cameras: Cameras) -> None:
        self.p = physics
        self.motion = motion
        self.hands = hands
        self.cameras = cameras

    def __call__(self) -> Arm | None:
        """Pick the shirt up; the arm that holds it, or ``None`` (a fault is recorded)."""
        return self.p.guard(None, self._pick_up)

    def _pick_up(self) -> Arm | None:
        ph = self.p
        cfg = ph.config
        for a in ARMS:
            if ph.arms[a].closed:
                self.hands.open_and_retreat(a)
        ph.look_at(ph.table_point())
        frame = self.cameras.head_frame()
        pts = cloud(frame)
        if len(pts) < 10:
            return None
        tried = 0
        rejected: list[NDArray[np.float64]] = []
        for i in np.argsort(-pts[:, 2], kind="stable"):
            top = pts[i]
            if any(np.linalg.norm(top[:2] - r[:2]) < 0.05 for r in rejected):
                continue
            if tried >= cfg.pickup_candidates or len(rejected) >= MAX_PICKUP_POINTS:
                break
            rejected.append(top)
            arm, attempted = self._pick_at(top, pts)
            if arm is not None or ph.fault:
                return arm
            # a point no arm can reach costs no attempt: the highest *reachable* point is next
            tried += int(attempted)
        return None

    def poses(
        self, top: NDArray[np.float64], pts: NDArray[np.float64]
    ) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Top-down grasp poses at ``top``, best first, from the gripper box model (Sec. VI-B).

        Candidate yaws and depths below the point are scored on the sensed cloud as the paper
        scores grasp poses: no points in the finger and palm boxes, as many as possible in the
        space box between the fingers.
        """
        cfg = self.p.config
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
                Rs.append(frame_from_axes(-_UP, [np.cos(yaw), np.sin(yaw), 0.0]))
                ps.append([top[0], top[1], z])
        P, R = np.array(ps), np.array(Rs)
        centres, half = model.box_arrays(g.max_opening)
        local = pts[np.linalg.norm(pts - top, axis=1) < 0.25]
        counts = count_points_in_boxes(local, P, R, centres, half)
        collide = counts[:, :3].sum(axis=1)
        space = counts[:, 3]
        order = np.lexsort((np.arange(len(P)), -space, collide))
        return [(P[i], R[i]) for i in order if space[i] > 0][:4]

    def _pick_at(
        self, top: NDArray[np.float64], pts: NDArray[np.float64]
    ) -> tuple[Arm | None, bool]:
        """Grasp from above at the sensed point ``top``.

        Returns the arm holding the shirt (``None`` if missed or unreachable) and whether any
        grasp was attempted (False when no pose there is reachable).
        """
        cfg = self.p.config
        order: tuple[Arm, Arm] = ("left", "right") if top[1] >= 0 else ("right", "left")
        attempts = 0
        for p, R in self.poses(top, pts):
            for a in order:
                pose = _Pose(p, R, cfg.gripper.max_opening)
                if not self.hands.reachable(a, pose):
                    continue
                out = self.hands.grasp(a, pose)
                attempts += 1
                if self.p.fault:
                    return None, True
                if out.success:
                    try:
                        self._lift_to_scan(a)
                    except Unreachable:
                        pass
                    return a, True
                break  # the same pose with the other arm would meet the same cloth
            if attempts >= cfg.pickup_attempts:
                break
        return None, attempts > 0

    def _lift_to_scan(self, a: str) -> None:
        """Lift straight up, then go to the scan pose (gripper pointing up).

        A lower lift and a direct move are tried when the first is out of reach.
        """
        ph = self.p
        cfg = ph.config
        T = ph.gripper_pose(a)
        scan_p = np.asarray(cfg.scan_position, float)
        R_scan = scan_rotation(ph, a)
        plan = None
        for lift in (cfg.lift_height, 0.5 * cfg.lift_height, 0.0):
            via = [(T[:3, 3] + np.array([0.0, 0.0, lift]), T[:3, :3])] if lift > 0 else None
            try:
                plan = self.motion.plan(a, scan_p, R_scan, via=via, roll_symmetric=True)
                break
            except Unreachable:
                continue
        if plan is None:
            raise Unreachable("unreachable")
        self.motion.execute({a: plan})
        ph.settle_hanging()
