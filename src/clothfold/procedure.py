"""The folding procedure of the paper's Fig. 1 / Sec. III-B, over the robot protocol.

1. pick up the shirt at its highest point;
2. scan it (turn the holding gripper 360°, capture views);
3. estimate the held vertex from the markers (Sec. V);
4. rank the observed points greedily by geodesic distance to the shoulders (Sec. III-B step 4);
5. for each candidate point, best first: segment the cloud at the folds, sample gripper poses,
   score them, keep those the free arm can reach — turning the held shirt if that helps (step 6);
6. execute the best; on success the other gripper releases, unless the two grippers now believe to
   hold the two shoulders;
7. verify (both held vertices estimated while the shirt hangs between the grippers); on failure go
   back to scanning;
8. fold.

The procedure only decides; seeing and planning are pluggable (:class:`Perceiver`,
:class:`GraspPlanner`, a policy with a ``rank`` method), so it runs on the simulator, on a real
robot and on a scripted fake in the tests. Every step is recorded in an :class:`EpisodeRecord`.

Extensions beyond the paper (stated here, as the paper leaves them open): a grasp budget and time
limits per episode; a rescan after a failed grasp (the failed approach may have moved the cloth);
a dropped shirt is picked up again; a robot fault ends the episode with its reason.
"""

from __future__ import annotations

import inspect
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ._validation import as_rng, check_positive
from .errors import InvalidInputError
from .estimation import DEFAULT_SHOULDER_TOLERANCE
from .interface import Arm, PoseLike, Robot, View, other_arm
from .policy import GraspPointPolicy

__all__ = [
    "Observation",
    "Perceiver",
    "GraspPlanner",
    "ProcedureConfig",
    "StepRecord",
    "EpisodeRecord",
    "FoldingProcedure",
    "rotate_pose_about_z",
    "first_reachable_pose",
]


@dataclass(frozen=True, eq=False)
class Observation:
    """What one scan tells about the hanging shirt, in the holding gripper's frame."""

    marker_ids: NDArray[np.int64]
    """(K,) ids of the markers seen."""
    marker_positions: NDArray[np.float64]
    """(K, 3) fused marker positions, holding gripper frame [m]."""
    gripper_pose: NDArray[np.float64]
    """(4, 4) world pose of the holding gripper the frame refers to (at the end of the scan)."""
    points: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    """(N, 3) registered cloth points, holding gripper frame [m]."""
    normals: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    """(N, 3) unit normals of ``points``."""
    fold_lines: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2, 3)))
    """(L, 2, 3) 3D fold lines ``(a_j, b_j)``, holding gripper frame."""
    info: dict[str, Any] = field(default_factory=dict)
    """Timings and counts of the perception steps."""


class Perceiver(Protocol):
    """Turns the views of a scan into an :class:`Observation` (paper Sec. IV, VI-A)."""

    def __call__(self, views: Sequence[View], arm: Arm) -> Observation:
        """Observation in the frame of the gripper of ``arm``."""
        ...


class GraspPlanner(Protocol):
    """Valid, scored gripper poses near a point (paper Sec. VI-A..C), best first."""

    def __call__(
        self, observation: Observation, grasp_point: NDArray[np.float64], rng: np.random.Generator
    ) -> list[PoseLike]:
        """Poses in the holding gripper's frame, best first (may be empty)."""
        ...


Estimator = Callable[..., Any]
"""Maps an observation to an estimate with ``.vertex`` (paper Sec. V) or ``None``.

Called as ``estimate(observation)``; an estimator whose signature has a ``target_vertex``
parameter is called as ``estimate(observation, target_vertex=v)`` when the holding gripper got
the shirt by grasping at vertex ``v`` (None after a pick-up), see
:class:`~clothfold.pipeline.MarkerEstimator`."""


@dataclass(frozen=True)
class ProcedureConfig:
    """Limits and settings of one folding episode."""

    n_views: int = 8
    """Stops of the 360° scan (Sec. IV-B)."""
    max_grasps: int = 20
    """Grasp budget per episode (the paper's worst run needed 15)."""
    max_robot_time: float = 3600.0
    """Robot-time limit per episode [s]."""
    max_wall_time: float = 3600.0
    """Wall-clock limit per episode [s]."""
    max_candidates: int = 8
    """Grasp points tried per cycle before rescanning (Sec. III-B step 5)."""
    max_pickups: int = 3
    """Pick-up attempts (first one and after drops)."""
    max_verifications: int = 3
    """Verification attempts before giving up."""
    max_failed_scans: int = 3
    """Consecutive scans without an estimate before giving up."""
    max_idle_cycles: int = 3
    """Consecutive scan cycles without any reachable valid pose before giving up."""
    shoulder_tolerance: float = DEFAULT_SHOULDER_TOLERANCE
    """Geodesic distance [m] within which a held vertex counts as a shoulder."""
    turn_angles: tuple[float, ...] = (np.pi / 2, -np.pi / 2, np.pi)
    """Turns of the held shirt tried when a pose is out of reach (Sec. III-B step 6) [rad]."""
    max_reach_checks: int = 25
    """Best-ranked poses of a grasp point whose reachability is checked, per turn (IK is the
    expensive part of planning; see :func:`first_reachable_pose`)."""
    reobserve: bool = True
    """Extension, on by default: plan each grasp on what the camera sees *now* rather than on the
    cloud registered from all scan stops. The hanging shirt keeps swinging and twisting between
    stops (in the simulator ~3 cm RMS in the gripper frame), so a pose planned on the fused cloud
    often closes on air. The grasp point is planned on the scan's last stop (the shirt as it
    hangs when the grasp starts) when that view sees the point's marker or has cloud around its
    fused position; otherwise the held shirt is first turned so that the point faces the camera
    and looked at again (a one-stop ``robot.scan(arm, 1)``); a point still neither seen nor
    covered is skipped (the step records ``located="lost"``). After a turn for reach (Sec. III-B
    step 6) the point is looked at and planned again. ``False``: the paper's single plan on the
    scan's observation."""
    fresh_radius: float = 0.03
    """``reobserve``: the last view "covers" a point with ``fresh_min_points`` cloud points
    within this distance of it [m]."""
    fresh_min_points: int = 10
    """``reobserve``: see ``fresh_radius``."""
    face_min_angle: float = np.deg2rad(20.0)
    """``reobserve``: smaller turns towards the camera are not worth a new look [rad]."""
    keep_shoulder: bool = True
    """Extension, on by default (``False``: the paper, which releases the other gripper after
    every successful grasp): when the holding gripper is believed at a shoulder and the new grasp
    is not believed at the other one, release the *new* grasp instead, keep the shoulder, and do
    not try that point again while the same gripper holds the shirt. In the simulator the paper's
    rule walks back and forth between points ~12 cm from either shoulder (Sec. VII-B: "very close
    but not close enough"), losing a held shoulder each time."""
    target_tolerance: float = 0.15
    """Extension: while one gripper is believed at a shoulder, a successful grasp *aimed* within
    this geodesic distance [m] of the other shoulder goes to verification (Sec. III-B step 7),
    which estimates both held points and decides. A grasp holds a patch around its aim (in the
    simulator a grasp aimed 12 cm from a shoulder held the shoulder vertex itself), so the aim
    alone says too little; the paper's test is the aim at the shoulder."""

    def __post_init__(self) -> None:
        for name in (
            "n_views",
            "max_grasps",
            "max_candidates",
            "max_pickups",
            "fresh_min_points",
            "max_reach_checks",
        ):
            if int(getattr(self, name)) < 1:
                raise InvalidInputError(
                    f"{name}: expected an integer >= 1, got {getattr(self, name)}"
                )
        for name in (
            "max_robot_time",
            "max_wall_time",
            "shoulder_tolerance",
            "fresh_radius",
            "target_tolerance",
        ):
            check_positive(getattr(self, name), name)


@dataclass
class StepRecord:
    """One step of an episode."""

    kind: str
    """"pickup", "scan", "estimate", "plan", "grasp", "release", "verify", "fold"."""
    robot_time: float
    """Robot time the step took [s]."""
    wall_time: float
    """Compute wall time the step took [s]."""
    info: dict[str, Any] = field(default_factory=dict)


@dataclass
class EpisodeRecord:
    """Everything that happened in one episode."""

    success: bool = False
    """The shirt was folded after a positive verification."""
    reason: str = ""
    """Why the episode ended ("folded", "grasp budget exhausted", "robot fault: ...", ...)."""
    steps: list[StepRecord] = field(default_factory=list)
    grasps: int = 0
    """Grasps executed (pick-ups not counted, as the paper's Table I counts regrasps)."""
    failed_grasps: int = 0
    pickups: int = 0
    robot_time: float = 0.0
    wall_time: float = 0.0
    estimates: list[dict[str, Any]] = field(default_factory=list)
    """Held-vertex estimates: arm, vertex and, where the robot has ground truth, the true ones."""
    seed: int | None = None
    """The episode's seed, when run by :mod:`clothfold.experiments`."""
    fold_quality: dict[str, float] = field(default_factory=dict)
    """Coverage / IoU of the folded shirt against the ideal outline (simulator only)."""

    @property
    def failed_grasp_share(self) -> float:
        """Failed / executed grasps (0 when none were executed)."""
        return self.failed_grasps / self.grasps if self.grasps else 0.0

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly copy."""
        d = asdict(self)
        d["failed_grasp_share"] = self.failed_grasp_share
        return _jsonable(d)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def rotate_pose_about_z(pose_world: NDArray[np.float64], centre: NDArray[np.float64], angle: float):
    """(4, 4) pose turned by ``angle`` about the vertical axis through ``centre`` (world)."""
    c, s = np.cos(angle), np.sin(angle)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = np.eye(4)
    out[:3, :3] = Rz @ pose_world[:3, :3]
    out[:3, 3] = Rz @ (pose_world[:3, 3] - centre) + centre
    return out


@dataclass(frozen=True)
class _WorldPose:
    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    opening: float
    source: Any = None


def _pose_matrix(pose: PoseLike) -> NDArray[np.float64]:
    T = np.eye(4)
    T[:3, :3] = np.asarray(pose.rotation, dtype=float)
    T[:3, 3] = np.asarray(pose.position, dtype=float)
    return T


def first_reachable_pose(
    robot: Robot,
    arm: Arm,
    poses: Sequence[PoseLike],
    gripper_pose: NDArray[np.float64],
    *,
    turn_angles: Sequence[float] = (),
    max_poses: int | None = None,
) -> tuple[PoseLike | None, float]:
    """The first pose (best first) that ``arm`` reaches, as is or after turning the held shirt.

    Sec. III-B step 6: "The T-shirt may be rotated by the holding gripper such that the other
    grasping gripper can reach the computed pose." Poses are given in the holding gripper's frame
    (whose world pose is ``gripper_pose``); every pose is tried unturned first, then turned about
    the vertical axis through the holding gripper by each of ``turn_angles`` in turn.

    Only the first ``max_poses`` poses are checked (``None``: all). Every check is an IK
    problem, and the sampler returns many near-duplicate poses (back-offs × rolls): on the
    simulator checking 170 poses under four turns took ~20 s, most of a planning step.

    Returns
    -------
    (pose, angle)
        The reachable pose in the world frame and the turn [rad] it needs, or ``(None, 0.0)``.
    """
    if max_poses is not None:
        if isinstance(max_poses, bool) or not isinstance(max_poses, int | np.integer):
            raise InvalidInputError(
                f"max_poses: expected an integer >= 1 or None, got {max_poses!r}"
            )
        if max_poses < 1:
            raise InvalidInputError(f"max_poses: expected an integer >= 1 or None, got {max_poses}")
        poses = list(poses)[: int(max_poses)]
    G = np.asarray(gripper_pose, dtype=float)
    world = [(G @ _pose_matrix(p), float(p.opening), p) for p in poses]
    for angle in (0.0, *turn_angles):
        for T, opening, src in world:
            Tr = T if angle == 0.0 else rotate_pose_about_z(T, G[:3, 3], angle)
            cand = _WorldPose(Tr[:3, 3].copy(), Tr[:3, :3].copy(), opening, src)
            if robot.reachable(arm, cand):
                return cand, float(angle)
    return None, 0.0


def _last_stop(views: Sequence[View]) -> list[View]:
    """The views of a scan's last stop: those taken at the last view's gripper pose."""
    views = list(views)
    if not views:
        return []
    G = getattr(views[-1], "gripper_pose", None)
    if G is None:
        return views[-1:]
    G = np.asarray(G, dtype=float)
    return [
        v
        for v in views
        if getattr(v, "gripper_pose", None) is not None
        and np.allclose(np.asarray(v.gripper_pose, dtype=float), G, atol=1e-6)
    ]


class FoldingProcedure:
    """The paper's procedure (Fig. 1) as a policy-agnostic loop over a :class:`Robot`.

    Parameters
    ----------
    robot : Robot
        The robot (simulated or real).
    shoulders : (2,) int
        Mesh vertices of the left and right shoulder (``TshirtMesh.shoulder_vertices``).
    geodesics : (V, V) array
        Geodesic distances between all mesh vertices [m].
    marker_vertices : dict[int, int]
        Marker id → mesh vertex.
    perceive : Perceiver
        Views → :class:`Observation`.
    estimate : callable
        :class:`Observation` → estimate with ``.vertex`` (Sec. V), or ``None`` if too few markers.
    plan : GraspPlanner
        Observation + grasp point → poses in the gripper frame, best first.
    policy : GraspPointPolicy
        Ranks candidate vertices (greedy by default in :func:`clothfold.run_episode`).
    config : ProcedureConfig, optional
    truth : callable, optional
        Returns the simulator's ground truth (``dict`` with ``held_vertices`` by arm), for the
        record only; the decisions never read it.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        shoulders: Sequence[int],
        geodesics: NDArray[np.floating],
        marker_vertices: dict[int, int],
        perceive: Perceiver,
        estimate: Estimator,
        plan: GraspPlanner,
        policy: GraspPointPolicy,
        config: ProcedureConfig | None = None,
        truth: Callable[[], dict[str, Any]] | None = None,
    ) -> None:
        geodesics = np.asarray(geodesics)
        if geodesics.ndim != 2 or geodesics.shape[0] != geodesics.shape[1]:
            raise InvalidInputError(f"geodesics: expected shape (V, V), got {geodesics.shape}")
        if len(shoulders) != 2:
            raise InvalidInputError(f"shoulders: expected 2 vertices, got {len(shoulders)}")
        self.robot = robot
        self.shoulders = (int(shoulders[0]), int(shoulders[1]))
        self.geodesics = geodesics
        self.marker_vertices = dict(marker_vertices)
        self.perceive = perceive
        self.estimate = estimate
        self.plan = plan
        self.policy = policy
        self.config = config or ProcedureConfig()
        self.truth = truth
        self._on_step: Callable[[StepRecord], None] | None = None
        self._targets: dict[str, int | None] = {}
        self._futile: set[int] = set()  # keep_shoulder: points not to grasp again for now
        try:
            self._estimate_takes_target = "target_vertex" in inspect.signature(estimate).parameters
        except (TypeError, ValueError):  # builtins and the like: plain estimate(obs)
            self._estimate_takes_target = False

    # -- helpers -------------------------------------------------------------------------------
    def _at_shoulder(self, vertex: int, tolerance: float | None = None) -> int | None:
        d = self.geodesics[list(self.shoulders), vertex]
        i = int(np.argmin(d))
        tol = self.config.shoulder_tolerance if tolerance is None else tolerance
        return i if d[i] <= tol else None

    def _estimate(self, obs: Observation, arm: Arm) -> Any:
        target = self._targets.get(arm)
        if target is not None and self._estimate_takes_target:
            return self.estimate(obs, target_vertex=target)
        return self.estimate(obs)

    def _release(self, rec: EpisodeRecord, arm: Arm) -> None:
        t0, w0 = self.robot.time, _time.perf_counter()
        self.robot.release(arm)
        self._targets[arm] = None
        self._record(rec, "release", t0, w0, arm=arm)

    def _record(self, rec: EpisodeRecord, kind: str, t0: float, w0: float, **info: Any) -> None:
        step = StepRecord(kind, self.robot.time - t0, _time.perf_counter() - w0, _jsonable(info))
        rec.steps.append(step)
        if self._on_step is not None:
            self._on_step(step)

    def _over_limits(self, rec: EpisodeRecord, wall_start: float) -> str:
        if self.robot.fault:
            return f"robot fault: {self.robot.fault}"
        if rec.grasps >= self.config.max_grasps:
            return "grasp budget exhausted"
        if self.robot.time > self.config.max_robot_time:
            return "robot time limit"
        if _time.perf_counter() - wall_start > self.config.max_wall_time:
            return "wall time limit"
        return ""

    def _truth_held(self, arm: Arm) -> list[int] | None:
        if self.truth is None:
            return None
        held = self.truth().get("held_vertices", {}).get(arm)
        return None if held is None else [int(v) for v in held]

    # -- the loop ------------------------------------------------------------------------------
    def run(
        self,
        *,
        rng: np.random.Generator | int | None = None,
        on_step: Callable[[StepRecord], None] | None = None,
    ) -> EpisodeRecord:
        """Run one episode from the shirt lying on the table to folded (or a documented end).

        Parameters
        ----------
        rng : numpy.random.Generator or int, optional
            Every random choice of the procedure (grasp sampling) comes from it.
        on_step : callable, optional
            Called with each :class:`StepRecord` as soon as the step ends (logging, progress).

        Returns
        -------
        EpisodeRecord
        """
        if on_step is not None and not callable(on_step):
            raise InvalidInputError(
                f"on_step: expected a callable or None, got {type(on_step).__name__}"
            )
        self._on_step = on_step
        self._targets = {}
        self._futile = set()
        rng = as_rng(rng)
        cfg = self.config
        rec = EpisodeRecord()
        wall_start = _time.perf_counter()
        t_start = self.robot.time

        def finish(reason: str, success: bool = False) -> EpisodeRecord:
            rec.reason, rec.success = reason, success
            rec.robot_time = self.robot.time - t_start
            rec.wall_time = _time.perf_counter() - wall_start
            return rec

        arm = self._pick_up(rec)
        if arm is None:
            return finish(self._over_limits(rec, wall_start) or "pick-up failed")
        failed_scans = 0
        idle_cycles = 0
        verifications = 0
        while True:
            reason = self._over_limits(rec, wall_start)
            if reason:
                return finish(reason)
            if not self.robot.holding(arm):  # dropped: pick it up again
                arm = self._pick_up(rec)
                if arm is None:
                    return finish(self._over_limits(rec, wall_start) or "pick-up failed")
                continue
            t0, w0 = self.robot.time, _time.perf_counter()
            views = self.robot.scan(arm, cfg.n_views)
            self._record(rec, "scan", t0, w0, arm=arm, n_views=len(views))
            if self.robot.fault:
                continue
            w0 = _time.perf_counter()
            obs = self.perceive(views, arm)
            est = self._estimate(obs, arm)
            info: dict[str, Any] = {
                "arm": arm,
                "n_markers": len(obs.marker_ids),
                "marker_ids": sorted(int(i) for i in obs.marker_ids),
                **obs.info,
            }
            if est is not None:
                info["vertex"] = int(est.vertex)
                truth = self._truth_held(arm)
                rec.estimates.append(
                    {"arm": arm, "vertex": int(est.vertex), "true_vertices": truth}
                )
            self._record(rec, "estimate", self.robot.time, w0, **info)
            if est is None:
                failed_scans += 1
                if failed_scans >= cfg.max_failed_scans:
                    return finish("too few markers to estimate the held point")
                continue
            failed_scans = 0
            held_vertex = int(est.vertex)
            grasps_before = rec.grasps
            outcome = self._regrasp(rec, arm, obs, held_vertex, rng, views)
            if outcome is None:  # no reachable valid pose, or the grasp failed: rescan
                idle_cycles = 0 if rec.grasps > grasps_before else idle_cycles + 1
                if idle_cycles >= cfg.max_idle_cycles:
                    return finish("no reachable valid grasp pose")
                continue
            idle_cycles = 0
            new_arm, both = outcome
            if not both:
                if cfg.keep_shoulder and self._at_shoulder(held_vertex) is not None:
                    self._futile.add(int(self._targets.get(new_arm) or -1))
                    self._release(rec, new_arm)  # keep the shoulder
                    continue
                self._release(rec, arm)
                self._futile = set()
                arm = new_arm
                continue
            # Both grippers believed to hold the shoulders: verify (step 7).
            verifications += 1
            ok, keep = self._verify(rec, prefer=arm)
            if ok:
                t0, w0 = self.robot.time, _time.perf_counter()
                folded = bool(self.robot.fold())
                self._record(rec, "fold", t0, w0, ran=folded)
                if self.robot.fault:
                    return finish(f"robot fault: {self.robot.fault}")
                return finish("folded" if folded else "fold failed", success=folded)
            if verifications >= cfg.max_verifications:
                return finish("verification failed")
            self._release(rec, other_arm(keep))
            arm = keep

    def _pick_up(self, rec: EpisodeRecord) -> Arm | None:
        while rec.pickups < self.config.max_pickups and not self.robot.fault:
            rec.pickups += 1
            t0, w0 = self.robot.time, _time.perf_counter()
            arm = self.robot.pick_up_highest_point()
            self._targets = {}
            self._futile = set()
            self._record(rec, "pickup", t0, w0, arm=arm)
            if arm is not None:
                return arm
        return None

    # -- re-observation (ProcedureConfig.reobserve) ------------------------------------------
    def _covers(self, obs: Observation, point: NDArray[np.float64]) -> bool:
        pts = np.asarray(obs.points, dtype=float).reshape(-1, 3)
        if len(pts) == 0:
            return False
        near = np.linalg.norm(pts - point, axis=1) <= self.config.fresh_radius
        return int(np.count_nonzero(near)) >= self.config.fresh_min_points

    @staticmethod
    def _marker_position(obs: Observation, marker: int) -> NDArray[np.float64] | None:
        hit = np.flatnonzero(np.asarray(obs.marker_ids) == marker)
        return None if len(hit) == 0 else np.asarray(obs.marker_positions, float)[int(hit[0])]

    def _face_angle(
        self, obs: Observation, point: NDArray[np.float64], views: Sequence[View]
    ) -> float | None:
        """Turn [rad] about the vertical bringing ``point`` (gripper frame) towards the camera."""
        cam = next((v for v in views if getattr(v, "camera_pose", None) is not None), None)
        if cam is None:
            return None
        G = np.asarray(obs.gripper_pose, dtype=float)
        g = G[:3, 3]
        r = (G[:3, :3] @ point)[:2]
        c = (np.asarray(cam.camera_pose, dtype=float)[:3, 3] - g)[:2]
        if np.linalg.norm(r) < 0.02 or np.linalg.norm(c) < 1e-6:  # on the axis: no side faces
            return None
        a = np.arctan2(c[1], c[0]) - np.arctan2(r[1], r[0])
        return float((a + np.pi) % (2 * np.pi) - np.pi)

    def _look(self, rec: EpisodeRecord, arm: Arm, why: str) -> tuple[Observation, list[View]]:
        t0, w0 = self.robot.time, _time.perf_counter()
        views = list(self.robot.scan(arm, 1))
        obs = self.perceive(views, arm)
        self._record(rec, "look", t0, w0, arm=arm, why=why, n_markers=len(obs.marker_ids))
        return obs, views

    def _locate(
        self,
        rec: EpisodeRecord,
        arm: Arm,
        fresh: Observation,
        fresh_views: list[View],
        marker: int,
        point: NDArray[np.float64],
        *,
        may_turn: bool = True,
    ) -> tuple[Observation, list[View], NDArray[np.float64], str]:
        """Where the grasp point is now: (the current observation, its views, the point, how).

        ``how`` is ``"seen"`` (its marker is in the current view), ``"cloud"`` (the current
        cloud is around its fused position) or ``"lost"`` (neither, also after turning it to the
        camera: not to be planned on). The observation is the latest look's (after a turn).
        """
        seen = self._marker_position(fresh, marker)
        if seen is not None:
            return fresh, fresh_views, seen, "seen"
        if self._covers(fresh, point):
            return fresh, fresh_views, point, "cloud"
        angle = self._face_angle(fresh, point, fresh_views) if may_turn else None
        if angle is not None and abs(angle) >= self.config.face_min_angle:
            t0, w0 = self.robot.time, _time.perf_counter()
            self.robot.rotate_held(arm, angle)
            self._record(rec, "turn", t0, w0, arm=arm, angle=angle, why="face the camera")
            if self.robot.fault or not self.robot.holding(arm):
                return fresh, fresh_views, point, "lost"
            fresh, fresh_views = self._look(rec, arm, "face the camera")
            return self._locate(rec, arm, fresh, fresh_views, marker, point, may_turn=False)
        # Nothing current around the point: where it is now is not known. (Planned on the scan's
        # cloud, such grasps caught cloth 30-60 cm from the aimed point in the simulator.)
        return fresh, fresh_views, point, "lost"

    def _plan_point(
        self,
        rec: EpisodeRecord,
        free: Arm,
        obs: Observation | None,
        point: NDArray[np.float64],
        rng: np.random.Generator,
        w0: float,
        turn_angles: Sequence[float] = (),
        **info: Any,
    ) -> tuple[PoseLike | None, float]:
        """Plan at ``point`` and keep the first pose ``free`` reaches; records the "plan" step.

        ``obs`` ``None``: nothing to plan on (a lost point). Poses may be turned by one of
        ``turn_angles`` to be reached (:func:`first_reachable_pose`).
        """
        poses = [] if obs is None else self.plan(obs, point, rng)
        chosen, angle = first_reachable_pose(
            self.robot,
            free,
            poses,
            np.eye(4) if obs is None else obs.gripper_pose,
            turn_angles=turn_angles,
            max_poses=self.config.max_reach_checks,
        )
        self._record(
            rec,
            "plan",
            self.robot.time,
            w0,
            arm=free,
            n_poses=len(poses),
            reachable=chosen is not None,
            turn=angle,
            **info,
        )
        return chosen, angle

    def _regrasp(
        self,
        rec: EpisodeRecord,
        arm: Arm,
        obs: Observation,
        held_vertex: int,
        rng,
        views: Sequence[View] = (),
    ) -> tuple[Arm, bool] | None:
        """Steps 4–6. Returns (new holding arm, both shoulders believed held) or None."""
        cfg = self.config
        free = other_arm(arm)
        at = self._at_shoulder(held_vertex)
        ids = np.asarray(obs.marker_ids, dtype=np.int64)
        known = np.array([i in self.marker_vertices for i in ids.tolist()], dtype=bool)
        ids, positions = ids[known], np.asarray(obs.marker_positions)[known]
        if len(ids) == 0:
            return None
        cand_vertices = np.array([self.marker_vertices[int(i)] for i in ids], dtype=np.int64)
        w0 = _time.perf_counter()
        ranking = self.policy.rank(cand_vertices, held_vertex, self.shoulders, self.geodesics)
        order = [int(v) for v in ranking.vertices if int(v) not in self._futile]
        order = order[: cfg.max_candidates]
        if cfg.reobserve:
            fresh_views = _last_stop(views)
            fresh = self.perceive(fresh_views, arm) if fresh_views else obs
        tried = 0
        for vertex in order:
            if vertex == held_vertex or vertex in self._futile:
                continue
            tried += 1
            k = int(np.flatnonzero(cand_vertices == vertex)[0])
            p_g, marker = positions[k], int(ids[k])
            info: dict[str, Any] = {"vertex": vertex}
            plan_obs: Observation | None = obs
            if cfg.reobserve:
                n_steps = len(rec.steps)
                fresh, fresh_views, p_g, how = self._locate(
                    rec, arm, fresh, fresh_views, marker, p_g
                )
                plan_obs = None if how == "lost" else fresh
                info["located"] = how
                if self.robot.fault or not self.robot.holding(arm):
                    return None
                if len(rec.steps) > n_steps:  # the turn and the look are steps of their own
                    w0 = _time.perf_counter()
            chosen, angle = self._plan_point(
                rec, free, plan_obs, p_g, rng, w0, cfg.turn_angles, **info
            )
            w0 = _time.perf_counter()
            if chosen is None:
                continue
            if angle:
                t0 = self.robot.time
                self.robot.rotate_held(arm, angle)
                self._record(rec, "turn", t0, w0, arm=arm, angle=angle, why="reach")
                if cfg.reobserve and not self.robot.fault and self.robot.holding(arm):
                    fresh, fresh_views = self._look(rec, arm, "after the turn for reach")
                    plan2, _, p2, how = self._locate(
                        rec, arm, fresh, fresh_views, marker, p_g, may_turn=False
                    )
                    again, _ = self._plan_point(
                        rec,
                        free,
                        None if how == "lost" else plan2,
                        p2,
                        rng,
                        _time.perf_counter(),
                        vertex=vertex,
                        located=how,
                    )
                    if again is not None:  # else: the turned pose of the first plan
                        chosen = again
            t0, w0 = self.robot.time, _time.perf_counter()
            out = self.robot.grasp(free, chosen)
            rec.grasps += 1
            info = {"arm": free, "vertex": vertex, "success": out.success, "reason": out.reason}
            if out.truth:
                info["truth"] = out.truth
            self._record(rec, "grasp", t0, w0, **info)
            if not out.success:
                rec.failed_grasps += 1
                if self.robot.holding(free):
                    self.robot.release(free)
                return None
            self._targets[free] = vertex
            target = self._at_shoulder(vertex, cfg.target_tolerance)
            both = at is not None and target is not None and target != at
            return free, both
        self._record(
            rec, "plan", self.robot.time, w0, arm=free, candidates_tried=tried, found=False
        )
        return None

    def _verify(self, rec: EpisodeRecord, prefer: Arm = "left") -> tuple[bool, Arm]:
        """Step 7: estimate both held vertices; True when they are the two shoulders.

        Also returns the arm to keep holding when verification fails: the one estimated at a
        shoulder, else ``prefer`` (the arm the walk believed at a shoulder; e.g. when the
        verification views show too few markers to estimate either).
        """
        t0, w0 = self.robot.time, _time.perf_counter()
        views = self.robot.present_for_verification()
        held: dict[str, int | None] = {}
        for arm in ("left", "right"):
            est = self._estimate(self.perceive(views, arm), arm) if views else None
            held[arm] = None if est is None else int(est.vertex)
        sh = {a: (None if v is None else self._at_shoulder(v)) for a, v in held.items()}
        ok = sh["left"] is not None and sh["right"] is not None and sh["left"] != sh["right"]
        at = [a for a in ("left", "right") if sh[a] is not None]
        keep: Arm = at[0] if len(at) == 1 else prefer
        truth = {a: self._truth_held(a) for a in ("left", "right")} if self.truth else None
        self._record(
            rec,
            "verify",
            t0,
            w0,
            held=held,
            at_shoulder=sh,
            ok=ok,
            n_views=len(views),
            true_held=truth,
        )
        return ok, keep
