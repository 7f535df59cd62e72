"""Rotation conversions through MuJoCo's own routines (quaternions are wxyz, as MuJoCo)."""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray


def quat_to_mat(q: ArrayLike) -> NDArray[np.float64]:
    """(3, 3) rotation of a (4,) wxyz unit quaternion (``mju_quat2Mat``)."""
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, dtype=np.float64))
    return out.reshape(3, 3)


def mat_to_quat(R: ArrayLike) -> NDArray[np.float64]:
    """(4,) wxyz unit quaternion of a (3, 3) rotation (``mju_mat2Quat``)."""
    out = np.zeros(4)
    mujoco.mju_mat2Quat(out, np.ascontiguousarray(R, dtype=np.float64).reshape(9))
    return out


def rotation_error(R_target: NDArray[np.float64], R: NDArray[np.float64]) -> NDArray[np.float64]:
    """(3,) rotation vector [rad] of ``R_target @ R.T`` (from ``R`` to ``R_target``, in world)."""
    q = mat_to_quat(R_target @ R.T)
    v = np.zeros(3)
    mujoco.mju_quat2Vel(v, q, 1.0)
    return v
