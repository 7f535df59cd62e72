"""The compiled scene: shirt flex, table, grippers, grasp slots, configuration checks."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.grasping.gripper import GripperModel
from clothfold.sim.scene import SimConfig, build_scene

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def scene(coarse_mesh):
    return build_scene(SimConfig(mesh=coarse_mesh, image_width=64, image_height=48))


def test_shirt_flex_keeps_the_mesh(scene, coarse_mesh):
    m = scene.model
    assert m.nflex == 1 and m.nflexvert == len(coarse_mesh.vertices)
    assert np.allclose(scene.rest_vertices, coarse_mesh.vertices, atol=1e-6)
    assert m.flex_dim[0] == 2
    assert m.flex_selfcollide[0] != mujoco.mjtFlexSelf.mjFLEXSELF_NONE
    assert m.flex_condim[0] == 1
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_DISCRETE
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_CG
    assert m.opt.timestep == pytest.approx(0.005) and m.opt.tolerance == pytest.approx(1e-5)
    # air drag: each cloth vertex dof is damped by air_damping x its mass, nothing else is
    dofs = scene.ids.vert_dof.ravel()
    mass = m.body_mass[m.dof_bodyid[dofs]]
    assert np.allclose(m.dof_damping[dofs], SimConfig().air_damping * mass) and np.all(mass > 0)
    assert m.flex_radius[0] == pytest.approx(0.004)
    # the marker texture is on the shirt, with the OBJ texture coordinates
    assert m.ntex >= 2 and m.nflextexcoord > 0


def test_compiles_and_falls_without_nan(scene):
    m = scene.model
    d = mujoco.MjData(m)
    d.qpos[scene.ids.vert_qpos[:, 2]] = 1.0  # lift the flat shirt 1 m, clear of everything
    mujoco.mj_forward(m, d)
    z0 = np.array(d.flexvert_xpos)[:, 2]
    for _ in range(25):
        mujoco.mj_step(m, d)
    mujoco.mj_fwdPosition(m, d)
    X = np.array(d.flexvert_xpos)
    assert np.all(np.isfinite(X)) and np.all(np.isfinite(d.qvel))
    # a vertex is its rest position plus its slide-joint displacement (world axes)
    assert np.allclose(X, scene.rest_vertices + d.qpos[scene.ids.vert_qpos], atol=1e-9)
    # free fall under gravity: every vertex went down by about g t^2 / 2
    drop = z0 - X[:, 2]
    t = 25 * m.opt.timestep
    assert np.median(drop) == pytest.approx(0.5 * 9.81 * t**2, rel=0.2)


def test_grippers_are_built_from_the_gripper_model(scene):
    m = scene.model
    g = GripperModel()
    ids = scene.ids
    for arm in ("left", "right"):
        pads = [m.geom_size[i] for i in ids.finger_geoms[arm]]
        for s in pads:
            assert np.allclose(2 * s, [g.finger_length, g.finger_thickness, g.finger_height])
        palm = m.geom_size[ids.palm_geom[arm]]
        assert np.allclose(2 * palm, [g.palm_depth, g.palm_width_m, g.palm_height])
        assert m.body_mocapid[ids.gripper_body[arm]] >= 0
        slots = ids.slots[arm]
        assert len(slots) == 16
        assert np.all(m.eq_type[slots] == mujoco.mjtEq.mjEQ_CONNECT)
        assert not np.any(mujoco.MjData(m).eq_active[slots])


def test_table_and_cameras(scene):
    m = scene.model
    cfg = scene.config
    top = m.geom_pos[scene.ids.table_geom][2] + m.geom_size[scene.ids.table_geom][2]
    body = m.body_pos[m.geom_bodyid[scene.ids.table_geom]]
    assert body[2] + top == pytest.approx(cfg.table_top)
    assert set(scene.ids.cameras) == {"head", "left_forearm", "right_forearm"}
    assert m.cam_fovy[scene.ids.cameras["head"]] == pytest.approx(cfg.head_fovy)
    # one shadow-casting light for the fold images
    assert np.count_nonzero(m.light_castshadow) == 1


def test_variants_through_config(coarse_mesh, scene):
    sc = build_scene(
        SimConfig(
            mesh=coarse_mesh,
            self_collision=False,
            young=1e5,
            n_grasp_slots=5,
            image_width=32,
            image_height=24,
        )
    )
    assert sc.model.flex_selfcollide[0] == mujoco.mjtFlexSelf.mjFLEXSELF_NONE
    # the elastic stiffness scales with Young's modulus
    k_new = np.array(sc.model.flex_stiffness)
    k_old = np.array(scene.model.flex_stiffness)
    nz = np.abs(k_old) > 1e-12
    ratio = 1e5 / SimConfig().young
    assert nz.any() and np.allclose(k_new[nz], ratio * k_old[nz], rtol=1e-6)
    assert len(sc.ids.slots["left"]) == 5
    assert sc.model.vis.global_.offwidth == 32


def test_sliver_triangles_are_rejected(coarse_mesh):
    from dataclasses import replace

    V = coarse_mesh.vertices.copy()
    a, b, c = coarse_mesh.faces[0]
    V[c] = 0.5 * (V[a] + V[b]) + 1e-5  # flatten one triangle
    bad = replace(coarse_mesh, vertices=V)
    with pytest.raises(InvalidInputError, match="quality"):
        build_scene(SimConfig(mesh=bad, image_width=32, image_height=24))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"young": -1.0}, "young"),
        ({"timestep": float("nan")}, "timestep"),
        ({"poisson": 0.5}, "poisson"),
        ({"image_width": 0}, "image_width"),
        ({"n_grasp_slots": 1}, "n_grasp_slots"),
        ({"head_fovy": 0.0}, "head_fovy"),
        ({"table_half_extents": (0.1, -0.1, 0.1)}, "table_half_extents"),
        ({"scan_position": (0.1, 0.2)}, r"scan_position: expected shape \(3,\)"),
        ({"head_camera": "tail"}, "head_camera"),
        ({"edge_length": 0.0}, "edge_length"),
        ({"depth_noise": 0.1}, "depth_noise"),
        ({"verify_angles": ()}, "verify_angles"),
        ({"hold_width": 0.0}, "hold_width"),
        ({"hold_width": float("inf")}, "hold_width"),
    ],
)
def test_config_validation(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        SimConfig(**kwargs)


def test_build_scene_rejects_other_things():
    with pytest.raises(InvalidInputError, match="config"):
        build_scene({"young": 1.0})
    with pytest.raises(InvalidInputError, match="mesh"):
        build_scene(SimConfig(mesh=object()))


def test_render_surface_is_a_skin_bound_exactly_to_the_flex(coarse_mesh):
    from dataclasses import replace

    cfg = SimConfig(mesh=coarse_mesh, image_width=64, image_height=48)
    scene = build_scene(cfg)
    m = scene.model
    assert cfg.render_subdivision == 2 and scene.surface is not None and m.nskin == 1
    assert scene.ids.cloth_render == (int(mujoco.mjtObj.mjOBJ_SKIN), 0)
    assert m.flex_group[scene.ids.flex] > 2  # the flex itself is not drawn by default
    assert m.skin_vertnum[0] == len(scene.surface.uv) and m.skin_bonenum[0] == len(
        coarse_mesh.vertices
    )
    # the skin MuJoCo draws is the subdivision surface of the deformed flex, to float32 rounding
    d = mujoco.MjData(m)
    d.qpos[scene.ids.vert_qpos[:, 2]] = 1.0
    rng = np.random.default_rng(0)
    d.qpos[scene.ids.vert_qpos] += 0.01 * rng.standard_normal(scene.ids.vert_qpos.shape)
    for _ in range(20):
        mujoco.mj_step(m, d)
    mujoco.mj_fwdPosition(m, d)
    scn = mujoco.MjvScene(m, maxgeom=1000)
    mujoco.mjv_updateScene(
        m, d, mujoco.MjvOption(), None, mujoco.MjvCamera(), mujoco.mjtCatBit.mjCAT_ALL, scn
    )
    skin = np.asarray(scn.skinvert).reshape(-1, 3)[: scn.skinvertnum[0]]
    expected = scene.surface.positions(np.asarray(d.flexvert_xpos))
    assert np.abs(skin - expected).max() < 1e-5
    # no surface: the flex is drawn, as before
    flat = build_scene(replace(cfg, render_subdivision=0))
    assert flat.surface is None and flat.model.nskin == 0
    assert flat.ids.cloth_render == (int(mujoco.mjtObj.mjOBJ_FLEX), flat.ids.flex)
    assert flat.model.flex_group[flat.ids.flex] == 0


def test_fingerprint_covers_the_physics_not_the_cameras(coarse_mesh):
    from dataclasses import replace

    cfg = SimConfig(mesh=coarse_mesh, image_width=64, image_height=48)
    fp = build_scene(cfg).fingerprint
    for change in ({"render_subdivision": 0}, {"image_width": 32}, {"head_fovy": 50.0}):
        assert build_scene(replace(cfg, **change)).fingerprint == fp, change
    for change in ({"timestep": 0.004}, {"air_damping": 0.5}, {"young": 4e5}):
        assert build_scene(replace(cfg, **change)).fingerprint != fp, change
    with pytest.raises(InvalidInputError, match="render_subdivision"):
        SimConfig(render_subdivision=5)
    with pytest.raises(InvalidInputError, match="render_subdivision"):
        SimConfig(render_subdivision=-1)
