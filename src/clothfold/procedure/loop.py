"""The folding loop of the paper's Fig. 1 / Sec. III-B over the robot protocol."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from clothfold._validation import as_array, as_rng, check_choice
from clothfold.errors import InvalidInputError
from clothfold.interface import ARMS, Arm, PoseLike, Robot, View, other_arm
from clothfold.perception.markers import point_in_marker_frame
from clothfold.perception.scan import Observation
from clothfold.policy import GraspPointPolicy

from .config import AIM_SHIFT_REACH, ProcedureConfig
from .protocols import GraspPlanner, HeldVertexEstimator, Perceiver
from .reach import WorldPose, first_reachable_pose
from .records import EpisodeRecord, StepRecord, StepRecorder

__all__ = ["EpisodeState", "FoldingProcedure"]


@dataclass
class EpisodeState:
    """What one run of :class:`FoldingProcedure` keeps between its steps."""

    record: EpisodeRecord
    """The episode's record, filled as it runs."""
    recorder: StepRecorder
    """Books the steps into ``record``."""
    rng: np.random.Generator
    """Every random choice of the episode (grasp sampling)."""
    wall_start: float
    """``time.perf_counter()`` at the start [s]."""
    robot_start: float
    """Robot time at the start [s]."""
    targets: dict[Arm, int | None] = field(default_factory=dict)
    """The vertex each gripper aimed at when it grasped the shirt (None after a pick-up)."""
    scan_estimates: dict[Arm, Any] = field(default_factory=dict)
    """The latest scan estimate of each gripper's held vertex while it still holds the same
    cloth (dropped when it lets go; ``ProcedureConfig.verify_prior``)."""
    futile: set[int] = field(default_factory=set)
    """Points not to grasp again while the same gripper holds the shirt (``keep_shoulder``,
    ``max_point_failures``)."""
    point_failures: dict[int, int] = field(default_factory=dict)
    """Failed grasps by aimed point while the same gripper holds the shirt."""
    futile_cycles: int = 0
    """``keep_shoulder`` cycles in a row that released the new grasp."""
    failed_scans: int = 0
    """Scans in a row without a held-vertex estimate."""
    idle_cycles: int = 0
    """Cycles in a row without a grasp (no reachable valid pose)."""
    verifications: int = 0
    """Verifications so far."""


@dataclass
class Decision:
    """A point of the loop where the next grasp point is chosen: a scan with an estimate."""

    arm: Arm
    """The arm holding the shirt."""
    observation: Observation
    """The scan's observation (markers in the holding gripper's frame)."""
    held_vertex: int
    """The estimated held vertex (Sec. V)."""
    views: list[View]
    """The scan's views."""


@dataclass
class _Candidate:
    """A grasp point: a seen marker's vertex and its fused position (holding gripper frame)."""

    vertex: int
    marker: int
    position: NDArray[np.float64]


@dataclass
class _Sight:
    """The latest look at the held shirt (``ProcedureConfig.reobserve``)."""

    observation: Observation
    views: list[View]
    turned: bool = False
    """A look after the held shirt was turned (not the scan's last stop)."""


def _last_stop(views: Sequence[View]) -> list[View]:
    """The views of a scan's last stop: those taken at the last view's gripper pose."""
    views = list(views)
    if not views:
        return []
    G = getattr(views[-1], "gripper_pose", None)
    if G is None:
        return views[-1:]
    T_world_gripper = np.asarray(G, dtype=float)
    return [
        v
        for v in views
        if getattr(v, "gripper_pose", None) is not None
        and np.allclose(np.asarray(v.gripper_pose, dtype=float), T_world_gripper, atol=1e-6)
    ]


def _covers(obs: Observation, point: NDArray[np.float64], radius: float, min_points: int) -> bool:
    """Whether ``obs`` has at least ``min_points`` cloud points within ``radius`` of ``point``."""
    pts = np.asarray(obs.points, dtype=float).reshape(-1, 3)
    if len(pts) == 0:
        return False
    near = np.linalg.norm(pts - point, axis=1) <= radius
    return int(np.count_nonzero(near)) >= min_points


def _occluded(
    obs: Observation,
    point: NDArray[np.float64],
    views: Sequence[View],
    radius: float,
    gap: float,
    min_points: int,
) -> bool:
    """Whether more than ``min_points`` of ``obs``'s cloud lie in front of ``point``.

    In front: within ``radius`` of the line of sight from the camera of ``views``
    (:func:`_camera`) to ``point``, and closer to the camera by more than ``gap`` [m].
    Points are in the holding gripper's frame (``obs.gripper_pose``). False without a camera.
    """
    cam = _camera(views)
    pts = np.asarray(obs.points, dtype=float).reshape(-1, 3)
    if cam is None or len(pts) == 0:
        return False
    T = np.asarray(obs.gripper_pose, dtype=float)
    c = T[:3, :3].T @ (np.asarray(cam.camera_pose, dtype=float)[:3, 3] - T[:3, 3])
    ray = np.asarray(point, dtype=float) - c
    depth = float(np.linalg.norm(ray))
    if depth < 1e-9:
        return False
    ray /= depth
    rel = pts - c
    t = rel @ ray
    off = np.linalg.norm(rel - t[:, None] * ray, axis=1)
    return int(np.count_nonzero((off <= radius) & (t < depth - gap))) > min_points


def _marker_position(obs: Observation, marker: int) -> NDArray[np.float64] | None:
    """The position of ``marker`` in ``obs`` (holding gripper frame), or None if not seen."""
    hit = np.flatnonzero(np.asarray(obs.marker_ids) == marker)
    return None if len(hit) == 0 else np.asarray(obs.marker_positions, float)[int(hit[0])]


def _camera(views: Sequence[View]) -> View | None:
    """The first of ``views`` with a ``camera_pose`` (None: none has one)."""
    return next((v for v in views if getattr(v, "camera_pose", None) is not None), None)


def _face_angle(
    obs: Observation, point: NDArray[np.float64], views: Sequence[View]
) -> float | None:
    """Turn [rad] about the vertical bringing ``point`` (gripper frame) towards the camera."""
    cam = _camera(views)
    if cam is None:
        return None
    T_world_gripper = np.asarray(obs.gripper_pose, dtype=float)
    g = T_world_gripper[:3, 3]
    r = (T_world_gripper[:3, :3] @ point)[:2]
    c = (np.asarray(cam.camera_pose, dtype=float)[:3, 3] - g)[:2]
    if np.linalg.norm(r) < 0.02 or np.linalg.norm(c) < 1e-6:  # on the axis: no side faces
        return None
    a = np.arctan2(c[1], c[0]) - np.arctan2(r[1], r[0])
    return float((a + np.pi) % (2 * np.pi) - np.pi)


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
    estimate : HeldVertexEstimator
        :class:`Observation` → estimate with ``.vertex`` (Sec. V), or ``None`` with too few
        markers; called with the vertex the holding gripper aimed at (``target_vertex``).
    plan : GraspPlanner
        Observation + grasp point → poses in the gripper frame, best first.
    policy : GraspPointPolicy
        Ranks candidate vertices (the paper's greedy policy by default in
        :func:`~clothfold.procedure.build_procedure`).
    config : ProcedureConfig, optional
    truth : callable, optional
        Returns the robot's ground truth where it has one (the simulator's ``truth()``), for
        the record only; the decisions never read it. Called without arguments; read are
        ``held_vertices`` {arm: list of vertex ids} and ``grasp`` {arm: the truth of that
        arm's latest grasp attempt}.
    marker_offsets : mapping, optional
        Marker id → (2, 2) array: row ``k`` the coordinates [m] of shoulder ``k`` in the
        marker's printed frame (:meth:`~clothfold.garment.TshirtMesh.marker_frame_coordinates`),
        for ``ProcedureConfig.aim_shift``; markers without an entry are not shifted.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        shoulders: Sequence[int],
        geodesics: NDArray[np.floating],
        marker_vertices: dict[int, int],
        perceive: Perceiver,
        estimate: HeldVertexEstimator,
        plan: GraspPlanner,
        policy: GraspPointPolicy,
        config: ProcedureConfig | None = None,
        truth: Callable[[], dict[str, Any]] | None = None,
        marker_offsets: Mapping[int, Any] | None = None,
    ) -> None:
        geodesics = np.asarray(geodesics)
        if geodesics.ndim != 2 or geodesics.shape[0] != geodesics.shape[1]:
            raise InvalidInputError(f"geodesics: expected shape (V, V), got {geodesics.shape}")
        if len(shoulders) != 2:
            raise InvalidInputError(f"shoulders: expected 2 vertices, got {len(shoulders)}")
        if truth is not None and not callable(truth):
            raise InvalidInputError(
                f"truth: expected a callable or None, got {type(truth).__name__}"
            )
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
        if marker_offsets is not None and not isinstance(marker_offsets, Mapping):
            raise InvalidInputError(
                "marker_offsets: expected a mapping of marker id to a (2, 2) array or None, got "
                f"{type(marker_offsets).__name__}"
            )
        self.marker_offsets = {
            int(k): as_array(v, f"marker_offsets[{k}]", (2, 2))
            for k, v in (marker_offsets or {}).items()
        }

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
        ep = self._new_episode(rng, on_step)
        record = ep.record
        arm = self._pick_up(ep)
        if arm is None:
            return self._finish(ep, self._over_limits(ep) or "pick-up failed")
        while True:
            d = self._next_decision(ep, arm)
            if isinstance(d, str):
                return self._finish(ep, d)
            grasps_before = record.grasps
            outcome = self._regrasp(ep, d.arm, d.observation, d.held_vertex, d.views)
            after = self._after_regrasp(ep, d, outcome, grasps_before)
            if isinstance(after, tuple):
                return self._finish(ep, after[0], success=after[1])
            arm = after

    def _next_decision(self, ep: EpisodeState, arm: Arm) -> Decision | str:
        """Steps 2-3 until there is an estimate: the :class:`Decision`, or why the episode ends.

        Scans the shirt held by ``arm`` (picked up again after a drop) and estimates the held
        vertex; a scan without an estimate is repeated up to ``max_failed_scans`` times in a row.
        """
        cfg = self.config
        while True:
            reason = self._over_limits(ep)
            if reason:
                return reason
            if not self.robot.holding(arm):  # dropped: pick it up again
                picked = self._pick_up(ep)
                if picked is None:
                    return self._over_limits(ep) or "pick-up failed"
                arm = picked
                continue
            with ep.recorder.step("scan", arm=arm) as info:
                views = self.robot.scan(arm, cfg.n_views)
                info["n_views"] = len(views)
            if self.robot.fault:
                continue
            obs, held_vertex = self._scan_estimate(ep, arm, views)
            if held_vertex is None:
                ep.failed_scans += 1
                if ep.failed_scans >= cfg.max_failed_scans:
                    return "too few markers to estimate the held point"
                continue
            ep.failed_scans = 0
            return Decision(arm, obs, held_vertex, list(views))

    def _after_regrasp(
        self,
        ep: EpisodeState,
        d: Decision,
        outcome: tuple[Arm, bool] | None,
        grasps_before: int,
    ) -> Arm | tuple[str, bool]:
        """The loop after steps 4-6: release, or verify (step 7) and fold (step 8).

        ``outcome`` is :meth:`_regrasp`'s. Returns the arm holding the shirt for the next scan,
        or ``(reason, success)`` when the episode ends.
        """
        cfg = self.config
        arm = d.arm
        if outcome is None:  # no reachable valid pose, or the grasp failed: rescan
            ep.idle_cycles = 0 if ep.record.grasps > grasps_before else ep.idle_cycles + 1
            if ep.idle_cycles >= cfg.max_idle_cycles:
                return "no reachable valid grasp pose", False
            return arm
        ep.idle_cycles = 0
        new_arm, both = outcome
        if not both:
            bounded = cfg.max_futile_cycles > 0 and ep.futile_cycles >= cfg.max_futile_cycles
            if cfg.keep_shoulder and self._at_shoulder(d.held_vertex) is not None:
                if not bounded:
                    ep.futile_cycles += 1
                    ep.futile.add(int(ep.targets.get(new_arm) or -1))
                    self._release(ep, new_arm)  # keep the shoulder
                    return arm
                why = f"hand over after {ep.futile_cycles} futile cycles"
                self._release(ep, arm, why=why)
            else:
                self._release(ep, arm)
            self._new_holder(ep)
            return new_arm
        # Both grippers believed to hold the shoulders: verify (step 7).
        ep.verifications += 1
        ok, keep = self._verify(ep, prefer=arm)
        if ok:
            with ep.recorder.step("fold") as info:
                folded = bool(self.robot.fold())
                info["ran"] = folded
            if self.robot.fault:
                return f"robot fault: {self.robot.fault}", False
            return ("folded" if folded else "fold failed"), folded
        if ep.verifications >= cfg.max_verifications:
            return "verification failed", False
        self._release(ep, other_arm(keep))
        if keep != arm:
            self._new_holder(ep)
        else:
            ep.futile_cycles = 0
        return keep

    def verify(
        self,
        *,
        prefer: Arm = "left",
        on_step: Callable[[StepRecord], None] | None = None,
    ) -> StepRecord:
        """Step 7 alone, on the robot as it is now (both grippers holding the shirt).

        What :meth:`run` does when both grippers are believed at the shoulders: present the
        shirt, estimate both held vertices and compare them with the shoulders. For running the
        stage from saved simulator states (:func:`clothfold.sim.stages.run_stage`).

        Parameters
        ----------
        prefer : {"left", "right"}
            The arm to keep when verification fails and neither estimate is at a shoulder.
        on_step : callable, optional
            Called with the step's record as it ends.

        Returns
        -------
        StepRecord
            The ``verify`` step: ``info`` has ``held``, ``at_shoulder``, ``ok``, ``n_views``,
            ``keep`` (the arm to keep holding) and, with a truth channel, ``true_held``.
        """
        prefer = cast(Arm, check_choice(prefer, "prefer", ARMS))
        if on_step is not None and not callable(on_step):
            raise InvalidInputError(
                f"on_step: expected a callable or None, got {type(on_step).__name__}"
            )
        ep = self._new_episode(None, on_step)
        _, keep = self._verify(ep, prefer=prefer)
        step = ep.record.steps[-1]
        step.info["keep"] = keep
        return step

    def regrasp(
        self,
        arm: Arm | None = None,
        *,
        grasp: bool = True,
        rng: np.random.Generator | int | None = None,
        on_step: Callable[[StepRecord], None] | None = None,
    ) -> list[StepRecord]:
        """Steps 2-6 once, on the robot as it is now (one gripper holding the shirt).

        What one cycle of :meth:`run` does: scan the shirt held by ``arm``, estimate the held
        vertex, rank the seen points by the policy and grasp the best reachable one with the
        other gripper. For running the stage from saved simulator states
        (:func:`clothfold.sim.stages.run_stage`).

        Parameters
        ----------
        arm : {"left", "right"}, optional
            The holding arm (default: the one gripper that holds the shirt).
        grasp : bool
            False stops after the estimate (the ``scan`` and ``estimate`` steps only).
        rng : numpy.random.Generator or int, optional
            The grasp sampling's random choices.
        on_step : callable, optional
            Called with each step's record as it ends.

        Returns
        -------
        list of StepRecord
            The steps in order: ``scan``, ``estimate`` (``info``: ``n_markers``, ``vertex`` when
            estimated) and, with ``grasp``, any ``turn`` / ``look`` / ``plan`` steps and the
            ``grasp`` step (``info``: ``vertex`` aimed at, ``success``).

        Raises
        ------
        InvalidInputError
            If ``arm`` is not an arm, or no arm (or not ``arm``) holds the shirt.
        """
        if on_step is not None and not callable(on_step):
            raise InvalidInputError(
                f"on_step: expected a callable or None, got {type(on_step).__name__}"
            )
        holding = [a for a in ARMS if self.robot.holding(a)]
        if arm is None:
            if len(holding) != 1:
                raise InvalidInputError(
                    f"arm: expected exactly one gripper holding the shirt, got {holding}"
                )
            arm = holding[0]
        arm = cast(Arm, check_choice(arm, "arm", ARMS))
        if arm not in holding:
            raise InvalidInputError(f"arm: expected a holding arm ({holding}), got {arm!r}")
        ep = self._new_episode(rng, on_step)
        with ep.recorder.step("scan", arm=arm) as info:
            views = self.robot.scan(arm, self.config.n_views)
            info["n_views"] = len(views)
        if self.robot.fault:
            return ep.record.steps
        obs, held_vertex = self._scan_estimate(ep, arm, views)
        if grasp and held_vertex is not None:
            self._regrasp(ep, arm, obs, held_vertex, views)
        return ep.record.steps

    # -- bookkeeping ---------------------------------------------------------------------------
    def _new_episode(
        self,
        rng: np.random.Generator | int | None,
        on_step: Callable[[StepRecord], None] | None,
    ) -> EpisodeState:
        record = EpisodeRecord()
        return EpisodeState(
            record=record,
            recorder=StepRecorder(self.robot, record, on_step),
            rng=as_rng(rng),
            wall_start=time.perf_counter(),
            robot_start=self.robot.time,
        )

    def _finish(self, ep: EpisodeState, reason: str, success: bool = False) -> EpisodeRecord:
        rec = ep.record
        rec.reason, rec.success = reason, success
        rec.robot_time = self.robot.time - ep.robot_start
        rec.wall_time = time.perf_counter() - ep.wall_start
        return rec

    def _over_limits(self, ep: EpisodeState) -> str:
        if self.robot.fault:
            return f"robot fault: {self.robot.fault}"
        if ep.record.grasps >= self.config.max_grasps:
            return "grasp budget exhausted"
        if self.robot.time > self.config.max_robot_time:
            return "robot time limit"
        if time.perf_counter() - ep.wall_start > self.config.max_wall_time:
            return "wall time limit"
        return ""

    def _truth_held(self, arm: Arm) -> list[int] | None:
        if self.truth is None:
            return None
        held = self.truth().get("held_vertices", {}).get(arm)
        return None if held is None else [int(v) for v in held]

    def _truth_grasp(self, arm: Arm) -> dict[str, Any] | None:
        """The ground truth of ``arm``'s latest grasp attempt, where the robot has one."""
        if self.truth is None:
            return None
        grasp: dict[str, Any] | None = self.truth().get("grasp", {}).get(arm)
        return grasp

    def _at_shoulder(self, vertex: int, tolerance: float | None = None) -> int | None:
        d = self.geodesics[list(self.shoulders), vertex]
        i = int(np.argmin(d))
        tol = self.config.shoulder_tolerance if tolerance is None else tolerance
        return i if d[i] <= tol else None

    def _estimate(self, ep: EpisodeState, obs: Observation, arm: Arm) -> Any:
        return self.estimate(obs, target_vertex=ep.targets.get(arm))

    # -- robot steps ---------------------------------------------------------------------------
    def _pick_up(self, ep: EpisodeState) -> Arm | None:
        """Step 1, repeated while it fails, at most ``max_pickups`` times an episode."""
        while ep.record.pickups < self.config.max_pickups and not self.robot.fault:
            ep.record.pickups += 1
            with ep.recorder.step("pickup") as info:
                arm = self.robot.pick_up_highest_point()
                ep.targets = {}
                ep.scan_estimates = {}
                self._new_holder(ep)
                info["arm"] = arm
            if arm is not None:
                return arm
        return None

    def _release(self, ep: EpisodeState, arm: Arm, why: str | None = None) -> None:
        with ep.recorder.step("release", arm=arm) as info:
            if why:
                info["why"] = why
            self.robot.release(arm)
            ep.targets[arm] = None
            ep.scan_estimates.pop(arm, None)

    @staticmethod
    def _new_holder(ep: EpisodeState) -> None:
        """Another gripper holds the shirt (or it was picked up): what was futile is no longer."""
        ep.futile = set()
        ep.point_failures = {}
        ep.futile_cycles = 0

    def _scan_estimate(
        self, ep: EpisodeState, arm: Arm, views: Sequence[View]
    ) -> tuple[Observation, int | None]:
        """Steps 2-3: the scan's observation and the held vertex estimated from it (or None)."""
        with ep.recorder.step("estimate", compute=True, arm=arm) as info:
            obs = self.perceive(views, arm)
            est = self._estimate(ep, obs, arm)
            info.update(
                {
                    "n_markers": len(obs.marker_ids),
                    "marker_ids": sorted(int(i) for i in obs.marker_ids),
                    **obs.info,
                }
            )
            ep.scan_estimates.pop(arm, None)
            if est is not None:
                ep.scan_estimates[arm] = est
                info["vertex"] = int(est.vertex)
                truth = self._truth_held(arm)
                ep.record.estimates.append(
                    {"arm": arm, "vertex": int(est.vertex), "true_vertices": truth}
                )
        return obs, None if est is None else int(est.vertex)

    def _verify(self, ep: EpisodeState, prefer: Arm = "left") -> tuple[bool, Arm]:
        """Step 7: estimate both held vertices; True when they are the two shoulders.

        Also returns the arm to keep holding when verification fails: the one estimated at a
        shoulder, else ``prefer`` (the arm the walk believed at a shoulder; e.g. when the
        verification views show too few markers to estimate either).
        """
        with ep.recorder.step("verify") as info:
            views = self.robot.present_for_verification()
            held: dict[str, int | None] = {}
            obs = {arm: self.perceive(views, arm) for arm in ARMS} if views else {}
            pair = None
            if (
                obs
                and self.config.verify_model == "pair"
                and hasattr(self.estimate, "estimate_pair")
            ):
                priors = {a: ep.scan_estimates.get(a) for a in ARMS}
                if self.config.verify_prior and any(e is not None for e in priors.values()):
                    info["prior"] = [a for a in ARMS if priors[a] is not None]
                    pair = self.estimate.estimate_pair(
                        obs["left"],
                        obs["right"],
                        prior_cost=tuple(None if e is None else e.cost for e in priors.values()),
                    )
                else:
                    pair = self.estimate.estimate_pair(obs["left"], obs["right"])
            if pair is not None:
                held = {"left": int(pair.vertices[0]), "right": int(pair.vertices[1])}
                p_both = pair.mass_at(self.shoulders, self.geodesics, self.config.verify_tolerance)
                info["p_both"] = float(p_both)
            else:
                for arm in ARMS:
                    est = self._estimate(ep, obs[arm], arm) if obs else None
                    held[arm] = None if est is None else int(est.vertex)
            tol = self.config.verify_tolerance
            sh = {a: (None if v is None else self._at_shoulder(v, tol)) for a, v in held.items()}
            if pair is not None:
                ok = bool(info["p_both"] >= self.config.verify_threshold)
            else:
                ok = (
                    sh["left"] is not None and sh["right"] is not None and sh["left"] != sh["right"]
                )
            at = [a for a in ARMS if sh[a] is not None]
            keep: Arm = at[0] if len(at) == 1 else prefer
            truth = {a: self._truth_held(a) for a in ARMS} if self.truth is not None else None
            info.update(held=held, at_shoulder=sh, ok=ok, n_views=len(views), true_held=truth)
        return ok, keep

    # -- steps 4-6: choose a point, plan, grasp ------------------------------------------------
    def _candidates(
        self, ep: EpisodeState, obs: Observation, held_vertex: int
    ) -> list[_Candidate] | None:
        """Step 4: the seen markers' vertices ranked by the policy, at most ``max_candidates``.

        Markers farther from the holding gripper than the cloth reaches from the held vertex
        (``candidate_tolerance``) are left out. None when no marker of the shirt is left.
        """
        ids = np.asarray(obs.marker_ids, dtype=np.int64)
        known = np.array([i in self.marker_vertices for i in ids.tolist()], dtype=bool)
        ids, positions = ids[known], np.asarray(obs.marker_positions)[known]
        if len(ids) == 0:
            return None
        vertices = np.array([self.marker_vertices[int(i)] for i in ids], dtype=np.int64)
        tol = self.config.candidate_tolerance
        if tol is not None:  # farther from the gripper than the cloth reaches: a wrong marker
            ok = np.linalg.norm(positions, axis=1) <= self.geodesics[held_vertex, vertices] + tol
            ids, positions, vertices = ids[ok], positions[ok], vertices[ok]
            if len(ids) == 0:
                return None
        ranking = self.policy.rank(vertices, held_vertex, self.shoulders, self.geodesics)
        order = [int(v) for v in ranking.vertices if int(v) not in ep.futile]
        out = []
        for vertex in order[: self.config.max_candidates]:
            k = int(np.flatnonzero(vertices == vertex)[0])
            out.append(_Candidate(vertex, int(ids[k]), positions[k]))
        return out

    def _regrasp(
        self,
        ep: EpisodeState,
        arm: Arm,
        obs: Observation,
        held_vertex: int,
        views: Sequence[View] = (),
    ) -> tuple[Arm, bool] | None:
        """Steps 4–6. Returns (new holding arm, both shoulders believed held) or None."""
        cfg = self.config
        free = other_arm(arm)
        candidates = self._candidates(ep, obs, held_vertex)
        if candidates is None:
            return None
        sight = None
        if cfg.reobserve:
            fresh_views = _last_stop(views)
            fresh = self.perceive(fresh_views, arm) if fresh_views else obs
            sight = _Sight(fresh, fresh_views)
        tried = 0
        for cand in candidates:
            if cand.vertex == held_vertex or cand.vertex in ep.futile:
                continue
            tried += 1
            info: dict[str, Any] = {"vertex": cand.vertex}
            plan_obs: Observation | None = obs
            point = cand.position
            aim_obs: Observation | None = obs
            if sight is not None:
                sight, point, how = self._locate(ep, arm, sight, cand.marker, point)
                plan_obs = None if how == "lost" else sight.observation
                aim_obs = {"seen": sight.observation, "cloud": obs}.get(how)
                info["located"] = how
                if self.robot.fault or not self.robot.holding(arm):
                    return None
            target = self._aim(aim_obs, cand, held_vertex, point, info)
            chosen, angle = self._plan_point(ep, free, plan_obs, target, cfg.turn_angles, info)
            if chosen is None:
                continue
            if angle:
                chosen = self._turn_for_reach(
                    ep, arm, free, cand, point, chosen, angle, held_vertex, obs
                )
            return self._grasp(ep, arm, free, cand.vertex, chosen, held_vertex)
        # no candidate gave a reachable pose: one "plan" step says so
        with ep.recorder.step("plan", compute=True, arm=free, candidates_tried=tried, found=False):
            pass
        return None

    def _aim(
        self,
        obs: Observation | None,
        cand: _Candidate,
        held_vertex: int,
        point: NDArray[np.float64],
        info: dict[str, Any],
    ) -> NDArray[np.float64]:
        """The point to plan the grasp of ``cand`` at (``ProcedureConfig.aim_shift``).

        ``point``, or moved towards the target shoulder when ``obs`` shows the candidate's marker
        with its corners (``info["aim_shift"]`` records how far).
        """
        shift = self.config.aim_shift
        offsets = self.marker_offsets.get(cand.marker)
        if obs is None or shift <= 0 or offsets is None:
            return point
        held_at = self._at_shoulder(held_vertex)
        ks = [k for k in range(2) if k != held_at]
        k = min(ks, key=lambda j: float(self.geodesics[self.shoulders[j], cand.vertex]))
        uv = offsets[k]
        dist = float(np.hypot(uv[0], uv[1]))
        ids = np.asarray(obs.marker_ids)
        corners = np.asarray(obs.marker_corners, dtype=float)
        hit = np.flatnonzero(ids == cand.marker)
        if not 0 < dist <= AIM_SHIFT_REACH or len(corners) != len(ids) or len(hit) == 0:
            return point
        C = corners[int(hit[0])]
        if not np.isfinite(C).all():
            return point
        try:
            target = point_in_marker_frame(C, uv * min(1.0, shift / dist), centre=point)
        except InvalidInputError:  # a degenerate square: no orientation
            return point
        info["aim_shift"] = round(float(np.linalg.norm(target - point)), 4)
        return target

    def _locate(
        self,
        ep: EpisodeState,
        arm: Arm,
        sight: _Sight,
        marker: int,
        point: NDArray[np.float64],
        *,
        may_turn: bool = True,
    ) -> tuple[_Sight, NDArray[np.float64], str]:
        """Where the grasp point is now: (the latest sight, the point, how it was located).

        ``how`` is ``"seen"`` (its marker is in the current view, within ``relocate_tolerance``
        of ``point``), ``"cloud"`` (the current cloud is around its fused position) or
        ``"lost"`` (neither, also after turning it to the camera: not to be planned on).
        With ``locate_by_cloud="stop"`` the cloud of a look after a turn does not locate it.
        """
        cfg = self.config
        seen = _marker_position(sight.observation, marker)
        tol = cfg.relocate_tolerance
        if seen is not None and (tol is None or np.linalg.norm(seen - point) <= tol):
            return sight, seen, "seen"
        by_cloud = cfg.locate_by_cloud != "off" and _covers(
            sight.observation, point, cfg.fresh_radius, cfg.fresh_min_points
        )
        if sight.turned and cfg.locate_by_cloud == "stop":
            by_cloud = False  # the scan's positions no longer say where the turned cloth is
        if by_cloud and cfg.locate_by_cloud == "front":
            by_cloud = not _occluded(
                sight.observation,
                point,
                sight.views,
                cfg.fresh_radius,
                cfg.occlusion_gap,
                cfg.fresh_min_points,
            )
        if by_cloud:
            return sight, point, "cloud"
        angle = _face_angle(sight.observation, point, sight.views) if may_turn else None
        if angle is not None and abs(angle) >= cfg.face_min_angle:
            with ep.recorder.step("turn", arm=arm, angle=angle, why="face the camera"):
                self.robot.rotate_held(arm, angle)
            if self.robot.fault or not self.robot.holding(arm):
                return sight, point, "lost"
            sight = self._look(ep, arm, "face the camera")
            return self._locate(ep, arm, sight, marker, point, may_turn=False)
        # Nothing current around the point: where it is now is not known.
        return sight, point, "lost"

    def _look(self, ep: EpisodeState, arm: Arm, why: str) -> _Sight:
        """A one-stop look at the held shirt as it hangs now."""
        with ep.recorder.step("look", arm=arm, why=why) as info:
            views = list(self.robot.scan(arm, 1))
            obs = self.perceive(views, arm)
            info["n_markers"] = len(obs.marker_ids)
        return _Sight(obs, views, turned=True)

    def _plan_point(
        self,
        ep: EpisodeState,
        free: Arm,
        obs: Observation | None,
        point: NDArray[np.float64],
        turn_angles: Sequence[float],
        info: dict[str, Any],
    ) -> tuple[WorldPose | None, float]:
        """Steps 5-6: plan at ``point`` and keep the first pose ``free`` reaches ("plan" step).

        ``obs`` ``None``: nothing to plan on (a lost point). Poses may be turned by one of
        ``turn_angles`` to be reached (:func:`first_reachable_pose`); ``info`` goes into the
        step's record after the planning results.
        """
        with ep.recorder.step("plan", compute=True, arm=free) as step:
            poses: list[PoseLike] = [] if obs is None else self.plan(obs, point, ep.rng)
            chosen, angle = first_reachable_pose(
                self.robot,
                free,
                poses,
                np.eye(4) if obs is None else obs.gripper_pose,
                turn_angles=turn_angles,
                max_poses=self.config.max_reach_checks,
            )
            step.update(
                {"n_poses": len(poses), "reachable": chosen is not None, "turn": angle, **info}
            )
        return chosen, angle

    def _turn_for_reach(
        self,
        ep: EpisodeState,
        arm: Arm,
        free: Arm,
        cand: _Candidate,
        point: NDArray[np.float64],
        chosen: WorldPose,
        angle: float,
        held_vertex: int,
        scan_obs: Observation,
    ) -> WorldPose:
        """Step 6: turn the held shirt so that ``free`` reaches the pose.

        With ``reobserve`` the shirt is looked at and planned on again after the turn; the
        pose of that plan is returned when there is one, else the turned pose of the first plan.
        """
        with ep.recorder.step("turn", arm=arm, angle=angle, why="reach"):
            self.robot.rotate_held(arm, angle)
        if self.config.reobserve and not self.robot.fault and self.robot.holding(arm):
            sight = self._look(ep, arm, "after the turn for reach")
            sight, p2, how = self._locate(ep, arm, sight, cand.marker, point, may_turn=False)
            info: dict[str, Any] = {"vertex": cand.vertex, "located": how}
            aim_obs = {"seen": sight.observation, "cloud": scan_obs}.get(how)
            p2 = self._aim(aim_obs, cand, held_vertex, p2, info)
            again, _ = self._plan_point(
                ep, free, None if how == "lost" else sight.observation, p2, (), info
            )
            if again is not None:
                return again
        return chosen

    def _grasp(
        self,
        ep: EpisodeState,
        arm: Arm,
        free: Arm,
        vertex: int,
        pose: WorldPose,
        held_vertex: int,
    ) -> tuple[Arm, bool] | None:
        """Step 6: grasp with ``free`` at ``pose`` aimed at ``vertex``.

        Returns (``free``, both shoulders believed held) on success, None on failure (after
        opening ``free`` if it holds something).
        """
        with ep.recorder.step("grasp") as info:
            ep.scan_estimates.pop(free, None)  # whatever it held before, it holds anew now
            out = self.robot.grasp(free, pose)
            ep.record.grasps += 1
            info.update(arm=free, vertex=vertex, success=out.success, reason=out.reason)
            truth = self._truth_grasp(free)
            if truth:
                info["truth"] = truth
        if not out.success:
            ep.record.failed_grasps += 1
            n = ep.point_failures[vertex] = ep.point_failures.get(vertex, 0) + 1
            limit = self.config.max_point_failures
            if limit and n >= limit:
                ep.futile.add(vertex)
            if self.robot.holding(free):
                self.robot.release(free)
            return None
        ep.targets[free] = vertex
        at = self._at_shoulder(held_vertex)
        target = self._at_shoulder(vertex, self.config.target_tolerance)
        both = at is not None and target is not None and target != at
        return free, both
