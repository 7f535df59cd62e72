"""The MuJoCo scene: flex T-shirt, table, two mocap grippers, cameras and lights.

The shirt is one ``flexcomp type="mesh" dim="2"`` built from the T-shirt OBJ (with per-corner
texture coordinates, so the marker texture of paper Sec. IV-A shows), with ``<elasticity
elastic2d="both">`` under the ``discrete`` integrator, the CG solver (tolerance 1e-5), a 5 ms step,
a linear air drag on every vertex (``SimConfig.air_damping``; chosen by an episode-level A/B,
``docs/simulator.md``) and self-collision (``selfcollide="auto"``, cloth ``condim="1"``). Each
gripper of the PR2-like robot is a mocap body whose pose is the tool centre point (TCP, frame of
:mod:`clothfold.interface`); its two fingers are separate mocap bodies placed from the TCP pose and
the current opening, so the fingers and the palm collide with the cloth and push it away on the
approach, as on the real robot (paper Sec. VI-B). Each gripper carries ``n_grasp_slots``
pre-declared, inactive ``connect`` equalities that :mod:`clothfold.sim.grasp` retargets to the
vertices of the cloth between the pads when the gripper closes.

Deviation from the paper: the robot's arms are not simulated as bodies. The kinematics
(:mod:`clothfold.sim.kinematics`) plan joint-space motions; the scene only moves the grippers (and
the forearm cameras) along the resulting TCP paths, so the arm links cannot touch the cloth.

Variants (mesh resolution or a custom mesh, stiffness, camera resolution, self-collision) are
chosen through :class:`SimConfig` (:mod:`clothfold.sim.config`); the base MJCF
``assets/scene.xml`` is parsed and completed from that data, never edited as a string by the user.
``docs/simulator.md`` says how the cloth parameters were chosen.
"""

from __future__ import annotations

import hashlib
import importlib.resources
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

import cv2
import mujoco
import numpy as np
from numpy.typing import NDArray

from clothfold._validation import as_array
from clothfold.errors import InvalidInputError
from clothfold.garment import (
    SubdivisionSurface,
    check_triangle_quality,
    export_obj,
    loop_subdivision,
)
from clothfold.interface import ARMS

from .config import CameraConfig, GripperGeometry, SceneConfig, SimConfig, SkillConfig

__all__ = [
    "CameraConfig",
    "GripperGeometry",
    "SceneConfig",
    "SimConfig",
    "SkillConfig",
    "Scene",
    "SceneIds",
    "build_scene",
    "resolve_mesh",
]

SHIRT = "shirt"
"""Name of the shirt flex (its vertex bodies are ``shirt_<i>``)."""

SHIRT_SKIN = "shirt_surface"
"""Name of the skin that renders the shirt smoothly (``CameraConfig.render_subdivision``)."""

_HIDDEN_GROUP = 5
"""Visual group of the flex when the skin renders the shirt (hidden: the renderers show 0-2)."""


@dataclass(frozen=True)
class SceneIds:
    """Names resolved to MuJoCo ids once, after compiling."""

    flex: int
    """Id of the shirt flex."""
    vert_body: NDArray[np.int64]
    """(V,) body id of every cloth vertex."""
    vert_qpos: NDArray[np.int64]
    """(V, 3) qpos address of the three slide joints of every vertex."""
    vert_dof: NDArray[np.int64]
    """(V, 3) dof address of the three slide joints of every vertex."""
    gripper_body: dict[str, int]
    """Arm -> gripper (TCP) body id."""
    gripper_mocap: dict[str, int]
    """Arm -> mocap index of the gripper body."""
    finger_mocap: dict[str, tuple[int, int]]
    """Arm -> mocap indices of the (+y, -y) fingers."""
    finger_geoms: dict[str, tuple[int, int]]
    """Arm -> geom ids of the (+y, -y) finger boxes."""
    palm_geom: dict[str, int]
    """Arm -> palm geom id."""
    forearm_mocap: dict[str, int]
    """Arm -> mocap index of the forearm camera body."""
    slots: dict[str, NDArray[np.int64]]
    """Arm -> (n_grasp_slots,) equality ids of the grasp ``connect`` slots."""
    head_mocap: int
    """Mocap index of the head camera body."""
    cameras: dict[str, int]
    """Camera name (``"head"``, ``"left_forearm"``, ``"right_forearm"``) -> camera id."""
    table_geom: int
    """Table-top geom id."""
    cloth_render: tuple[int, int] = (int(mujoco.mjtObj.mjOBJ_FLEX), 0)
    """(object type, id) the cameras see as cloth: the shirt's skin (the smooth render surface,
    ``CameraConfig.render_subdivision > 0``) or the flex itself."""


@dataclass(frozen=True, eq=False)
class Scene:
    """A compiled scene: the model, the resolved ids, the config and the shirt mesh."""

    model: mujoco.MjModel
    ids: SceneIds
    config: SimConfig
    mesh: Any
    rest_vertices: NDArray[np.float64]
    """(V, 3) vertex positions at compile time (flat shirt, world) [m]."""
    fingerprint: str = ""
    """SHA-256 of the scene's physics: its MJCF with the default cameras and no render surface,
    the assets and the air drag. Equal fingerprints simulate the same; the cameras and the render
    surface (:class:`CameraConfig`) may differ."""
    surface: SubdivisionSurface | None = None
    """The smooth render surface bound to the flex vertices (None: the flex is rendered)."""


def resolve_mesh(config: SimConfig) -> Any:
    """The T-shirt mesh a config asks for (custom, built at ``edge_length``, or packaged)."""
    from clothfold import garment

    if isinstance(config.mesh, str | os.PathLike):  # a mesh directory (e.g. from a config file)
        mesh = garment.read_tshirt_mesh(config.mesh)
    elif config.mesh is not None:
        mesh = config.mesh
    else:
        if config.edge_length is not None:
            mesh = garment.build_tshirt_mesh(edge_length=float(config.edge_length))
        else:
            mesh = garment.load_tshirt_mesh()
    for attr in ("vertices", "faces", "uv", "face_uv", "texture"):
        if not hasattr(mesh, attr):
            raise InvalidInputError(f"mesh: expected a TshirtMesh with .{attr}, it has none")
    return mesh


def _fmt(values: Any) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def _add_gripper(world: ET.Element, eq: ET.Element, arm: str, cfg: SimConfig) -> None:
    g = cfg.gripper
    o = g.max_opening
    y0 = 0.4 if arm == "left" else -0.4
    body = ET.SubElement(world, "body", name=f"{arm}_gripper", mocap="true", pos=f"0.2 {y0} 1.0")
    # The palm behind the fingers; collides with the cloth.
    ET.SubElement(
        body,
        "geom",
        name=f"{arm}_palm",
        type="box",
        material="gripper",
        size=_fmt([g.palm_depth / 2, o / 2 + g.finger_thickness, g.palm_height / 2]),
        pos=_fmt([-g.finger_length - g.palm_depth / 2, 0, 0]),
        condim="3",
        friction="0.8 0.005 0.0001",
    )
    # Wrist (visual only).
    ET.SubElement(
        body,
        "geom",
        name=f"{arm}_wrist",
        type="cylinder",
        material="gripper",
        size=_fmt([0.03, 0.04]),
        pos=_fmt([-g.finger_length - g.palm_depth - 0.04, 0, 0]),
        zaxis="1 0 0",
        contype="0",
        conaffinity="0",
    )
    ET.SubElement(body, "site", name=f"{arm}_tcp", size="0.004", rgba="1 0 0 0.5", group="4")
    for side, sign in (("pos", 1.0), ("neg", -1.0)):
        fb = ET.SubElement(
            world,
            "body",
            name=f"{arm}_finger_{side}",
            mocap="true",
            pos=_fmt([0.2 - g.finger_length / 2, y0 + sign * (o + g.finger_thickness) / 2, 1.0]),
        )
        ET.SubElement(
            fb,
            "geom",
            name=f"{arm}_pad_{side}",
            type="box",
            material="pad",
            size=_fmt([g.finger_length / 2, g.finger_thickness / 2, g.finger_height / 2]),
            condim="3",
            friction="1 0.005 0.0001",
        )
    cam = ET.SubElement(
        world, "body", name=f"{arm}_forearm_camera", mocap="true", pos=f"0 {y0} 1.2"
    )
    ET.SubElement(
        cam, "camera", name=f"{arm}_forearm", mode="fixed", fovy=f"{float(cfg.forearm_fovy):.6g}"
    )
    for k in range(cfg.n_grasp_slots):
        ET.SubElement(
            eq,
            "connect",
            name=f"{arm}_slot{k}",
            body1=f"{arm}_gripper",
            body2=f"{SHIRT}_0",
            anchor="0 0 0",
            active="false",
            solref="0.005 1",
            solimp="0.95 0.99 0.001",
        )


def _find(parent: ET.Element, path: str) -> ET.Element:
    """The element at ``path`` below ``parent`` (the packaged base MJCF has all of them)."""
    el = parent.find(path)
    if el is None:  # pragma: no cover - the packaged scene.xml is complete
        raise InvalidInputError(f"scene.xml: no element {path!r}")
    return el


def _add_skin(
    deformable: ET.Element, surface: SubdivisionSurface, rest: NDArray[np.float64]
) -> None:
    """Bind ``surface`` to the vertex bodies as a skin.

    A vertex body only translates (three slide joints), so with identity bind rotations MuJoCo's
    skinning ``sum_b w_b (v0 + x_b - bind_b)`` is ``sum_b w_b x_b`` when the bind-pose vertex
    ``v0`` is ``sum_b w_b bind_b`` (the weights sum to 1): exactly the subdivision weights.
    """
    W = surface.weights.tocsc()
    v0 = surface.positions(rest)
    uv = surface.uv.copy()
    uv[:, 1] = 1.0 - uv[:, 1]  # OBJ's v grows upwards; a skin's texcoord row 0 is the top
    skin = ET.SubElement(
        deformable,
        "skin",
        name=SHIRT_SKIN,
        material="shirt",
        vertex=_fmt(v0),
        texcoord=_fmt(uv),
        face=" ".join(str(int(i)) for i in surface.faces.ravel()),
    )
    for b in range(W.shape[1]):
        lo, hi = W.indptr[b], W.indptr[b + 1]
        ET.SubElement(
            skin,
            "bone",
            body=f"{SHIRT}_{b}",
            bindpos=_fmt(rest[b]),
            bindquat="1 0 0 0",
            vertid=" ".join(str(int(i)) for i in W.indices[lo:hi]),
            vertweight=_fmt(W.data[lo:hi]),
        )


def _scene_xml(
    cfg: SimConfig,
    surface: SubdivisionSurface | None = None,
    rest: NDArray[np.float64] | None = None,
) -> str:
    text = (importlib.resources.files("clothfold.sim") / "assets" / "scene.xml").read_text()
    root = ET.fromstring(text)
    opt = _find(root, "option")
    opt.set("timestep", f"{float(cfg.timestep):.9g}")
    opt.set("tolerance", f"{float(cfg.solver_tolerance):.9g}")
    vis = _find(root, "visual")
    _find(vis, "global").set("offwidth", str(int(cfg.image_width)))
    _find(vis, "global").set("offheight", str(int(cfg.image_height)))
    _find(vis, "quality").set("shadowsize", str(int(cfg.shadow_size)))
    asset = _find(root, "asset")
    ET.SubElement(asset, "texture", name="shirt", type="2d", file="shirt_texture.png")
    ET.SubElement(
        asset, "material", name="shirt", texture="shirt", specular="0.05", shininess="0.1"
    )
    world = _find(root, "worldbody")
    table = _find(world, "body[@name='table']")
    table.set("pos", _fmt(cfg.table_center))
    _find(table, "geom").set("size", _fmt(cfg.table_half_extents))
    _find(world, "body[@name='head_camera']/camera").set("fovy", f"{float(cfg.head_fovy):.6g}")
    flex = ET.SubElement(
        world,
        "flexcomp",
        name=SHIRT,
        type="mesh",
        file="shirt.obj",
        dim="2",
        radius=f"{float(cfg.radius):.9g}",
        mass=f"{float(cfg.mass):.9g}",
        material="shirt",
    )
    if surface is not None:
        flex.set("group", str(_HIDDEN_GROUP))
    ET.SubElement(
        flex,
        "contact",
        selfcollide="auto" if cfg.self_collision else "none",
        condim="1",
        friction=f"{float(cfg.friction):.9g}",
        solref="0.01 1",
    )
    ET.SubElement(
        flex,
        "elasticity",
        young=f"{float(cfg.young):.9g}",
        poisson=f"{float(cfg.poisson):.9g}",
        thickness=f"{float(cfg.thickness):.9g}",
        elastic2d="both",
        damping=f"{float(cfg.damping):.9g}",
    )
    eq = ET.SubElement(root, "equality")
    for arm in ARMS:
        _add_gripper(world, eq, arm, cfg)
    if surface is not None:
        if rest is None:  # pragma: no cover - build_scene passes both
            raise InvalidInputError("rest: expected the flex vertices with a surface")
        deformable = root.find("deformable")
        if deformable is None:
            deformable = ET.SubElement(root, "deformable")
        _add_skin(deformable, surface, rest)
    return ET.tostring(root, encoding="unicode")


def build_scene(config: SimConfig | None = None) -> Scene:
    """Compile the scene described by ``config``.

    Parameters
    ----------
    config : SimConfig, optional
        The variant; default ``SimConfig()`` (packaged shirt mesh).

    Returns
    -------
    Scene
        The compiled model with every id resolved.

    Raises
    ------
    InvalidInputError
        If the config or the mesh is invalid (wrong shapes, sliver triangles).
    """
    cfg = SimConfig() if config is None else config
    if not isinstance(cfg, SimConfig):
        raise InvalidInputError(f"config: expected a SimConfig, got {type(cfg).__name__}")
    mesh = resolve_mesh(cfg)
    V = as_array(mesh.vertices, "mesh.vertices", (None, 3), min_len=3)
    F = as_array(mesh.faces, "mesh.faces", (None, 3), dtype=np.int64, min_len=1)
    check_triangle_quality(V, F)
    tex = np.asarray(mesh.texture)
    if tex.dtype != np.uint8 or tex.ndim != 3 or tex.shape[2] != 3:
        raise InvalidInputError(
            f"mesh.texture: expected (H, W, 3) uint8, got {tex.shape} {tex.dtype}"
        )
    ok, png = cv2.imencode(".png", np.ascontiguousarray(tex[..., ::-1]))
    if not ok:  # pragma: no cover - OpenCV always encodes uint8 RGB
        raise InvalidInputError("mesh.texture: could not be encoded as PNG")
    assets = {
        "shirt.obj": export_obj(V, F, mesh.uv, mesh.face_uv, digits=9).encode(),
        "shirt_texture.png": png.tobytes(),
    }
    surface = None
    if cfg.render_subdivision > 0:
        surface = loop_subdivision(
            F, len(V), mesh.face_uv, mesh.uv, levels=int(cfg.render_subdivision)
        )
    xml = _scene_xml(cfg, surface, V)
    # the fingerprint covers what the physics depends on: the same MJCF with the default cameras
    # and no render surface (a state saved at one resolution or surface loads at another)
    digest = hashlib.sha256(_scene_xml(SimConfig(scene=cfg.scene, skills=cfg.skills)).encode())
    for name in sorted(assets):
        digest.update(name.encode())
        digest.update(assets[name])
    model = mujoco.MjModel.from_xml_string(xml, assets=assets)
    ids = _resolve_ids(model, cfg, len(V))
    if cfg.air_damping > 0:  # MJCF's flexcomp has no per-vertex damping: set it on the model
        dofs = ids.vert_dof.ravel()
        model.dof_damping[dofs] = cfg.air_damping * model.body_mass[model.dof_bodyid[dofs]]
        digest.update(f"air_damping={float(cfg.air_damping):.9g}".encode())
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rest = np.array(data.flexvert_xpos, dtype=np.float64)
    if rest.shape != V.shape or np.max(np.abs(rest - V)) > 1e-5:
        raise InvalidInputError("mesh: MuJoCo did not keep the vertex order or positions")
    return Scene(
        model=model,
        ids=ids,
        config=cfg,
        mesh=mesh,
        rest_vertices=rest,
        fingerprint=digest.hexdigest(),
        surface=surface,
    )


def _resolve_ids(m: mujoco.MjModel, cfg: SimConfig, n_vert: int) -> SceneIds:
    def obj(kind: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(m, kind, name)
        if i < 0:
            raise InvalidInputError(f"scene: no {kind.name} named {name!r}")
        return int(i)

    B, G, E, C = (
        mujoco.mjtObj.mjOBJ_BODY,
        mujoco.mjtObj.mjOBJ_GEOM,
        mujoco.mjtObj.mjOBJ_EQUALITY,
        mujoco.mjtObj.mjOBJ_CAMERA,
    )
    flex = obj(mujoco.mjtObj.mjOBJ_FLEX, SHIRT)
    start = int(m.flex_vertadr[flex])
    vert_body = np.asarray(m.flex_vertbodyid[start : start + n_vert], dtype=np.int64)
    jnt = np.asarray(m.body_jntadr[vert_body], dtype=np.int64)
    if np.any(m.body_jntnum[vert_body] != 3):
        raise InvalidInputError("scene: expected 3 slide joints per cloth vertex")
    vert_qpos = np.asarray(m.jnt_qposadr[jnt[:, None] + np.arange(3)], dtype=np.int64)
    vert_dof = np.asarray(m.jnt_dofadr[jnt[:, None] + np.arange(3)], dtype=np.int64)

    def mocap(name: str) -> int:
        return int(m.body_mocapid[obj(B, name)])

    return SceneIds(
        flex=flex,
        vert_body=vert_body,
        vert_qpos=vert_qpos,
        vert_dof=vert_dof,
        gripper_body={a: obj(B, f"{a}_gripper") for a in ARMS},
        gripper_mocap={a: mocap(f"{a}_gripper") for a in ARMS},
        finger_mocap={a: (mocap(f"{a}_finger_pos"), mocap(f"{a}_finger_neg")) for a in ARMS},
        finger_geoms={a: (obj(G, f"{a}_pad_pos"), obj(G, f"{a}_pad_neg")) for a in ARMS},
        palm_geom={a: obj(G, f"{a}_palm") for a in ARMS},
        forearm_mocap={a: mocap(f"{a}_forearm_camera") for a in ARMS},
        slots={
            a: np.array([obj(E, f"{a}_slot{k}") for k in range(cfg.n_grasp_slots)], np.int64)
            for a in ARMS
        },
        head_mocap=mocap("head_camera"),
        cameras={
            "head": obj(C, "head"),
            "left_forearm": obj(C, "left_forearm"),
            "right_forearm": obj(C, "right_forearm"),
        },
        table_geom=obj(G, "table_top"),
        cloth_render=(
            (int(mujoco.mjtObj.mjOBJ_SKIN), obj(mujoco.mjtObj.mjOBJ_SKIN, SHIRT_SKIN))
            if m.nskin
            else (int(mujoco.mjtObj.mjOBJ_FLEX), flex)
        ),
    )
