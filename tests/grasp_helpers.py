"""Independent reference computations for the grasping tests (simple per-pose loops)."""

from __future__ import annotations

import numpy as np

from clothfold.grasping import GripperModel


def brute_box_counts(points, position, rotation, opening, gripper=None):
    """Counts per box for one pose, written from the box definitions, one point at a time."""
    g = gripper or GripperModel()
    L, t, h = g.finger_length, g.finger_thickness, g.finger_height
    out = {"left_finger": 0, "right_finger": 0, "palm": 0, "space": 0}
    for p in np.asarray(points):
        x, y, z = np.asarray(rotation).T @ (p - position)
        in_len = -L <= x <= 0.0 and abs(z) <= h / 2
        if in_len and opening / 2 <= y <= opening / 2 + t:
            out["left_finger"] += 1
        if in_len and -opening / 2 - t <= y <= -opening / 2:
            out["right_finger"] += 1
        if in_len and abs(y) <= opening / 2:
            out["space"] += 1
        if (
            -L - g.palm_depth <= x <= -L
            and abs(y) <= g.palm_width_m / 2
            and abs(z) <= g.palm_height / 2
        ):
            out["palm"] += 1
    return out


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
