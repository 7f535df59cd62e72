"""Skill: present the shirt held by both grippers for verification (Sec. III-B step 7).

The grippers go to ``SimConfig.verify_position``, side by side (``SimConfig.verify_hold_width``
apart, or the fold's spacing :func:`hold_width`; at most ``SimConfig.verify_width``), pointing
up, and the pair turns about the vertical through its middle by each angle of
``SimConfig.verify_angles``; the head camera captures one view at each; then the grippers return
to the fold's spacing. The paper turns the grippers "to ensure the T-shirt is hanging correctly
between both grippers"; the angles and the spacing are clothfold's.
"""

from __future__ import annotations

import numpy as np

from clothfold.interface import View
from clothfold.transforms import frame_from_axes

from .motion import Motion
from .physics import Physics, Unreachable
from .views import Cameras

__all__ = ["Verification", "hold_width", "verify_hold_width"]

_UP = np.array([0.0, 0.0, 1.0])


def hold_width(physics: Physics) -> float:
    """Gripper spacing for verification and the fold [m].

    ``SimConfig.hold_width``, or the grippers' current horizontal distance, clipped to
    ``[0.08, SimConfig.verify_width]``.
    """
    cfg = physics.config
    if cfg.hold_width is None:
        pl, pr = physics.gripper_pose("left")[:3, 3], physics.gripper_pose("right")[:3, 3]
        want = float(np.linalg.norm((pl - pr)[:2]))
    else:
        want = float(cfg.hold_width)
    return float(np.clip(want, 0.08, cfg.verify_width))


def verify_hold_width(physics: Physics) -> float:
    """Gripper spacing while the shirt is presented for verification [m].

    ``SimConfig.verify_hold_width`` clipped to ``[0.08, SimConfig.verify_width]``, or the fold's
    spacing (:func:`hold_width`) when it is ``None``.
    """
    cfg = physics.config
    if cfg.verify_hold_width is None:
        return hold_width(physics)
    return float(np.clip(float(cfg.verify_hold_width), 0.08, cfg.verify_width))


class Verification:
    """The verification presentation.

    Parameters
    ----------
    physics, motion, cameras
        The simulator's layers.
    """

    def __init__(self, physics: Physics, motion: Motion, cameras: Cameras) -> None:
        self.p = physics
        self.motion = motion
        self.cameras = cameras

    def hold_width(self) -> float:
        """The gripper spacing the fold uses now [m] (:func:`hold_width`)."""
        return hold_width(self.p)

    def present(self) -> list[View]:
        """Spread, turn and capture; the views (fewer when a motion is out of reach)."""
        ph, mo = self.p, self.motion
        cfg = ph.config
        back = hold_width(ph)  # the fold's spacing, where the grippers return
        width = verify_hold_width(ph)
        centre = np.asarray(cfg.verify_position, float)
        R = {
            "left": frame_from_axes(_UP, [1.0, 0.0, 0.0]),
            "right": frame_from_axes(_UP, [1.0, 0.0, 0.0]),
        }
        views = []
        try:
            mo.execute(mo.pair_plans(centre, width, 0.0, R))
            ph.settle_hanging()
            ph.look_at(centre - np.array([0.0, 0.0, cfg.scan_look_below]))
            for ang in cfg.verify_angles:
                mo.execute(mo.pair_plans(centre, width, float(ang), R))
                ph.settle(cfg.verify_settle_time, min_time=cfg.verify_settle_time)
                views.append(self.cameras.view("head", arm="left"))
            mo.execute(mo.pair_plans(centre, back, 0.0, R))
        except Unreachable:
            pass
        return views
