"""Independent reference computations for the grasping tests (simple per-pose loops)."""

from __future__ import annotations

import numpy as np

from clothfold.grasping import GripperModel


def brute_box_counts(points, position, rotation, opening, gripper=None):
    """Counts per box for one pose, written directly from the box definitions (one pose)."""
    g = gripper or GripperModel()
    L, t, h = g.finger_length, g.finger_thickness, g.finger_height
    local = (np.asarray(points) - position) @ np.asarray(rotation)
    x, y, z = local.T
    in_len = (x >= -L) & (x <= 0.0) & (np.abs(z) <= h / 2)
    left = in_len & (y >= opening / 2) & (y <= opening / 2 + t)
    right = in_len & (y <= -opening / 2) & (y >= -opening / 2 - t)
    space = in_len & (np.abs(y) <= opening / 2)
    palm = (
        (x >= -L - g.palm_depth)
        & (x <= -L)
        & (np.abs(y) <= g.palm_width_m / 2)
        & (np.abs(z) <= g.palm_height / 2)
    )
    return {
        "left_finger": int(left.sum()),
        "right_finger": int(right.sum()),
        "palm": int(palm.sum()),
        "space": int(space.sum()),
    }


def random_rotation(rng):
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def random_transform(rng, scale=0.5):
    T = np.eye(4)
    T[:3, :3] = random_rotation(rng)
    T[:3, 3] = rng.uniform(-scale, scale, 3)
    return T
