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
    keep_shoulder: bool = False
    """Extension, off by default (the paper releases the other gripper after every successful
    grasp): when the holding gripper is believed at a shoulder and the new grasp is not believed
    at the other one, release the *new* grasp instead, keep the shoulder, and do not try that
    point again while the same gripper holds the shirt. In the simulator the paper's rule walks
    back and forth between points ~12 cm from either shoulder (Sec. VII-B: "very close but not
    close enough"), losing a held shoulder each time."""

    def __post_init__(self) -> None:
        for name in ("n_views", "max_grasps", "max_candidates", "max_pickups"):
            if int(getattr(self, name)) < 1:
                raise InvalidInputError(
                    f"{name}: expected an integer >= 1, got {getattr(self, name)}"
                )
        for name in ("max_robot_time", "max_wall_time", "shoulder_tolerance"):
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
) -> tuple[PoseLike | None, float]:
    """The first pose (best first) that ``arm`` reaches, as is or after turning the held shirt.

    Sec. III-B step 6: "The T-shirt may be rotated by the holding gripper such that the other
    grasping gripper can reach the computed pose." Poses are given in the holding gripper's frame
    (whose world pose is ``gripper_pose``); every pose is tried unturned first, then turned about
    the vertical axis through the holding gripper by each of ``turn_angles`` in turn.

    Returns
    -------
    (pose, angle)
        The reachable pose in the world frame and the turn [rad] it needs, or ``(None, 0.0)``.
    """
    G = np.asarray(gripper_pose, dtype=float)
    world = [(G @ _pose_matrix(p), float(p.opening), p) for p in poses]
    for angle in (0.0, *turn_angles):
        for T, opening, src in world:
            Tr = T if angle == 0.0 else rotate_pose_about_z(T, G[:3, 3], angle)
            cand = _WorldPose(Tr[:3, 3].copy(), Tr[:3, :3].copy(), opening, src)
            if robot.reachable(arm, cand):
                return cand, float(angle)
    return None, 0.0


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
    def _at_shoulder(self, vertex: int) -> int | None:
        d = self.geodesics[list(self.shoulders), vertex]
        i = int(np.argmin(d))
        return i if d[i] <= self.config.shoulder_tolerance else None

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
            outcome = self._regrasp(rec, arm, obs, held_vertex, rng)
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
            ok, keep = self._verify(rec)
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

    def _regrasp(
        self, rec: EpisodeRecord, arm: Arm, obs: Observation, held_vertex: int, rng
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
        G = obs.gripper_pose
        tried = 0
        for vertex in order:
            if vertex == held_vertex or vertex in self._futile:
                continue
            tried += 1
            p_g = positions[int(np.flatnonzero(cand_vertices == vertex)[0])]
            poses = self.plan(obs, p_g, rng)
            chosen, angle = first_reachable_pose(
                self.robot, free, poses, G, turn_angles=self.config.turn_angles
            )
            self._record(
                rec,
                "plan",
                self.robot.time,
                w0,
                arm=free,
                vertex=vertex,
                n_poses=len(poses),
                reachable=chosen is not None,
                turn=angle,
            )
            w0 = _time.perf_counter()
            if chosen is None:
                continue
            if angle:
                self.robot.rotate_held(arm, angle)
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
            target = self._at_shoulder(vertex)
            both = at is not None and target is not None and target != at
            return free, both
        self._record(
            rec, "plan", self.robot.time, w0, arm=free, candidates_tried=tried, found=False
        )
        return None

    def _verify(self, rec: EpisodeRecord) -> tuple[bool, Arm]:
        """Step 7: estimate both held vertices; True when they are the two shoulders."""
        t0, w0 = self.robot.time, _time.perf_counter()
        views = self.robot.present_for_verification()
        held: dict[str, int | None] = {}
        for arm in ("left", "right"):
            est = self._estimate(self.perceive(views, arm), arm) if views else None
            held[arm] = None if est is None else int(est.vertex)
        sh = {a: (None if v is None else self._at_shoulder(v)) for a, v in held.items()}
        ok = sh["left"] is not None and sh["right"] is not None and sh["left"] != sh["right"]
        keep: Arm = "left" if sh["left"] is not None else "right"
        self._record(rec, "verify", t0, w0, held=held, at_shoulder=sh, ok=ok)
        return ok, keep
