"""Shared helpers of the kinematics tests (tests/sim/test_kinematics_*.py)."""

from __future__ import annotations

import numpy as np

CONTINUOUS = np.array([False, False, False, False, True, False, True])
POINT_DOWN = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # approach = -z
FLIP = np.diag([1.0, -1.0, -1.0])


def random_q(kin, arm, rng):
    lo, hi = kin.joint_limits(arm)
    return rng.uniform(np.where(CONTINUOUS, -np.pi, lo), np.where(CONTINUOUS, np.pi, hi))


def random_free_q(kin, arm, rng):
    """A random configuration within the limits that does not hit the robot's body."""
    while True:
        q = random_q(kin, arm, rng)
        if not kin.collides(arm, q):
            return q


def rot_angle(R):
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))
