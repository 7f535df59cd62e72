"""Kinematics of the PR2-like robot, in three parts (as mink splits IK).

The paper's robot is a stock PR2 (Sec. III-A); here it is a standalone, purely kinematic MuJoCo
model (``assets/pr2.xml``) with Python on top:

* :mod:`.model`: :class:`PR2Model`, the model with its joint and speed limits, the home poses
  (the MJCF keyframe ``home``), forward kinematics (TCP, link poses, link visuals) and camera
  poses (head cameras, :meth:`~PR2Model.look_at`, forearm cameras);
* :mod:`.ik`: :class:`IKSolver`, damped-least-squares IK with random restarts from an explicit
  ``rng``, and the coarse arm-versus-body collision check that rejects IK solutions;
* :mod:`.timing`: :class:`MotionPlan` and :class:`MotionPlanner`, rest-to-rest quintic
  joint-space motions timed by the joint speed limits;
* :class:`PR2Kinematics`: the three in one object, the interface the simulator uses.

Frames: world z up, base at the origin facing +x. TCP frame as :mod:`clothfold.interface`
(x approach, y closing, z finger height); cameras look along their -z (MuJoCo / OpenGL).
"""

from __future__ import annotations

from .ik import IKResult, IKSolver
from .model import (
    ARM_JOINTS,
    ARM_LINKS,
    ARMS,
    BODY_LINKS,
    CONTINUOUS_JOINTS,
    HEAD_CAMERAS,
    HOME_KEYFRAME,
    LinkVisual,
    PR2Model,
    pr2_model_path,
)
from .pr2 import PR2Kinematics
from .timing import QUINTIC_PEAK_VELOCITY, MotionPlan, MotionPlanner

__all__ = [
    "ARMS",
    "ARM_JOINTS",
    "ARM_LINKS",
    "BODY_LINKS",
    "CONTINUOUS_JOINTS",
    "HEAD_CAMERAS",
    "HOME_KEYFRAME",
    "QUINTIC_PEAK_VELOCITY",
    "IKResult",
    "IKSolver",
    "LinkVisual",
    "MotionPlan",
    "MotionPlanner",
    "PR2Kinematics",
    "PR2Model",
    "pr2_model_path",
]
