"""MuJoCo backend of clothfold: a flex T-shirt, a table and a PR2-like bimanual robot.

This is the only package of clothfold that imports :mod:`mujoco`. It sets ``MUJOCO_GL=egl``
(headless rendering) unless the user chose another backend before importing it. MuJoCo picks
its GL backend when it is first imported, so import :mod:`clothfold.sim` before :mod:`mujoco`
(or set ``MUJOCO_GL=egl`` in the environment); otherwise rendering on a machine without a
display fails.

Public names: :class:`SimRobot` (implements :class:`clothfold.interface.Robot`, plus
``reset(seed)`` and ``truth()``), :class:`SimConfig` (scene variants) and
:func:`run_episode` (one folding episode end to end, returning its record).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from .backend import SimRobot
from .episode import run_episode
from .scene import SimConfig

__all__ = ["SimRobot", "SimConfig", "run_episode"]
