"""Synthetic views for the tests of clothfold.views_io and ``clothfold fold --save-views``."""

import numpy as np

from clothfold.interface import View
from clothfold.transforms import make_pose, rot_z

H, W = 24, 32
K = np.array([[40.0, 0.0, 15.5], [0.0, 41.0, 11.25], [0.0, 0.0, 1.0]])


def _pose(angle, t):
    return make_pose(rot_z(angle), t)


def make_view(rng=0, *, dtype=np.float32, arm="right", shadows=True, camera="side"):
    """A synthetic view: random image, depth with every kind of missing value, both grippers."""
    gen = np.random.default_rng(rng)
    depth = gen.uniform(0.3, 2.5, (H, W)).astype(dtype)
    depth[0, :4] = [np.nan, np.inf, 0.0, -1.0]  # missing, four ways
    depth[1, 0] = 70.0  # beyond the 16-bit millimetre range
    return View(
        rgb=gen.integers(0, 256, (H, W, 3), dtype=np.uint8),
        depth=depth,
        mask=gen.random((H, W)) < 0.6,
        intrinsics=K.copy(),
        camera_pose=_pose(0.3, [0.1, -0.2, 1.3]) @ make_pose(np.diag([1.0, -1.0, -1.0]), [0, 0, 0]),
        gripper_poses={"left": _pose(1.1, [0.5, 0.2, 1.0]), "right": _pose(-0.7, [0.5, -0.2, 1.1])},
        arm=arm,
        camera=camera,
        shadows=shadows,
    )


def assert_views_equal(a, b):
    assert a.rgb.dtype == b.rgb.dtype == np.uint8 and np.array_equal(a.rgb, b.rgb)
    assert a.mask.dtype == b.mask.dtype == np.bool_ and np.array_equal(a.mask, b.mask)
    assert a.depth.dtype == b.depth.dtype
    assert np.array_equal(a.depth, b.depth, equal_nan=True)
    assert np.array_equal(a.intrinsics, b.intrinsics)
    assert np.array_equal(a.camera_pose, b.camera_pose)
    assert set(a.gripper_poses) == set(b.gripper_poses)
    for arm in a.gripper_poses:
        assert np.array_equal(a.gripper_poses[arm], b.gripper_poses[arm])
    assert np.array_equal(a.gripper_pose, b.gripper_pose)
    assert (a.arm, a.camera, a.shadows) == (b.arm, b.camera, b.shadows)


class Camera:
    """A stand-in robot: ``scan`` and ``present_for_verification`` return synthetic views."""

    fault = ""

    def __init__(self):
        self.time = 0.0
        self.k = 0

    def _views(self, n):
        self.time += 10.0
        self.k += n
        return [make_view(self.k + i) for i in range(n)]

    def scan(self, arm, n_views):
        return self._views(n_views)

    def present_for_verification(self):
        return self._views(2)

    def holding(self, arm):
        return True
