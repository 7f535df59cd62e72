"""The simulator's settings: the scene, the cameras and the skills, validated in one place.

:class:`SimConfig` has three parts, each a frozen dataclass:

* :class:`SceneConfig`: the shirt (mesh, elasticity, mass, collision radius, friction), the table,
  the gripper boxes, the physics step and the blow-up threshold (:func:`build_scene` compiles
  these);
* :class:`CameraConfig`: image size, fields of view, shadow map, which kinematic head camera the
  scene's head camera follows, depth noise;
* :class:`SkillConfig`: where and how the robot moves in its skills (reset, pick-up, scan,
  grasp, verification, fold): positions, time limits, settling, distances.

Every field can also be given and read flat on :class:`SimConfig` (``SimConfig(timestep=0.001)``,
``config.timestep``), so a config is built the same way whichever part a field lives in.
:func:`validate_field` is the single place that checks a field (type, range, shape); each part
calls it for all of its fields on construction.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from clothfold._validation import (
    as_array,
    as_vector,
    check_choice,
    check_int,
    check_nonnegative,
    check_positive,
)
from clothfold.errors import InvalidInputError
from clothfold.garment.subdivision import MAX_SUBDIVISION_LEVELS
from clothfold.grasping.gripper import GripperModel

from .cameras import DepthNoise

__all__ = [
    "CameraConfig",
    "GripperGeometry",
    "SceneConfig",
    "SimConfig",
    "SkillConfig",
    "validate_field",
]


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


# ------------------------------------------------------------------------------ validation


def _positive(v: Any, name: str) -> None:
    check_positive(v, name)


def _nonnegative(v: Any, name: str) -> None:
    check_nonnegative(v, name)


def _positive_or_none(v: Any, name: str) -> None:
    if v is not None:
        check_positive(v, name)


def _count(v: Any, name: str) -> None:
    check_int(v, name, 1)


def _shakes(v: Any, name: str) -> None:
    check_int(v, name, 0)
    if v > 20:
        raise InvalidInputError(f"{name}: expected 0 .. 20 shakes, got {v}")


def _subdivision(v: Any, name: str) -> None:
    check_int(v, name, 0)
    if v > MAX_SUBDIVISION_LEVELS:
        raise InvalidInputError(f"{name}: expected 0 .. {MAX_SUBDIVISION_LEVELS}, got {v}")


def _flag(v: Any, name: str) -> None:
    if not isinstance(v, bool | np.bool_):
        raise InvalidInputError(f"{name}: expected a bool, got {v!r}")


def _poisson(v: Any, name: str) -> None:
    if not 0.0 <= float(v) < 0.5:
        raise InvalidInputError(f"{name}: expected a value in [0, 0.5), got {v!r}")


def _degrees(v: Any, name: str) -> None:
    if not 1.0 <= float(v) <= 170.0:
        raise InvalidInputError(f"{name}: expected degrees in [1, 170], got {float(v)!r}")


def _slots(v: Any, name: str) -> None:
    check_int(v, name, 1)
    if v < 3:
        raise InvalidInputError(f"{name}: expected >= 3 (a grasp attaches a patch), got {v}")


def _point3(v: Any, name: str) -> None:
    as_vector(v, name)


def _point2(v: Any, name: str) -> None:
    as_vector(v, name, 2)


def _half_extents(v: Any, name: str) -> None:
    half = as_vector(v, name)
    if np.any(half <= 0):
        raise InvalidInputError(f"{name}: expected values > 0, got {half.tolist()}")


def _sequence(v: Any, name: str) -> None:
    as_array(v, name, (None,), min_len=1)


def _head_camera(v: Any, name: str) -> None:
    check_choice(v, name, ("head_rgbd", "head_stereo_left", "head_stereo_right"))


def _depth_noise(v: Any, name: str) -> None:
    if v is not None and not isinstance(v, DepthNoise):
        raise InvalidInputError(f"{name}: expected a DepthNoise or None, got {type(v).__name__}")


def _gripper(v: Any, name: str) -> None:
    if not isinstance(v, GripperGeometry):
        raise InvalidInputError(f"{name}: expected a GripperGeometry, got {type(v).__name__}")


FOLD_STYLES = ("lay", "compact")
"""The fold motions of :class:`clothfold.sim.fold.Fold` (``SkillConfig.fold_style``)."""


def _fold_style(v: Any, name: str) -> None:
    if v not in FOLD_STYLES:
        raise InvalidInputError(f"{name}: expected one of {FOLD_STYLES}, got {v!r}")


FOLD_HOLDS = ("forward", "upright")
"""How the grippers are turned while the ``"lay"`` fold carries and lays the shirt
(``SkillConfig.fold_hold``)."""


def _lean(v: Any, name: str) -> None:
    if not 0.0 <= float(v) <= 90.0:
        raise InvalidInputError(f"{name}: expected degrees in [0, 90], got {float(v)!r}")


def _fold_hold(v: Any, name: str) -> None:
    if v not in FOLD_HOLDS:
        raise InvalidInputError(f"{name}: expected one of {FOLD_HOLDS}, got {v!r}")


GRASP_MODELS = ("pads", "space_box")
"""What a simulated grasp holds (``SkillConfig.grasp_model``, :mod:`clothfold.sim.hands`)."""


def _grasp_model(v: Any, name: str) -> None:
    if v not in GRASP_MODELS:
        raise InvalidInputError(f"{name}: expected one of {GRASP_MODELS}, got {v!r}")


def _percentile(v: Any, name: str) -> None:
    if isinstance(v, bool) or not 0.0 <= float(v) <= 100.0:
        raise InvalidInputError(f"{name}: expected a percentile in [0, 100], got {v!r}")


def _share(v: Any, name: str) -> None:
    if isinstance(v, bool) or not 0.0 <= float(v) <= 1.0:
        raise InvalidInputError(f"{name}: expected a share in [0, 1], got {v!r}")


def _any(v: Any, name: str) -> None:
    """``mesh``: checked when the scene is built (:func:`clothfold.sim.scene.resolve_mesh`)."""


_RULES: dict[str, Callable[[Any, str], None]] = {
    # scene
    "mesh": _any,
    "edge_length": _positive_or_none,
    "young": _positive,
    "poisson": _poisson,
    "thickness": _positive,
    "damping": _nonnegative,
    "mass": _positive,
    "radius": _positive,
    "friction": _nonnegative,
    "self_collision": _flag,
    "timestep": _positive,
    "solver_tolerance": _positive,
    "air_damping": _nonnegative,
    "n_grasp_slots": _slots,
    "table_center": _point3,
    "table_half_extents": _half_extents,
    "max_speed": _positive,
    "gripper": _gripper,
    # cameras
    "image_width": _count,
    "image_height": _count,
    "head_fovy": _degrees,
    "forearm_fovy": _degrees,
    "shadow_size": _count,
    "render_subdivision": _subdivision,
    "head_camera": _head_camera,
    "depth_noise": _depth_noise,
    # skills
    "drop_center": _point2,
    "scan_position": _point3,
    "max_motion_time": _positive,
    "settle_time": _positive,
    "settle_speed": _positive,
    "hang_settle_time": _positive,
    "hang_settle_speed": _positive,
    "view_settle_time": _nonnegative,
    "gripper_time": _positive,
    "success_opening": _positive,
    "grasp_model": _grasp_model,
    "min_pad_cover": _share,
    "pregrasp_distance": _positive,
    "pullback_distance": _nonnegative,
    "approach_speed": _positive_or_none,
    "pickup_depths": _sequence,
    "pickup_candidates": _count,
    "pickup_attempts": _count,
    "pickup_clearance": _nonnegative,
    "lift_height": _nonnegative,
    "scan_rate": _positive,
    "scan_look_below": _nonnegative,
    "scan_shadows": _flag,
    "forearm_heights": _sequence,
    "forearm_distance": _positive,
    "verify_position": _point3,
    "verify_width": _positive,
    "verify_angles": _sequence,
    "verify_settle_time": _nonnegative,
    "hold_width": _positive_or_none,
    "verify_hold_width": _positive_or_none,
    "fold_x": _positive,
    "fold_near_x": _positive,
    "fold_height": _positive,
    "fold_hem_height": _positive,
    "fold_style": _fold_style,
    "fold_hold": _fold_hold,
    "fold_lean": _lean,
    "fold_length": _positive_or_none,
    "fold_speed": _positive,
    "fold_settle_time": _positive,
    "fold_release_height": _positive,
    "fold_tilt": _degrees,
    "fold_lay_back": _nonnegative,
    "fold_shakes": _shakes,
    "fold_shake_drop": _positive,
    "fold_shake_speed": _positive,
    "fold_hang_percentile": _percentile,
    "fold_hang_margin": _nonnegative,
}


def validate_field(name: str, value: Any) -> None:
    """Check one field of :class:`SimConfig` (any part) by name.

    Raises
    ------
    InvalidInputError
        Naming the field, what it expects and what it got.
    KeyError
        If ``name`` is no field of any part.
    """
    _RULES[name](value, name)


def _validate(part: Any) -> None:
    for f in dataclasses.fields(part):
        validate_field(f.name, getattr(part, f.name))


# ------------------------------------------------------------------------------ the parts


@dataclass(frozen=True)
class SceneConfig:
    """The simulated scene: shirt, table, gripper boxes and physics (lengths in metres).

    Parameters
    ----------
    mesh : TshirtMesh, str, path-like or None
        A custom shirt mesh (anything with ``vertices`` (V,3), ``faces`` (F,3), ``uv`` (T,2),
        ``face_uv`` (F,3) and ``texture`` (H,W,3) uint8), or the directory of one written by
        :func:`clothfold.garment.write_tshirt_mesh` (read when the scene is built; what a config
        file gives). ``None``: the packaged default, or a mesh built with ``edge_length``.
    edge_length : float or None
        Build the shirt with ``clothfold.build_tshirt_mesh(edge_length=...)`` (coarser is faster;
        0.06 for tests).
    young, poisson, thickness, damping : float
        Cloth elasticity (``<elasticity>``; Pa, -, m, s). ``young`` sets both the stretch
        (``young * thickness``, 25 N/m) and the bending stiffness; 2.5e4 rather than the feasibility
        study's 5e5, whose stretch stiffness locks the coarse mesh: a crumpled shirt on the table
        then stands in a heap that bears several times its own weight (``docs/simulator.md``,
        "The cloth's stiffness").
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
    solver_tolerance : float
        Tolerance of MuJoCo's CG constraint solver (``<option tolerance>``).
    air_damping : float
        Linear drag of every cloth vertex per unit mass [1/s] (each vertex dof's damping is this
        times the vertex mass): the air resistance that brings a swinging shirt to rest. 0 turns
        it off; ``docs/simulator.md`` gives the measured effect.
    n_grasp_slots : int
        Pre-declared ``connect`` equalities per gripper (the most vertices one grasp attaches),
        at least 3.
    table_center, table_half_extents : (3,) float
        Table box (world) [m]; the top is at ``table_center[2] + table_half_extents[2]``.
    max_speed : float
        Any cloth vertex faster than this [m/s] counts as a blown-up simulation.
    gripper : GripperGeometry
        Finger and palm boxes (default: those of ``clothfold.grasping.gripper.GripperModel``).
    """

    mesh: Any = None
    edge_length: float | None = None
    young: float = 2.5e4
    poisson: float = 0.3
    thickness: float = 1e-3
    damping: float = 0.01
    mass: float = 0.2
    radius: float = 0.004
    friction: float = 0.8
    self_collision: bool = True
    timestep: float = 0.005
    solver_tolerance: float = 1e-5
    air_damping: float = 1.0
    n_grasp_slots: int = 16
    table_center: tuple[float, float, float] = (0.75, 0.0, 0.275)
    table_half_extents: tuple[float, float, float] = (0.5, 0.65, 0.275)
    max_speed: float = 30.0
    gripper: GripperGeometry = field(default_factory=_default_gripper)

    def __post_init__(self) -> None:
        _validate(self)

    @property
    def table_top(self) -> float:
        """Height of the table top [m]."""
        return float(self.table_center[2] + self.table_half_extents[2])

    @property
    def layer_thickness(self) -> float:
        """Collision thickness of one cloth layer, ``2 * radius`` [m]."""
        return 2.0 * float(self.radius)


@dataclass(frozen=True)
class CameraConfig:
    """The cameras (paper Sec. IV-B: the head's stereo pair and the forearm cameras).

    Parameters
    ----------
    image_width, image_height : int
        Head and forearm camera resolution [px].
    head_fovy, forearm_fovy : float
        Vertical field of view [deg], in [1, 170]. The head camera's 70° is wider than the
        kinematic model's head cameras (45° / 60°) so that the whole hanging shirt fits at the
        scan distance (~0.65 m); a deviation standing in for the PR2's wide-angle stereo pair.
    shadow_size : int
        Shadow map size [px].
    render_subdivision : int
        Loop subdivision levels of the rendered shirt surface (0 .. 4). The cameras see a smooth
        surface whose vertices are fixed combinations of the physics vertices
        (:func:`clothfold.garment.loop_subdivision`, bound as a MuJoCo skin), so printed markers
        bend with the cloth instead of kinking along the coarse physics triangles; RGB, depth and
        the cloth mask all come from it. 0 renders the physics triangles themselves. Physics is
        the same at every level.
    head_camera : {"head_rgbd", "head_stereo_left", "head_stereo_right"}
        Which camera of the kinematic model the scene's head camera follows.
    depth_noise : DepthNoise or None
        Noise model of every depth image (None: exact depth).
    """

    image_width: int = 640
    image_height: int = 480
    head_fovy: float = 70.0
    forearm_fovy: float = 70.0
    shadow_size: int = 2048
    render_subdivision: int = 2
    head_camera: str = "head_stereo_left"
    depth_noise: DepthNoise | None = None

    def __post_init__(self) -> None:
        _validate(self)


@dataclass(frozen=True)
class SkillConfig:
    """Where and how the robot moves in its skills (lengths in metres, times in seconds).

    Parameters
    ----------
    drop_center : (2,) float
        Where :meth:`SimRobot.reset` lays the crumpled shirt down (x, y) [m], within reach.
    scan_position : (3,) float
        Where the holding gripper hangs the shirt for a scan [m].
    max_motion_time : float
        Longest allowed single motion [s]; longer plans are refused.
    settle_time, hang_settle_time, view_settle_time : float
        Time limits of the settling after a reset / lift / before each scan view [s]. A scan view is
        captured ``view_settle_time`` after the holder's turn ends (the free arm's motion after
        the turn counts towards it).
    settle_speed : float
        A reset's settling ends when no cloth vertex is faster than this [m/s].
    hang_settle_speed : float
        A settling of the hanging shirt (after a lift, a move to the scan position, before a
        view) ends once the RMS speed of the cloth vertices has stayed below this [m/s] for
        0.2 s, i.e. over both ends of a swing (a pendulum is slow only briefly at its turning
        points), or at its time limit.
    gripper_time : float
        Time to open or close the gripper [s].
    success_opening : float
        Sensed opening above which a grasp counts as a success [m] (default: half a layer).
    grasp_model : {"pads", "space_box"}
        What closing the gripper holds (:mod:`clothfold.sim.hands`). ``"pads"`` (default): the
        cloth must cover at least ``min_pad_cover`` of the pad area between the pads (a grazed
        edge slips out), and only the cloth the pads squeeze is held (one triangle per layer at
        the pads' middle) — a fingertip pinch.
        ``"space_box"``: any cloth crossing the space box between the fingers holds, and every
        crossing triangle is attached (clothfold's first model; 6–16 vertices, up to ~8 cm).
    min_pad_cover : float
        ``"pads"``: least share of the pad area with cloth between the pads for a grasp to hold,
        0 to 1.
    pregrasp_distance, pullback_distance : float
        Pre-grasp offset back along the approach axis (paper: 10 cm) and the pull-back after
        closing [m].
    approach_speed : float or None
        Peak TCP speed of the approach from the pre-grasp pose to the grasp pose [m/s] (one
        smooth motion, :meth:`~clothfold.sim.motion.Motion.execute_path`); ``None``: as fast as
        the joint speed limits allow (about 0.4 m/s over the 10 cm).
    pickup_depths : tuple of float
        Candidate depths of the TCP below the sensed highest point [m].
    pickup_clearance, lift_height : float
        The TCP's least height above the table top, and the straight lift before moving to the
        scan position [m].
    pickup_candidates, pickup_attempts : int
        How many of the highest *reachable* points a pick-up tries (points 5 cm apart, highest
        first; a point no arm can reach is passed over and not counted, up to 40 points), and
        how many grasps it tries at each (both at least 1).
    scan_rate : float
        Fastest mean turn rate of the held shirt (scan stops, :meth:`SimRobot.rotate_held`)
        [rad/s]. The default is the PR2's wrist roll speed limit (3.6 rad/s), so that the
        joint speed limits alone time the turn (the rest-to-rest profile peaks at that speed).
    scan_look_below : float
        The head looks this far below the holding TCP during a scan [m].
    scan_shadows : bool
        Also capture a shadowed head image at every scan stop (fold detection).
    forearm_heights : tuple of float
        Heights of the free arm's forearm-camera target relative to the look point, cycled over
        the scan stops (the arm moves up and down, paper Sec. IV-B) [m]. The default moves it
        once, down after the fourth of eight stops: a stop without an arm motion only waits for
        the wrist and ``view_settle_time`` (``docs/simulator.md`` has the A/B).
    forearm_distance : float
        Lateral distance of the free gripper from the hanging shirt during a scan [m].
    verify_position : (3,) float
        Middle between the two grippers during verification [m].
    verify_width : float
        Largest gripper spacing during verification and folding [m].
    verify_angles : tuple of float
        Yaw angles of the gripper pair at which verification views are taken [rad].
    verify_settle_time : float
        The shirt rests this long after the pair's turn before each verification view [s]
        (its own setting: verification's operating point is calibrated with it, the scan's
        ``view_settle_time`` can change without moving it).
    hold_width : float or None
        Gripper spacing for the fold [m], clipped to ``[0.08, verify_width]``; ``None`` keeps the
        spacing the grippers have after the last grasp (0.10–0.23 m on the labelled states). The
        default 0.24 m spreads the shoulders as for verification: the laid shirt is wider
        (``docs/simulator.md`` has the measurement).
    verify_hold_width : float or None
        Gripper spacing while the shirt is presented for verification [m], clipped likewise;
        afterwards the grippers return to the fold's spacing. The default 0.24 m (0.9 × the
        default shirt's shoulder distance) spreads the shirt so that held shoulders hang taut
        between the grippers — the paper's "the grippers are rotated to ensure the T-shirt is
        hanging correctly between both grippers" (Sec. III-B step 7); ``None`` presents it at the
        fold's spacing. ``docs/simulator.md`` has the measurement.
    fold_style : {"lay", "compact"}
        The fold motion (:meth:`SimRobot.fold`, Sec. III-B step 8). ``"lay"`` (default): the hem
        is laid on the table at ``fold_x``, the lower half drawn out flat towards the robot, the
        upper half swung over it (``docs/simulator.md`` has the measurement against the other).
        ``"compact"``: sides turned inwards, the hem touched down at ``fold_x``, back to
        ``fold_near_x`` and forwards again low over it (clothfold's first fold).
    fold_hold : {"forward", "upright"}
        ``"lay"``: how the grippers are turned while they carry and lay the shirt.
        ``"forward"`` (default): fingers forwards (+x), closing along y, tilted down by
        ``fold_tilt`` at the end of the lay-out. ``"upright"``: as the verification presents
        it (fingers up, closing along x), leaning forwards by ``fold_lean``, and turned on
        about the fold line on the last motion so that the fingers point forwards at the end
        (a grasp holds its patch rigidly: turning the fingers forwards first turns the cloth
        that leaves the patches towards the robot, and the shirt hangs slanted). Better on the
        labelled both-held states, worse on the loop's own pre-fold states;
        ``docs/simulator.md`` has both measurements.
    fold_lean : float
        ``"upright"``: how far the fingers lean forwards from vertical while the shirt is
        carried and laid out [deg] (upright, the arms do not reach ``fold_x``; 30° reaches 0.8 m
        from 0.9 to 1.35 m high).
    fold_x : float
        Where the hem comes down (x) [m]; the folded shirt lies between ``fold_x`` minus half its
        length and ``fold_x``.
    fold_length : float or None
        The shirt's hanging length from the shoulders for ``"lay"`` [m]; None: the body length
        of the garment model's size chart.
    fold_speed : float
        Peak TCP speed of the ``"lay"`` motions [m/s].
    fold_settle_time : float
        Longest wait for the hanging shirt to come to rest before it is laid down [s] (ends
        earlier by the ``hang_settle_speed`` criterion).
    fold_release_height : float
        The grippers' least height above the table on the fold's last motion [m].
    fold_tilt : float
        ``"lay"``: how far the fingers tilt down from horizontal at the end of the lay-out, where
        the grippers are closest to the robot [deg] (the arms' reach there).
    fold_lay_back : float
        ``"lay"``: how far the grippers draw back towards the robot while they lower the shirt by
        half its hanging length, as a share of that half (1: at 45°; less: steeper, the laid
        half is pushed together rather than the hem dragged along).
    fold_shakes : int
        ``"lay"``: how often the grippers drop the hanging shirt by ``fold_shake_drop`` and
        catch it again before it comes to rest over ``fold_x`` (clothfold's, not the paper's).
        Default 0: the drops swing a rolled-up shirt open, but on labelled states the folds
        came out worse on average (``docs/simulator.md``).
    fold_shake_drop : float
        How far each shake drops the grippers [m].
    fold_shake_speed : float
        Largest peak TCP speed of a shake [m/s]; the arms' joint speed limits bind first (a
        12 cm drop takes about half a second, peak about 0.4 m/s).
    fold_hang_percentile : float
        ``"lay"``: the percentile of the sensed cloth heights the head camera takes for the
        shirt's lowest point when it measures how far the shirt hangs (0: the lowest sensed
        point; more for a noisy depth camera). The hem touches the table first where the shirt
        hangs lowest: the 2nd percentile (the default until Dec 25 2026) put it 6–11 cm short,
        and the grippers pressed that much cloth onto the spot it touched
        (``docs/simulator.md``).
    fold_hang_margin : float
        ``"lay"``: added to the measured hanging length [m]: the camera does not see the
        shirt's lowest point behind it (the lowest sensed point was 0.5–6 cm short), and a hem
        set down a little above the table lays out better than one pushed onto it. With the
        defaults (0 and 3 cm) the loop's folds from its own pre-fold states scored IoU median
        0.70 against 0.65 with the 2nd percentile and no margin (``docs/simulator.md``).
    fold_near_x, fold_height, fold_hem_height : float
        ``"compact"``: the near x, the grippers' height while the sides turn inwards, and their
        height above the table when the hem touches down [m].
    """

    drop_center: tuple[float, float] = (0.6, 0.0)
    scan_position: tuple[float, float, float] = (0.7, 0.0, 1.4)
    max_motion_time: float = 20.0
    settle_time: float = 3.0
    settle_speed: float = 0.03
    hang_settle_time: float = 1.0
    hang_settle_speed: float = 0.05
    view_settle_time: float = 0.1
    gripper_time: float = 0.3
    success_opening: float = 0.004
    grasp_model: str = "pads"
    min_pad_cover: float = 0.5
    pregrasp_distance: float = 0.10
    pullback_distance: float = 0.03
    approach_speed: float | None = None
    pickup_depths: tuple[float, ...] = (0.03, 0.045, 0.06)
    pickup_candidates: int = 3
    pickup_attempts: int = 2
    pickup_clearance: float = 0.012
    lift_height: float = 0.15
    scan_rate: float = 3.6
    scan_look_below: float = 0.25
    scan_shadows: bool = True
    forearm_heights: tuple[float, ...] = (0.15, 0.15, 0.15, 0.15, -0.2, -0.2, -0.2, -0.2)
    forearm_distance: float = 0.45
    verify_position: tuple[float, float, float] = (0.6, 0.0, 1.35)
    verify_width: float = 0.3
    verify_angles: tuple[float, ...] = (-0.5, 0.0, 0.5)
    verify_settle_time: float = 0.2
    hold_width: float | None = 0.24
    verify_hold_width: float | None = 0.24
    fold_style: str = "lay"
    fold_hold: str = "forward"
    fold_lean: float = 30.0
    fold_x: float = 0.8
    fold_length: float | None = None
    fold_speed: float = 0.25
    fold_settle_time: float = 3.0
    fold_release_height: float = 0.03
    fold_tilt: float = 60.0
    fold_lay_back: float = 1.0
    fold_shakes: int = 0
    fold_shake_drop: float = 0.12
    fold_shake_speed: float = 1.0
    fold_hang_percentile: float = 0.0
    fold_hang_margin: float = 0.03
    fold_near_x: float = 0.5
    fold_height: float = 1.2
    fold_hem_height: float = 0.55

    def __post_init__(self) -> None:
        _validate(self)


_PARTS: dict[str, type[Any]] = {
    "scene": SceneConfig,
    "cameras": CameraConfig,
    "skills": SkillConfig,
}
_PART_OF: dict[str, str] = {
    f.name: part for part, cls in _PARTS.items() for f in dataclasses.fields(cls)
}
if set(_PART_OF) != set(_RULES):  # pragma: no cover - a field without a rule is a bug
    raise RuntimeError(f"SimConfig fields without a rule: {sorted(set(_PART_OF) ^ set(_RULES))}")


@dataclass(frozen=True, init=False)
class SimConfig:
    """Every variant of the simulated scene: the scene, camera and skill parts together.

    Parameters
    ----------
    scene : SceneConfig, optional
    cameras : CameraConfig, optional
    skills : SkillConfig, optional
        The parts (defaults: each part's defaults).
    **fields
        Any field of any part by its name (``timestep=0.001``, ``image_width=320``,
        ``pickup_attempts=3``); applied on top of the parts given.

    Raises
    ------
    InvalidInputError
        If a field is invalid (the message names it), or a part has the wrong type.
    TypeError
        If a keyword names no field.

    Notes
    -----
    Every field reads flat too (``config.timestep`` is ``config.scene.timestep``), and
    ``dataclasses.replace(config, field=value)`` works for flat fields.
    """

    scene: SceneConfig
    cameras: CameraConfig
    skills: SkillConfig

    def __init__(
        self,
        scene: SceneConfig | None = None,
        cameras: CameraConfig | None = None,
        skills: SkillConfig | None = None,
        **fields: Any,
    ) -> None:
        unknown = sorted(set(fields) - set(_PART_OF))
        if unknown:
            raise TypeError(f"SimConfig got an unexpected keyword argument {unknown[0]!r}")
        given = {"scene": scene, "cameras": cameras, "skills": skills}
        for name, cls in _PARTS.items():
            part = given[name]
            if part is None:
                part = cls()
            elif not isinstance(part, cls):
                raise InvalidInputError(
                    f"{name}: expected a {cls.__name__}, got {type(part).__name__}"
                )
            mine = {k: v for k, v in fields.items() if _PART_OF[k] == name}
            if mine:
                part = dataclasses.replace(part, **mine)
            object.__setattr__(self, name, part)

    def __getattr__(self, name: str) -> Any:
        # only called when normal lookup fails: the flat fields of the parts
        part = _PART_OF.get(name)
        if part is None:
            raise AttributeError(f"'SimConfig' object has no attribute {name!r}")
        return getattr(object.__getattribute__(self, part), name)

    @property
    def table_top(self) -> float:
        """Height of the table top [m]."""
        return self.scene.table_top

    @property
    def layer_thickness(self) -> float:
        """Collision thickness of one cloth layer, ``2 * radius`` [m]."""
        return self.scene.layer_thickness

    @staticmethod
    def field_names() -> tuple[str, ...]:
        """The names of all flat fields, part by part."""
        return tuple(_PART_OF)
