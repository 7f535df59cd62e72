"""Camera model: intrinsics, projection, depth noise, rendering of a known scene."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.sim.cameras import (
    CameraRig,
    DepthNoise,
    camera_pose,
    intrinsics_from_fovy,
    project_points,
)
from clothfold.sim.scene import SimConfig, build_scene

pytestmark = pytest.mark.sim


def test_intrinsics_known_answer():
    K = intrinsics_from_fovy(640, 480, 90.0)
    assert np.allclose(K, [[240.0, 0, 319.5], [0, 240.0, 239.5], [0, 0, 1]])


def test_projection_round_trip_and_convention():
    K = intrinsics_from_fovy(320, 240, 60.0)
    T = np.eye(4)
    T[:3, 3] = [0.1, -0.2, 1.5]
    # a point straight ahead (camera looks along -z) lands on the principal point
    uv, z = project_points([[0.1, -0.2, 0.5]], K, T)
    assert np.allclose(uv, [[K[0, 2], K[1, 2]]]) and np.allclose(z, [1.0])
    # +x camera is image right, +y camera is image up (smaller row)
    uv, _ = project_points([[0.2, -0.2, 0.5], [0.1, -0.1, 0.5]], K, T)
    assert uv[0, 0] > K[0, 2] and uv[1, 1] < K[1, 2]
    rng = np.random.default_rng(0)
    P = rng.uniform([-0.3, -0.5, 0.0], [0.5, 0.1, 1.0], size=(50, 3))
    uv, z = project_points(P, K, T)
    pc = np.stack([(uv[:, 0] - K[0, 2]) * z / K[0, 0], -(uv[:, 1] - K[1, 2]) * z / K[1, 1], -z], 1)
    assert np.allclose(pc @ T[:3, :3].T + T[:3, 3], P)
    uv, _ = project_points([[0.1, -0.2, 2.0]], K, T)  # behind the camera
    assert np.all(np.isnan(uv))


def test_depth_noise_is_seeded_and_scaled():
    depth = np.full((60, 80), 1.5)
    depth[0, 0] = np.nan
    noise = DepthNoise(sigma0=0.001, sigma2=0.004, dropout=0.1)
    a = noise.apply(depth, 3)
    b = noise.apply(depth, np.random.default_rng(3))
    c = noise.apply(depth, 4)
    assert np.array_equal(a, b, equal_nan=True)
    assert not np.array_equal(a, c, equal_nan=True)
    assert np.isnan(a[0, 0])
    valid = np.isfinite(a)
    assert 0.85 < valid.mean() < 0.95
    assert np.std(a[valid] - 1.5) == pytest.approx(0.001 + 0.004 * 1.5**2, rel=0.1)
    with pytest.raises(InvalidInputError, match="dropout"):
        DepthNoise(dropout=1.0)
    with pytest.raises(InvalidInputError, match="sigma0"):
        DepthNoise(sigma0=-1.0)


def test_invalid_intrinsics_arguments():
    with pytest.raises(InvalidInputError, match="width"):
        intrinsics_from_fovy(0, 10, 45.0)
    with pytest.raises(InvalidInputError, match="fovy"):
        intrinsics_from_fovy(10, 10, 180.0)
    with pytest.raises(InvalidInputError, match="points"):
        project_points(np.zeros((2, 2)), np.eye(3), np.eye(4))
    with pytest.raises(InvalidInputError, match="camera_pose"):
        project_points(np.zeros((2, 3)), np.eye(3), np.ones((4, 4)))


@pytest.mark.parametrize("levels", [0, 2])
def test_render_flat_shirt_depth_mask_and_pose(coarse_mesh, levels):
    # the flat shirt, laid on the table, seen from straight above; rendered as the flex itself
    # (levels 0) or as the smooth surface bound to it (the default)
    cfg = SimConfig(
        mesh=coarse_mesh,
        image_width=160,
        image_height=120,
        head_fovy=60.0,
        render_subdivision=levels,
    )
    scene = build_scene(cfg)
    m = scene.model
    d = mujoco.MjData(m)
    V = scene.rest_vertices
    flat = np.stack([V[:, 2] + 0.3, V[:, 0], cfg.table_top + 0.01 + 0 * V[:, 0]], 1)
    flat[:, 2] += np.where(V[:, 1] > 0, 0.008, 0.0)  # back panel just above the front one
    d.qpos[scene.ids.vert_qpos] = flat - V
    d.mocap_pos[scene.ids.head_mocap] = [flat[:, 0].mean(), 0.0, cfg.table_top + 1.2]
    d.mocap_quat[scene.ids.head_mocap] = [1, 0, 0, 0]  # looking straight down (-z)
    mujoco.mj_forward(m, d)
    rig = CameraRig(m, 160, 120, scene.ids.cloth_render)
    try:
        fr = rig.render(d, scene.ids.cameras["head"], shadowed_rgb=True)
    finally:
        rig.close()
    assert fr.rgb.shape == (120, 160, 3) and fr.rgb_shadows.shape == (120, 160, 3)
    assert np.allclose(fr.camera_pose, camera_pose(d, scene.ids.cameras["head"]))
    assert np.allclose(fr.intrinsics, intrinsics_from_fovy(160, 120, 60.0))
    assert 0.1 < fr.mask.mean() < 0.9
    # cloth depth: camera height above the rendered cloth: the flex is drawn its radius above
    # the mid-surface, the smooth surface is the mid-surface
    cloth_z = np.median(fr.depth[fr.mask])
    offset = cfg.radius if levels == 0 else 0.0
    assert cloth_z == pytest.approx(1.2 - 0.018 - offset, abs=0.003)
    # the mask matches the projected shirt vertices
    uv, _ = project_points(flat, fr.intrinsics, fr.camera_pose)
    inside = np.round(uv).astype(int)
    hit = fr.mask[inside[:, 1], inside[:, 0]]
    assert hit.mean() > 0.8
    # background (table) is not cloth; depth there is the table
    assert np.nanmedian(fr.depth[~fr.mask]) > cloth_z


def test_rig_rejects_bad_arguments(coarse_mesh):
    scene = build_scene(SimConfig(mesh=coarse_mesh, image_width=64, image_height=48))
    with pytest.raises(InvalidInputError, match="width"):
        CameraRig(scene.model, 1000, 48, scene.ids.flex)
    rig = CameraRig(scene.model, 64, 48, scene.ids.flex)
    with pytest.raises(InvalidInputError, match="camera"):
        rig.render(mujoco.MjData(scene.model), 99)
