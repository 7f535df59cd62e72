"""MuJoCo backend of clothfold: a flex T-shirt, a table and a PR2-like bimanual robot.

This is the only package of clothfold that imports :mod:`mujoco`. It sets ``MUJOCO_GL=egl``
(headless rendering) unless the user chose another backend before importing it. MuJoCo picks
its GL backend when it is first imported, so import :mod:`clothfold.sim` before :mod:`mujoco`
(or set ``MUJOCO_GL=egl`` in the environment); otherwise rendering on a machine without a
display fails.

Public names: :class:`SimRobot` (implements :class:`clothfold.interface.Robot`, plus
``reset(seed)``, ``truth()`` and ``add_truth_observer``), :class:`SimConfig` (scene variants, in
the parts :class:`SceneConfig`, :class:`CameraConfig` and :class:`SkillConfig`),
:class:`TruthRecorder` (the ground truth of every captured view, for evaluation),
:class:`SimState` (a saved simulator state: ``SimRobot.save_state`` / ``load_state`` continue
bit-identically) and :func:`run_episode` (one folding episode end to end, returning its record).

Layout: :mod:`~clothfold.sim.backend` (the :class:`SimRobot` facade) over
:mod:`~clothfold.sim.physics`, :mod:`~clothfold.sim.motion`, :mod:`~clothfold.sim.hands`,
:mod:`~clothfold.sim.reset`, the skills :mod:`~clothfold.sim.pickup`,
:mod:`~clothfold.sim.scan`, :mod:`~clothfold.sim.verification` and :mod:`~clothfold.sim.fold`,
:mod:`~clothfold.sim.views`, :mod:`~clothfold.sim.truth` and :mod:`~clothfold.sim.state`; the
scene in
:mod:`~clothfold.sim.scene` and :mod:`~clothfold.sim.config`.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from .backend import SimRobot
from .config import CameraConfig, SceneConfig, SimConfig, SkillConfig
from .episode import run_episode
from .state import SimState
from .truth import TruthRecorder

__all__ = [
    "SimRobot",
    "SimConfig",
    "SceneConfig",
    "CameraConfig",
    "SkillConfig",
    "TruthRecorder",
    "SimState",
    "run_episode",
]
