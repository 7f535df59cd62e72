"""Scripted scenarios from the simulator's truth: the shirt held where a test needs it.

The procedure reaches "both shoulders held" only after several grasps, and rarely reaches a near
miss on purpose. For tests and benchmarks of single stages (:mod:`clothfold.sim.stages`) these
functions put the simulated robot straight into such moments, with the simulator's own grasp
(pre-grasp, approach, the closing region, the pull-back): :func:`hang_from_vertex` hangs the
shirt from a chosen vertex, :func:`truth_grasp_pose` and :func:`grasp_vertex` pinch a chosen
vertex of the hanging shirt with the other gripper, and :func:`build_state_library` saves a
labelled set of such states (the one shipped under ``data/states``).

They read the ground truth (cloth vertex positions), so they are evaluation tooling: no
algorithm of the procedure may call them.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import mujoco
import numpy as np
from numpy.typing import NDArray

from clothfold.errors import InvalidInputError
from clothfold.experiments import held_at_shoulders
from clothfold.geodesic import mesh_geodesics
from clothfold.interface import ARMS, Arm, GraspOutcome, other_arm
from clothfold.transforms import frame_from_axes, rot_z, rotation_between

from .backend import SimRobot
from .grasp import cloth_in_closing_region
from .hands import grasp_truth, held_patch
from .kinematics.model import check_arm
from .scan import scan_rotation

__all__ = [
    "LIBRARY_KINDS",
    "TruthGraspPose",
    "VERIFICATION_KINDS",
    "VERIFICATION_SET",
    "build_state_library",
    "build_verification_set",
    "grasp_vertex",
    "hang_from_vertex",
    "library_index",
    "library_states",
    "truth_grasp_pose",
]

_UP = np.array([0.0, 0.0, 1.0])

LIBRARY_KINDS = ("hanging", "both_held", "near_miss", "two_layers")
"""The kinds of state in :func:`build_state_library`'s index."""


@dataclass(frozen=True)
class TruthGraspPose:
    """A gripper pose computed from the truth (anything with these fields is a grasp pose)."""

    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    opening: float


def _check_vertex(robot: SimRobot, vertex: Any) -> int:
    n = robot.scene.mesh.vertices.shape[0]
    if isinstance(vertex, bool) or not isinstance(vertex, (int, np.integer)) or not 0 <= vertex < n:
        raise InvalidInputError(f"vertex: expected a vertex index in [0, {n}), got {vertex!r}")
    return int(vertex)


def hang_from_vertex(
    robot: SimRobot, vertex: int, arm: str = "left", *, settle_time: float = 3.0
) -> bool:
    """Hang the shirt from ``vertex`` in the gripper of ``arm`` at the scan pose.

    Both grippers are opened and parked first; ``arm`` goes to ``SimConfig.scan_position``
    pointing up (as after a pick-up), the shirt is placed in its flat rest shape turned so that
    ``vertex`` is on top, a quarter of the finger length below the tips, with the sheet across the
    closing axis; the gripper closes (the simulator's own closing, :mod:`clothfold.sim.hands`)
    and the shirt hangs
    for ``settle_time`` [s]. Robot time starts again at 0 (as after a reset).

    Returns
    -------
    bool
        Whether ``arm`` holds the shirt afterwards (the truth says which vertices).
    """
    v = _check_vertex(robot, vertex)
    a = cast(Arm, check_arm(arm))
    if not np.isfinite(settle_time) or settle_time < 0:
        raise InvalidInputError(f"settle_time: expected a number >= 0 [s], got {settle_time!r}")
    ph = robot.physics
    ph.init_state()
    cfg = ph.config
    k = ph.kinematics
    R = scan_rotation(ph, a)
    res = k.solve_ik(a, np.asarray(cfg.scan_position, float), R, rng=0, roll_symmetric=True)
    if not res.success or res.q is None:
        raise InvalidInputError(f"arm: the scan position is out of reach of the {a} arm")
    ph.arms[a].q = res.q
    T = k.fk(a, res.q)
    ph.apply_gripper(a, T, cfg.gripper.max_opening)
    ph.update_forearm_camera(a)
    # The rest shape turned so that the vertex is on top, the sheet normal along the closing axis.
    rest = ph.scene.rest_vertices
    R0 = rotation_between(rest.mean(axis=0) - rest[v], -_UP)
    n = R0 @ np.array([0.0, 1.0, 0.0])  # the flat panels' normal (they lie apart along y)
    c = T[:3, 1]
    yaw = np.arctan2(c[1], c[0]) - np.arctan2(n[1], n[0]) if np.hypot(n[0], n[1]) > 1e-6 else 0.0
    Rc = rot_z(float(yaw)) @ R0
    # the vertex a quarter of the finger length below the tips: the cloth hanging from it fills
    # the pads (the pinch needs ``min_pad_cover`` of them) and their middle is on its triangles
    jaw = T[:3, 3] - T[:3, 0] * cfg.gripper.finger_length / 4
    X = (rest - rest[v]) @ Rc.T + jaw
    d = ph.data
    d.qpos[ph.ids.vert_qpos] = X - rest
    d.qvel[:] = 0.0
    mujoco.mj_forward(ph.model, d)
    contents = robot.hands.close(a)
    ph.grasp_truth[a] = grasp_truth(contents, ph.slots[a].held)
    if settle_time > 0:
        ph.step(settle_time)
    ph.look_at(T[:3, 3] - np.array([0.0, 0.0, cfg.scan_look_below]))
    mujoco.mj_forward(ph.model, d)
    ph.t0 = float(d.time)
    ph.warn0 = ph.warnings()
    return robot.holding(a)


def truth_grasp_pose(
    robot: SimRobot, arm: str, vertex: int, *, opening: float | None = None
) -> TruthGraspPose | None:
    """A reachable pose of ``arm`` whose closing region holds ``vertex`` where it is now.

    The closing axis is the local sheet normal (the smallest principal axis of the cloth within
    5 cm, or 1.5 mesh edges on a coarser mesh); the approach is tried from the sheet's outside
    edge inwards, from below, and from either side horizontally, in that order, each with the
    vertex three quarters, half and a quarter of the finger length behind the tips.

    Returns
    -------
    TruthGraspPose or None
        The first candidate that ``arm`` reaches and whose closing would hold the vertex where
        the cloth is now (:func:`clothfold.sim.hands.held_patch` of ``SimConfig.grasp_model``).
    """
    a = cast(Arm, check_arm(arm))
    v = _check_vertex(robot, vertex)
    g = robot.config.gripper
    o = g.max_opening if opening is None else float(opening)
    X = robot.truth(markers=False)["cloth_vertices"]
    faces = robot.scene.mesh.faces
    p = X[v]
    # the local sheet: the cloth within 5 cm, or within 1.5 mesh edges on a coarser mesh
    edges = X[faces[:, [0, 1, 2]]] - X[faces[:, [1, 2, 0]]]
    reach = max(0.05, 1.5 * float(np.median(np.linalg.norm(edges, axis=2))))
    near = X[np.linalg.norm(X - p, axis=1) < reach]
    centre = near.mean(axis=0)
    _, vec = np.linalg.eigh((near - centre).T @ (near - centre))
    normal = vec[:, 0]
    outward = p - centre
    cfg = robot.config
    candidates = [-outward, _UP, np.cross(normal, _UP), -np.cross(normal, _UP)]
    for approach in candidates:
        approach = approach - normal * (normal @ approach)
        if np.linalg.norm(approach) < 1e-6:
            continue
        approach = approach / np.linalg.norm(approach)
        R = frame_from_axes(approach, normal)
        # the vertex three quarters, half, a quarter of the finger length behind the tips: the
        # first depth at which the pads would hold it (a pinch needs ``min_pad_cover`` of them)
        for depth in (0.75, 0.5, 0.25):
            pos = p + approach * depth * g.finger_length
            inside = cloth_in_closing_region(
                X, faces, pos, R, o, finger_length=g.finger_length, finger_height=g.finger_height
            )
            held = held_patch(inside, cfg.grasp_model, cfg.min_pad_cover)
            if v not in set(held.tolist()):
                continue
            pose = TruthGraspPose(pos, R, o)
            if robot.reachable(a, pose):
                return pose
    return None


def grasp_vertex(robot: SimRobot, arm: str, vertex: int) -> GraspOutcome | None:
    """Grasp ``vertex`` of the shirt with ``arm`` (the simulator's grasp at a truth pose).

    Returns
    -------
    GraspOutcome or None
        The grasp's outcome, or None when no candidate pose of :func:`truth_grasp_pose` fits.
    """
    a = cast(Arm, check_arm(arm))
    pose = truth_grasp_pose(robot, a, vertex)
    if pose is None:
        return None
    return robot.grasp(a, pose)


@dataclass(frozen=True)
class _Spec:
    name: str
    kind: str
    holder: Arm
    hang: int | None  # a vertex to hang from, or None: the pick-up after reset(seed)
    grasp: int | None = None  # a vertex for the other gripper
    seed: int = 0


def _shoulder_pairs(
    D: NDArray[np.float64], own: int, other: int, radius: float = 0.065
) -> list[tuple[int, int]]:
    """(hang, grasp) vertex pairs near the shoulders ``own`` and ``other``, nearest first.

    Both within ``radius`` (geodesic) of their shoulder; ordered by the sum of the two distances,
    ties by vertex.
    """

    def around(v: int) -> list[int]:
        near = [int(u) for u in np.flatnonzero(D[v] <= radius)]
        return sorted(near, key=lambda u: (D[v, u], u))

    pairs = [(h, g) for h in around(own) for g in around(other)]
    pairs.sort(key=lambda p: (D[own, p[0]] + D[other, p[1]], p))
    return pairs


def _library_specs(robot: SimRobot, D: NDArray[np.float64]) -> list[list[_Spec]]:
    """Groups of candidate states: the first of a group whose truth is as labelled is kept."""
    mesh = robot.scene.mesh
    s_left, s_right = (int(s) for s in mesh.shoulder_vertices)
    hem = np.asarray(mesh.openings["hem"])
    sleeve = np.asarray(mesh.openings["left_sleeve"])
    neck = np.asarray(mesh.openings["neck"])
    # Vertices aimed at for near misses (the boundary near a shoulder is too sparse): 12-24 cm
    # from the right shoulder and nearer to it than to the held one; the held patch reaches a
    # few cm towards the shoulder, and the truth decides (10-20 cm).
    ring = [
        v
        for v in range(D.shape[0])
        if 0.12 <= D[s_right, v] <= 0.24 and D[s_left, v] > D[s_right, v] + 0.05
    ]
    ring.sort(key=lambda v: (D[s_right, v], v))
    close, far = ring[::3], ring[::-3]

    def one(name: str, kind: str, holder: Arm, hang: int | None, **kw: Any) -> list[_Spec]:
        return [_Spec(name, kind, holder, hang, **kw)]

    def near(name: str, vertices: list[int]) -> list[_Spec]:
        return [_Spec(name, "near_miss", "left", s_left, v) for v in vertices[:8]]

    def both(name: str, holder: Arm, own: int, other: int) -> list[_Spec]:
        # the shoulder vertices first, then the nearest pairs (a pinch at the shoulder vertex
        # itself can graze the seam and slip)
        pairs = _shoulder_pairs(D, own, other)[:8]
        return [_Spec(name, "both_held", holder, h, grasp=g) for h, g in pairs]

    hem_points = [int(hem[round(f * len(hem))]) for f in (0.25, 0.3, 0.2, 0.35, 0.15)]
    return [
        one("hanging_left_shoulder", "hanging", "left", s_left),
        one("hanging_hem_corner", "hanging", "right", int(hem[0])),
        one("hanging_sleeve", "hanging", "left", int(sleeve[len(sleeve) // 2])),
        one("hanging_neck_back", "hanging", "right", int(neck[3 * len(neck) // 4])),
        [_Spec("hanging_pickup", "hanging", "left", None, seed=s) for s in (100, 101, 102)],
        both("both_held_left_right", "left", s_left, s_right),
        both("both_held_right_left", "right", s_right, s_left),
        near("near_miss_close", close),
        near("near_miss_far", far),
        [_Spec("two_layers_hem", "two_layers", "left", s_left, v) for v in hem_points],
    ]


def _labels(robot: SimRobot, D: NDArray[np.float64], tolerance: float) -> dict[str, Any]:
    mesh = robot.scene.mesh
    shoulders = [int(s) for s in mesh.shoulder_vertices]
    t = robot.truth(markers=False)
    held: dict[str, list[int]] = {
        a: [int(i) for i in (t["held_vertices"].get(a) or [])] for a in ARMS
    }
    grasp = t.get("grasp", {})
    return {
        "held": held,
        "holding": {a: bool(robot.holding(a)) for a in ARMS},
        "shoulder_distance_m": {
            a: [round(float(min(D[s, v] for v in held[a])), 4) for s in shoulders]
            if held[a]
            else None
            for a in ARMS
        },
        "n_layers": {a: (grasp.get(a) or {}).get("n_layers") for a in ARMS},
        "truly_at_shoulders": held_at_shoulders(held, D, shoulders, tolerance),
    }


def _as_labelled(
    kind: str,
    holder: Arm,
    labels: dict[str, Any],
    tolerance: float,
    near_range: tuple[float, float] = (0.10, 0.20),
) -> bool:
    """Whether the truth is what ``kind`` promises (module docstring of the library)."""
    holding = [a for a in ARMS if labels["holding"][a]]
    if kind == "hanging":
        return holding == [holder]
    if len(holding) != 2:
        return False
    free = other_arm(holder)
    d_holder = min(labels["shoulder_distance_m"][holder])
    d_free = labels["shoulder_distance_m"][free]
    if kind == "both_held":
        return bool(labels["truly_at_shoulders"])
    if kind == "near_miss":  # the holder at a shoulder, the other 10-20 cm from the other one
        k = int(np.argmin(labels["shoulder_distance_m"][holder]))
        return d_holder <= tolerance and near_range[0] <= d_free[1 - k] <= near_range[1]
    return (labels["n_layers"][free] or 0) >= 2  # two_layers


def _library_setup(
    out_dir: str | os.PathLike[str], robot: SimRobot | None
) -> tuple[Path, SimRobot, NDArray[np.float64]]:
    """The output directory (created), the simulator (default ``SimRobot()``) and its table."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    robot = SimRobot() if robot is None else robot
    if not isinstance(robot, SimRobot):
        raise InvalidInputError(f"robot: expected a SimRobot or None, got {type(robot).__name__}")
    return out, robot, mesh_geodesics(robot.scene.mesh)


def build_state_library(
    out_dir: str | os.PathLike[str],
    *,
    robot: SimRobot | None = None,
    tolerance: float = 0.05,
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Build the labelled state library: each state as ``<name>.npz`` and ``index.json``.

    The states (kinds in :data:`LIBRARY_KINDS`): ``hanging`` — the shirt hanging from a
    shoulder, a hem corner, a sleeve and the neck's back, and after a real pick-up;
    ``both_held`` — both shoulders held (either arm first); ``near_miss`` — one gripper at a
    shoulder, the other holding the shirt 10-20 cm (its nearest held vertex, geodesic) from the
    other shoulder (one aimed from each end of the range); ``two_layers`` — one gripper at a
    shoulder, the other pinching the hem's two layers. A state is kept only when its truth is
    what its kind promises (the first of a few candidates that is). Each index entry has the
    truth labels: held vertices per arm, their geodesic distances to the two shoulders, the
    layers in each gripper and whether the shoulders are truly held.

    Parameters
    ----------
    out_dir : path-like
        Created if missing; files of the same names are replaced.
    robot : SimRobot, optional
        The simulator (default ``SimRobot()``: the default scene, which the shipped library is
        for).
    tolerance : float
        Geodesic distance within which a held vertex counts as the shoulder [m].
    progress : callable, optional
        Called with each candidate's name as it is tried.

    Returns
    -------
    list of dict
        The index entries (also written to ``index.json``).
    """
    out, robot, D = _library_setup(out_dir, robot)
    entries = []
    for group in _library_specs(robot, D):
        for spec in group:
            if progress is not None:
                progress(spec.name)
            entry = _try_spec(robot, spec, D, tolerance)
            if entry is not None:
                robot.save_state(out / entry["file"], name=spec.name, info=entry)
                entries.append(entry)
                break
    index = {"fingerprint": robot.scene.fingerprint, "tolerance": tolerance, "states": entries}
    tmp = out / ".index.json.tmp"
    tmp.write_text(json.dumps(index, indent=1))
    tmp.replace(out / "index.json")
    return entries


def _try_spec(
    robot: SimRobot,
    spec: _Spec,
    D: NDArray[np.float64],
    tolerance: float,
    near_range: tuple[float, float] = (0.10, 0.20),
) -> dict[str, Any] | None:
    holder: Arm
    if spec.hang is None:
        robot.reset(spec.seed)
        picked = robot.pick_up_highest_point()
        if picked is None:
            return None
        holder = picked
    else:
        holder = spec.holder
        if not hang_from_vertex(robot, spec.hang, holder):
            return None
    outcome = None
    if spec.grasp is not None:
        robot.step(1.0)
        outcome = grasp_vertex(robot, other_arm(holder), spec.grasp)
        if outcome is None or not outcome.success:
            return None
        robot.step(0.5)
    if robot.fault:
        return None
    labels = _labels(robot, D, tolerance)
    if not _as_labelled(spec.kind, holder, labels, tolerance, near_range):
        return None
    return {
        "name": spec.name,
        "kind": spec.kind,
        "file": f"{spec.name}.npz",
        "holder": holder,
        "hang_vertex": spec.hang,
        "seed": spec.seed if spec.hang is None else None,
        "grasp_vertex": spec.grasp,
        **labels,
    }


VERIFICATION_KINDS = ("both_held", "near_miss", "two_layers")
"""The kinds of state in :func:`build_verification_set`."""


def _verification_specs(robot: SimRobot, D: NDArray[np.float64]) -> dict[str, list[_Spec]]:
    """Candidates per kind, in the order they are tried (varied holders and vertices)."""
    mesh = robot.scene.mesh
    sh = [int(s) for s in mesh.shoulder_vertices]
    arms: tuple[Arm, Arm] = ("left", "right")

    both: list[_Spec] = []
    near: list[_Spec] = []
    layers: list[_Spec] = []
    per_arm: list[list[_Spec]] = []
    for i, holder in enumerate(arms):
        own, other = sh[i], sh[1 - i]  # the holder's shoulder is the one on its side
        pairs = _shoulder_pairs(D, own, other)
        per_arm.append(
            [
                _Spec(f"both_held_{holder}_{k:02d}", "both_held", holder, h, g)
                for k, (h, g) in enumerate(pairs)
            ]
        )
    for k in range(max(len(x) for x in per_arm)):  # the arms in turn
        both.extend(x[k] for x in per_arm if k < len(x))
    ring = {
        i: sorted(
            (
                v
                for v in range(D.shape[0])
                if 0.06 <= D[sh[1 - i], v] <= 0.24 and D[sh[i], v] > D[sh[1 - i], v] + 0.05
            ),
            key=lambda v: (D[sh[1 - i], v], v),
        )
        for i in range(2)
    }
    for k in range(40):
        for i, holder in enumerate(arms):
            r = ring[i]
            v = r[(k * 7) % len(r)]
            near.append(_Spec(f"near_miss_{holder}_{k:02d}", "near_miss", holder, sh[i], v))
    hem = np.asarray(mesh.openings["hem"])
    fractions = (0.2, 0.3, 0.7, 0.8, 0.25, 0.75, 0.15, 0.85, 0.35, 0.65, 0.1, 0.9)
    for k, f in enumerate(fractions):
        for i, holder in enumerate(arms):
            v = int(hem[round(f * (len(hem) - 1))])
            layers.append(_Spec(f"two_layers_{holder}_{k:02d}", "two_layers", holder, sh[i], v))
    return {"both_held": both, "near_miss": near, "two_layers": layers}


def build_verification_set(
    out_dir: str | os.PathLike[str],
    *,
    robot: SimRobot | None = None,
    per_kind: dict[str, int] | None = None,
    tolerance: float = 0.05,
    near_range: tuple[float, float] = (0.05, 0.20),
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Build a labelled set of two-gripper states for measuring the verification (Sec. III-B 7).

    Like :func:`build_state_library`, but many states per kind (:data:`VERIFICATION_KINDS`):
    ``both_held`` — each gripper at a different shoulder (hung from and grasped at vertices
    within 6.5 cm of the shoulders, either arm holding first); ``near_miss`` — one gripper at its
    shoulder, the other ``near_range`` (geodesic, truth) from the other shoulder; ``two_layers``
    — one gripper at its shoulder, the other pinching the hem's two layers (the paper's one false
    positive). Candidates are tried in a fixed order and every one whose truth is as labelled,
    and whose held vertices differ from every state kept, is kept until ``per_kind`` of the kind
    are; resumable: states already in ``out_dir``'s index
    are kept and not tried again.

    Parameters
    ----------
    out_dir : path-like
        Created if missing; ``index.json`` lists the states (the format of the library).
    robot : SimRobot, optional
        The simulator (default ``SimRobot()``).
    per_kind : dict, optional
        States wanted per kind (default 16 both held, 16 near misses, 8 two layers).
    tolerance : float
        Geodesic distance within which a held vertex counts as the shoulder [m].
    near_range : (float, float)
        Geodesic distance range [m] of a near miss's free gripper from the other shoulder.
    progress : callable, optional
        Called with each candidate's name as it is tried.

    Returns
    -------
    list of dict
        The index entries.
    """
    want = {"both_held": 16, "near_miss": 16, "two_layers": 8}
    if per_kind is not None:
        unknown = set(per_kind) - set(VERIFICATION_KINDS)
        if unknown:
            raise InvalidInputError(
                f"per_kind: expected keys among {list(VERIFICATION_KINDS)}, got {sorted(unknown)}"
            )
        want.update(per_kind)
    lo, hi = (float(x) for x in near_range)
    if not 0 <= lo <= hi:
        raise InvalidInputError(f"near_range: expected 0 <= lo <= hi, got {near_range!r}")
    out, robot, D = _library_setup(out_dir, robot)
    entries: list[dict[str, Any]] = []
    tried: set[str] = set()
    if (out / "index.json").is_file():
        old = json.loads((out / "index.json").read_text())
        if old.get("fingerprint") == robot.scene.fingerprint:
            entries = [e for e in old["states"] if (out / e["file"]).is_file()]
            tried = set(old.get("tried", []))
    index = {"fingerprint": robot.scene.fingerprint, "tolerance": tolerance}

    def write() -> None:
        tmp = out / ".index.json.tmp"
        tmp.write_text(json.dumps({**index, "states": entries, "tried": sorted(tried)}, indent=1))
        tmp.replace(out / "index.json")

    for kind, specs in _verification_specs(robot, D).items():
        for spec in specs:
            if sum(e["kind"] == kind for e in entries) >= want[kind]:
                break
            if spec.name in tried:
                continue
            if progress is not None:
                progress(spec.name)
            entry = _try_spec(robot, spec, D, tolerance, (lo, hi))
            tried.add(spec.name)
            if entry is not None and any(
                e["held"] == entry["held"] and e["holder"] == entry["holder"] for e in entries
            ):
                entry = None  # the same configuration as one kept already
            if entry is not None:
                robot.save_state(out / entry["file"], name=spec.name, info=entry)
                entries.append(entry)
            write()
    write()
    return entries


VERIFICATION_SET = "verification_states"
"""Name of the packaged labelled two-gripper set (``data/verification_states``, built by
:func:`build_verification_set`): pass it as ``directory`` to :func:`library_index` and
:func:`library_states`."""


def library_index(directory: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The state library's index (default: the packaged ``data/states``).

    ``directory`` is a library directory, or :data:`VERIFICATION_SET` for the packaged
    verification set.
    """
    from clothfold._resources import data_dirs

    if directory is None or str(directory) == VERIFICATION_SET:
        name = "states" if directory is None else VERIFICATION_SET
        dirs: Sequence[Path] = [d / name for d in data_dirs()]
    else:
        dirs = [Path(directory)]
    for d in dirs:
        f = d / "index.json"
        if f.is_file():
            index = json.loads(f.read_text())
            index["directory"] = str(d)
            return dict(index)
    where = [str(d) for d in dirs]
    raise InvalidInputError(
        f"directory: expected a state library with an index.json, got none in {where}"
    )


def library_states(
    kind: str | None = None, directory: str | os.PathLike[str] | None = None
) -> list[Path]:
    """Paths of the library's states, all or one ``kind`` (:data:`LIBRARY_KINDS`)."""
    if kind is not None and kind not in LIBRARY_KINDS:
        raise InvalidInputError(
            f"kind: expected one of {list(LIBRARY_KINDS)} or None, got {kind!r}"
        )
    index = library_index(directory)
    d = Path(index["directory"])
    return [d / e["file"] for e in index["states"] if kind is None or e["kind"] == kind]
