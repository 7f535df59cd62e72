"""The MuJoCo scene: flex T-shirt, table, two mocap grippers, cameras and lights.

The scene follows DESIGN.md "Simulator decisions" and the measured recipe of
``notes/mujoco-flex.md``: the shirt is one ``flexcomp type="mesh" dim="2"`` built from the
T-shirt OBJ (with per-corner texture coordinates, so the marker texture of paper Sec. IV-A shows),
with ``<elasticity elastic2d="both">`` under the ``discrete`` integrator, the CG solver, a 2 ms step
and self-collision (``selfcollide="auto"``, cloth ``condim="1"``). Each gripper of the PR2-like
robot is a mocap body whose pose is the tool centre point (TCP, frame of
:mod:`clothfold.interface`); its two fingers are separate mocap bodies placed from the TCP pose and
the current opening, so the fingers and the palm collide with the cloth and push it away on the
approach, as on the real robot (paper Sec. VI-B). Each gripper carries ``n_grasp_slots``
pre-declared, inactive ``connect`` equalities that :mod:`clothfold.sim.grasp` retargets to the
vertices of the cloth between the pads when the gripper closes.

Deviation from the paper: the robot's arms are not simulated as bodies. The kinematics
(:mod:`clothfold.sim.robot`) plan joint-space motions; the scene only moves the grippers (and the
forearm cameras) along the resulting TCP paths, so the arm links cannot touch the cloth.

Variants (mesh resolution or a custom mesh, stiffness, camera resolution, self-collision) are
chosen through :class:`SimConfig`; the base MJCF ``assets/scene.xml`` is parsed and completed from
that data, never edited as a string by the user.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

import cv2
import mujoco
import numpy as np
from numpy.typing import NDArray

from clothfold._validation import as_array, as_vector, check_nonnegative, check_positive
from clothfold.errors import InvalidInputError
from clothfold.garment import check_triangle_quality, export_obj
from clothfold.grasping.gripper import GripperModel
from clothfold.interface import ARMS

from .cameras import DepthNoise

__all__ = [
    "GripperGeometry",
    "SimConfig",
    "Scene",
    "SceneIds",
    "build_scene",
    "resolve_mesh",
]

SHIRT = "shirt"
"""Name of the shirt flex (its vertex bodies are ``shirt_<i>``)."""


@dataclass(frozen=True)
class GripperGeometry:
    """Box dimensions of the parallel-jaw gripper [m] (the model of paper Sec. VI-B).

    Gripper frame as in :mod:`clothfold.interface`: TCP at the midpoint between the fingertips,
    ``x`` approach, ``y`` closing, ``z`` finger height. The fingers span ``x`` in
    ``[-finger_length, 0]``; the palm sits behind them.
    """

    finger_length: float = 0.045
    finger_thickness: float = 0.01
    finger_height: float = 0.02
    palm_depth: float = 0.04
    palm_height: float = 0.04
    max_opening: float = 0.09

    @classmethod
    def from_gripper_model(cls, model: Any) -> GripperGeometry:
        """Copy the dimensions of a :class:`clothfold.grasping.gripper.GripperModel`."""
        names = [f.name for f in dataclasses.fields(cls)]
        return cls(**{n: float(getattr(model, n)) for n in names if hasattr(model, n)})


def _default_gripper() -> GripperGeometry:
    return GripperGeometry.from_gripper_model(GripperModel())


@dataclass(frozen=True)
class SimConfig:
    """Every variant of the simulated scene (all lengths in metres, angles in degrees for fovy).

    Parameters
    ----------
    mesh : TshirtMesh or None
        A custom shirt mesh (anything with ``vertices`` (V,3), ``faces`` (F,3), ``uv`` (T,2),
        ``face_uv`` (F,3) and ``texture`` (H,W,3) uint8). ``None``: the packaged default, or a
        mesh built with ``edge_length``.
    edge_length : float or None
        Build the shirt with ``clothfold.build_tshirt_mesh(edge_length=...)`` (coarser is faster;
        0.06 for tests).
    young, poisson, thickness, damping : float
        Cloth elasticity (``<elasticity>``; Pa, -, m, s). Defaults from notes/mujoco-flex.md.
    mass : float
        Shirt mass [kg].
    radius : float
        Flex collision radius [m]; the collision thickness of one cloth layer is ``2 * radius``.
    friction : float
        Cloth sliding friction.
    self_collision : bool
        ``selfcollide="auto"`` (True) or ``"none"``; off makes the panels pass through each other.
    timestep : float
        Physics step [s].
    image_width, image_height : int
        Head and forearm camera resolution [px].
    head_fovy, forearm_fovy : float
        Vertical field of view [deg]. The head camera's 70° is wider than the kinematic model's
        head cameras (45° / 60°) so that the whole hanging shirt fits at the scan distance
        (~0.65 m); a deviation standing in for the PR2's wide-angle stereo pair.
    shadow_size : int
        Shadow map size [px].
    n_grasp_slots : int
        Pre-declared ``connect`` equalities per gripper (the most vertices one grasp attaches).
    table_center, table_half_extents : (3,) float
        Table box (world) [m]; the top is at ``table_center[2] + table_half_extents[2]``.
    drop_center : (2,) float
        Where :meth:`SimRobot.reset` lays the crumpled shirt down (x, y) [m], within reach.
    scan_position : (3,) float
        Where the holding gripper hangs the shirt for a scan [m].
    max_speed : float
        Any cloth vertex faster than this [m/s] counts as a blown-up simulation.
    gripper : GripperGeometry
        Finger and palm boxes (default: those of ``clothfold.grasping.gripper.GripperModel``).
    head_camera : str
        Which camera of the kinematic model the scene's head camera follows.
    depth_noise : DepthNoise or None
        Noise model of every depth image (None: exact depth).
    max_motion_time : float
        Longest allowed single motion [s]; longer plans are refused.
    settle_time, hang_settle_time, view_settle_time : float
        Time limits of the settling after a reset / lift / before each view [s].
    settle_speed : float
        A reset's settling ends when no cloth vertex is faster than this [m/s].
    gripper_time : float
        Time to open or close the gripper [s].
    success_opening : float
        Sensed opening above which a grasp counts as a success [m] (default: half a layer).
    pregrasp_distance, pullback_distance : float
        Pre-grasp offset back along the approach axis (paper: 10 cm) and the pull-back after
        closing [m].
    pickup_depths : tuple of float
        Candidate depths of the TCP below the sensed highest point [m].
    pickup_clearance, lift_height : float
        The TCP's least height above the table top, and the straight lift before moving to the
        scan position [m].
    pickup_candidates, pickup_attempts : int
        How many of the highest points a pick-up tries (when the highest is out of reach), and
        how many grasps it tries at each.
    scan_rate : float
        Fastest turn rate of the held shirt (scan stops, :meth:`SimRobot.rotate_held`) [rad/s];
        turns are slower where the wrist speed limit requires it.
    scan_look_below : float
        The head looks this far below the holding TCP during a scan [m].
    scan_shadows : bool
        Also capture a shadowed head image at every scan stop (fold detection).
    forearm_heights : tuple of float
        Heights of the free arm's forearm-camera target relative to the look point, cycled over
        the scan stops (the arm moves up and down, paper Sec. IV-B) [m]. The default moves it
        every other stop: a stop without an arm motion only waits for the wrist.
    forearm_distance : float
        Lateral distance of the free gripper from the hanging shirt during a scan [m].
    verify_position : (3,) float
        Middle between the two grippers during verification [m].
    verify_width : float
        Largest gripper spacing during verification and folding [m].
    verify_angles : tuple of float
        Yaw angles of the gripper pair at which verification views are taken [rad].
    hold_width : float or None
        Gripper spacing for verification and the fold [m], clipped to ``[0.08, verify_width]``.
        ``None`` (default) keeps the spacing the grippers have after the last grasp, which is
        often 10-20 cm; a number spreads the shirt between them (e.g. 0.9 × the mesh's
        shoulder distance, so that held shoulders hang taut), the paper's "the grippers are
        rotated to ensure the T-shirt is hanging correctly between both grippers" (Sec. III-B
        step 7). Measured with ``benchmarks/bench_verification.py`` (first verification of
        seeds 0, 2, 4, 6, 11, 13, 16 against the truth): 0.24 m (0.9 × the default shirt's
        shoulder distance) passed 1 of the 5 made with both shoulders truly held (seed 6),
        where the spacing after the last grasp passed seed 11 (same code) and seeds 2 and 6
        (Table I); spread, the estimates moved further from the held vertices. So the default
        stays ``None``.
    fold_x, fold_near_x, fold_height, fold_hem_height : float
        The fold's far and near x, the grippers' height while the sides turn inwards, and their
        height above the table when the hem touches down [m] (see :meth:`SimRobot.fold`).
    """

    mesh: Any = None
    edge_length: float | None = None
    young: float = 5e5
    poisson: float = 0.3
    thickness: float = 1e-3
    damping: float = 0.01
    mass: float = 0.2
    radius: float = 0.004
    friction: float = 0.8
    self_collision: bool = True
    timestep: float = 0.002
    image_width: int = 640
    image_height: int = 480
    head_fovy: float = 70.0
    forearm_fovy: float = 70.0
    shadow_size: int = 2048
    n_grasp_slots: int = 16
    table_center: tuple[float, float, float] = (0.75, 0.0, 0.275)
    table_half_extents: tuple[float, float, float] = (0.5, 0.65, 0.275)
    drop_center: tuple[float, float] = (0.6, 0.0)
    scan_position: tuple[float, float, float] = (0.7, 0.0, 1.4)
    max_speed: float = 30.0
    gripper: GripperGeometry = field(default_factory=_default_gripper)
    head_camera: str = "head_stereo_left"
    depth_noise: DepthNoise | None = None
    max_motion_time: float = 20.0
    settle_time: float = 3.0
    settle_speed: float = 0.03
    hang_settle_time: float = 1.0
    view_settle_time: float = 0.2
    gripper_time: float = 0.3
    success_opening: float = 0.004
    pregrasp_distance: float = 0.10
    pullback_distance: float = 0.03
    pickup_depths: tuple[float, ...] = (0.03, 0.045, 0.06)
    pickup_candidates: int = 3
    pickup_attempts: int = 2
    pickup_clearance: float = 0.012
    lift_height: float = 0.15
    scan_rate: float = 1.0
    scan_look_below: float = 0.25
    scan_shadows: bool = True
    forearm_heights: tuple[float, ...] = (0.15, 0.15, -0.2, -0.2)
    forearm_distance: float = 0.45
    verify_position: tuple[float, float, float] = (0.6, 0.0, 1.35)
    verify_width: float = 0.3
    verify_angles: tuple[float, ...] = (-0.5, 0.0, 0.5)
    hold_width: float | None = None
    fold_x: float = 0.72
    fold_near_x: float = 0.5
    fold_height: float = 1.2
    fold_hem_height: float = 0.55

    def __post_init__(self) -> None:
        for name in ("young", "thickness", "mass", "radius", "timestep", "max_speed"):
            check_positive(getattr(self, name), name)
        check_nonnegative(self.damping, "damping")
        check_nonnegative(self.friction, "friction")
        if not 0.0 <= float(self.poisson) < 0.5:
            raise InvalidInputError(f"poisson: expected a value in [0, 0.5), got {self.poisson!r}")
        if self.edge_length is not None:
            check_positive(self.edge_length, "edge_length")
        for name in (
            "image_width",
            "image_height",
            "shadow_size",
            "n_grasp_slots",
            "pickup_candidates",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
                raise InvalidInputError(f"{name}: expected an integer >= 1, got {v!r}")
        if self.n_grasp_slots < 3:
            raise InvalidInputError(
                f"n_grasp_slots: expected >= 3 (a grasp attaches a patch), got {self.n_grasp_slots}"
            )
        for name in ("head_fovy", "forearm_fovy"):
            v = float(getattr(self, name))
            if not 1.0 <= v <= 170.0:
                raise InvalidInputError(f"{name}: expected degrees in [1, 170], got {v!r}")
        as_vector(self.table_center, "table_center")
        half = as_vector(self.table_half_extents, "table_half_extents")
        if np.any(half <= 0):
            raise InvalidInputError(f"table_half_extents: expected values > 0, got {half.tolist()}")
        as_vector(self.scan_position, "scan_position")
        as_vector(self.drop_center, "drop_center", 2)
        as_vector(self.verify_position, "verify_position")
        for name in (
            "max_motion_time",
            "settle_time",
            "settle_speed",
            "hang_settle_time",
            "gripper_time",
            "success_opening",
            "pregrasp_distance",
            "scan_rate",
            "forearm_distance",
            "verify_width",
            "fold_x",
            "fold_near_x",
            "fold_height",
            "fold_hem_height",
        ):
            check_positive(getattr(self, name), name)
        for name in (
            "view_settle_time",
            "pullback_distance",
            "pickup_clearance",
            "lift_height",
            "scan_look_below",
        ):
            check_nonnegative(getattr(self, name), name)
        if self.head_camera not in ("head_rgbd", "head_stereo_left", "head_stereo_right"):
            raise InvalidInputError(
                "head_camera: expected one of ['head_rgbd', 'head_stereo_left', "
                f"'head_stereo_right'], got {self.head_camera!r}"
            )
        if self.depth_noise is not None and not isinstance(self.depth_noise, DepthNoise):
            raise InvalidInputError(
                f"depth_noise: expected a DepthNoise or None, got {type(self.depth_noise).__name__}"
            )
        if self.hold_width is not None:
            check_positive(self.hold_width, "hold_width")
        for name in ("forearm_heights", "verify_angles", "pickup_depths"):
            as_array(getattr(self, name), name, (None,), min_len=1)
        if not isinstance(self.gripper, GripperGeometry):
            raise InvalidInputError(
                f"gripper: expected a GripperGeometry, got {type(self.gripper).__name__}"
            )

    @property
    def table_top(self) -> float:
        """Height of the table top [m]."""
        return float(self.table_center[2] + self.table_half_extents[2])

    @property
    def layer_thickness(self) -> float:
        """Collision thickness of one cloth layer, ``2 * radius`` [m]."""
        return 2.0 * float(self.radius)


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


@dataclass(frozen=True, eq=False)
class Scene:
    """A compiled scene: the model, the resolved ids, the config and the shirt mesh."""

    model: mujoco.MjModel
    ids: SceneIds
    config: SimConfig
    mesh: Any
    rest_vertices: NDArray[np.float64]
    """(V, 3) vertex positions at compile time (flat shirt, world) [m]."""


def resolve_mesh(config: SimConfig) -> Any:
    """The T-shirt mesh a config asks for (custom, built at ``edge_length``, or packaged)."""
    if config.mesh is not None:
        mesh = config.mesh
    else:
        from clothfold import garment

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


def _scene_xml(cfg: SimConfig) -> str:
    text = (importlib.resources.files("clothfold.sim") / "assets" / "scene.xml").read_text()
    root = ET.fromstring(text)
    opt = root.find("option")
    opt.set("timestep", f"{float(cfg.timestep):.9g}")
    vis = root.find("visual")
    vis.find("global").set("offwidth", str(int(cfg.image_width)))
    vis.find("global").set("offheight", str(int(cfg.image_height)))
    vis.find("quality").set("shadowsize", str(int(cfg.shadow_size)))
    asset = root.find("asset")
    ET.SubElement(asset, "texture", name="shirt", type="2d", file="shirt_texture.png")
    ET.SubElement(
        asset, "material", name="shirt", texture="shirt", specular="0.05", shininess="0.1"
    )
    world = root.find("worldbody")
    table = world.find("body[@name='table']")
    table.set("pos", _fmt(cfg.table_center))
    table.find("geom").set("size", _fmt(cfg.table_half_extents))
    world.find("body[@name='head_camera']/camera").set("fovy", f"{float(cfg.head_fovy):.6g}")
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
    model = mujoco.MjModel.from_xml_string(_scene_xml(cfg), assets=assets)
    ids = _resolve_ids(model, cfg, len(V))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rest = np.array(data.flexvert_xpos, dtype=np.float64)
    if rest.shape != V.shape or np.max(np.abs(rest - V)) > 1e-5:
        raise InvalidInputError("mesh: MuJoCo did not keep the vertex order or positions")
    return Scene(model=model, ids=ids, config=cfg, mesh=mesh, rest_vertices=rest)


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
    )
