"""A Gymnasium environment of the folding task: one step is one regrasp decision (Sec. III-B).

Needs the ``gym`` extra (``pip install 'clothfold[gym]'``). Importing this module registers the
environment as ``clothfold/Fold-v0``; :mod:`clothfold` and :mod:`clothfold.sim` never import it
(nor :mod:`gymnasium`)::

    import gymnasium
    import clothfold.sim.gym_env  # registers clothfold/Fold-v0

    env = gymnasium.make("clothfold/Fold-v0")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.unwrapped.greedy_action(obs))

``gymnasium.make("clothfold.sim.gym_env:clothfold/Fold-v0")`` imports the module itself.

:class:`FoldingEnv` runs the :class:`~clothfold.procedure.FoldingProcedure` of
:func:`~clothfold.sim.run_episode` (the same perception, estimation, grasp planning and limits)
on a :class:`~clothfold.sim.SimRobot`, with the agent in the place of the grasp-point policy
(step 4): :meth:`FoldingEnv.reset` drops the shirt, picks it up and scans it; each
:meth:`FoldingEnv.step` grasps the vertex chosen by the action with the free gripper, then does
what :meth:`~clothfold.procedure.FoldingProcedure.run` does after a grasp (release, keep the
shoulder, verify, fold, pick up after a drop) and scans again, up to the next decision or the end.
``docs/simulator.md`` ("Gymnasium environment") has the spaces and the reward.
"""

from __future__ import annotations

import copy
import functools
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, SupportsFloat, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as exc:  # pragma: no cover - exercised without the extra
    raise ImportError(
        "clothfold.sim.gym_env needs gymnasium: pip install 'clothfold[gym]'"
    ) from exc

from clothfold._validation import check_finite, check_int
from clothfold.errors import InvalidInputError
from clothfold.experiments import fold_quality, held_at_shoulders
from clothfold.geodesic import mesh_geodesics
from clothfold.grasping import GraspScorer
from clothfold.interface import ARMS, Arm, View, other_arm
from clothfold.policy import GraspPointRanking, GreedyPolicy
from clothfold.procedure import EpisodeRecord, ProcedureConfig, build_procedure
from clothfold.procedure.loop import Decision, EpisodeState, _last_stop
from clothfold.procedure.records import StepRecorder

from .backend import SimRobot
from .calibration import marker_estimator
from .episode import ideal_fold_outline
from .scene import SimConfig

__all__ = [
    "ENV_ID",
    "FoldingEnv",
    "MAX_EPISODE_STEPS",
    "TRUTH_TOLERANCE",
    "MAX_POSITION",
    "MAX_DEPTH",
]

ENV_ID = "clothfold/Fold-v0"
"""The id :func:`gymnasium.make` knows the environment by (registered on import)."""

MAX_EPISODE_STEPS = 100
"""``gymnasium.make`` truncates an episode after this many steps (invalid actions count)."""

TRUTH_TOLERANCE = 0.05
"""Geodesic distance [m] within which ``info["truly_at_shoulders"]`` counts a gripper as
holding a shoulder (:func:`~clothfold.experiments.held_at_shoulders`' default)."""

MAX_POSITION = 2.0
"""Bound [m] of ``marker_positions`` (a marker is well within 1 m of the holding gripper)."""

MAX_DEPTH = 10.0
"""Bound [m] of the ``depth`` image."""

_TRUNCATING = ("grasp budget exhausted", "robot time limit", "wall time limit")
"""End reasons of the procedure that are a truncation (a limit), not a termination."""


@dataclass
class _ChosenVertex:
    """The procedure's grasp-point policy inside the environment: the action's vertex only."""

    vertex: int = -1

    def rank(
        self, candidates: ArrayLike, held_vertex: int | None, shoulders: ArrayLike, geodesics: Any
    ) -> GraspPointRanking:
        cand = np.asarray(candidates, dtype=np.int64).reshape(-1)
        chosen = cand[cand == self.vertex][:1]
        return GraspPointRanking(
            vertices=chosen,
            distances=np.zeros(len(chosen)),
            targets=np.zeros(0, dtype=np.int64),
            held_shoulder=None,
            dropped=np.zeros(0, dtype=np.int64),
        )


@dataclass
class _Run:
    """The environment's episode: the procedure's state and the loop's counters."""

    ep: EpisodeState
    decision: Decision | None = None
    obs: dict[str, Any] = field(default_factory=dict)
    """The observation at ``decision`` (or at the end), returned as copies."""
    reason: str = ""
    """Why the episode ended ('' while it runs): the procedure's end reasons."""
    reported: bool = False
    """The end was returned by a step (a later step is an error)."""


@dataclass
class _Snapshot:
    """A run right after its reset (``reset_cache``): the simulator state and the run."""

    state: Any
    """The :class:`~clothfold.sim.SimState` after the reset."""
    run: _Run
    """The run then, without its step recorder (which refers to the robot)."""


class FoldingEnv(gymnasium.Env[dict[str, Any], np.int64]):
    """The T-shirt folding task (paper Fig. 1) as a Gymnasium environment: act = choose a grasp.

    One :meth:`step` is one regrasp decision: the action is the mesh vertex the free gripper
    grasps next. Everything else is the procedure of :func:`clothfold.sim.run_episode`
    (perception, held-point estimation, grasp planning, verification, the fold, its limits).

    Parameters
    ----------
    sim_config : SimConfig, optional
        Scene variant (mesh resolution, image size, stiffness); default ``SimConfig()``.
    config : ProcedureConfig, optional
        Limits and settings of the procedure (``n_views``, ``max_grasps``, ...); default
        ``ProcedureConfig()``. ``max_candidates`` does not apply: only the chosen vertex is tried.
    scorer : GraspScorer, "default" or None
        The grasp score function of the planner (:func:`~clothfold.procedure.build_procedure`).
    depth_shape : (2,) int, optional
        Add a ``depth`` observation: the last head view of the scan, subsampled (nearest pixel)
        to this (height, width). Default: no image.
    grasp_cost, fold_reward, invalid_penalty : float
        The reward: ``-grasp_cost`` per grasp attempt, ``+fold_reward`` when a verification
        passes and the fold runs, ``-invalid_penalty`` for an action that is not a valid grasp
        point (see :meth:`step`).
    reset_cache : int
        Keep the moment after the reset (pick-up and first scan done) of this many seeds and
        restore it (:meth:`SimRobot.load_state <clothfold.sim.SimRobot.load_state>`,
        bit-identical) when :meth:`reset` gets one of them again, instead of simulating the drop,
        the pick-up and the scan again (several seconds). 0 (default): no cache. Each entry holds
        the scan's last stop of views (images) besides the simulator state.
    render_mode : None
        No rendering (``metadata["render_modes"]`` is empty).

    Attributes
    ----------
    robot : SimRobot
        The simulator (built once; :meth:`reset` resets it).
    procedure : FoldingProcedure
        The procedure the steps run.
    record : EpisodeRecord
        The current episode's steps as the procedure records them (``reason`` and ``success``
        set when it ends).

    Notes
    -----
    **Observation** (``observation_space``, a :class:`gymnasium.spaces.Dict`; ``M`` = markers on
    the shirt, ``V`` = mesh vertices): ``marker_ids`` (M,) int64, the markers the scan saw,
    ascending, ``-1`` padded; ``marker_positions`` (M, 3) float32, their fused positions in the
    holding gripper's frame [m], 0 padded; ``n_markers`` int; ``held_vertex`` int, the estimated
    held vertex (Sec. V), ``-1`` unknown; ``holding_arm`` int, ``0`` left, ``1`` right, ``-1``
    none; ``action_mask`` (V,) int8, ``1`` for the valid actions (the seen markers' vertices
    less the held one and, with ``keep_shoulder``, those that did not reach the other shoulder
    while this gripper held); ``depth`` (h, w) float32 [m] with ``depth_shape``. No ground truth.

    At the end (``terminated`` or ``truncated``) the observation keeps the last scan's markers
    and estimate, ``holding_arm`` is the gripper holding now and ``action_mask`` is all 0.

    **Info**: ``reason`` (why the episode ended, the procedure's words; ``""`` while it runs),
    ``grasps``, ``robot_time`` [s], ``invalid_action``, and the simulator's ground truth, **for
    evaluation only** (an agent must not read it): ``true_held`` ({arm: the vertices the gripper
    truly holds, or None}), ``truly_at_shoulders`` (both grippers truly hold different
    shoulders, within :data:`TRUTH_TOLERANCE`) and, once the fold ran, ``fold_quality``
    (:func:`~clothfold.experiments.fold_quality`: ``iou``, ``coverage``, ...).
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (as gymnasium.Env declares it)

    def __init__(
        self,
        sim_config: SimConfig | None = None,
        config: ProcedureConfig | None = None,
        *,
        scorer: GraspScorer | str | None = "default",
        depth_shape: tuple[int, int] | None = None,
        grasp_cost: float = 1.0,
        fold_reward: float = 10.0,
        invalid_penalty: float = 0.1,
        reset_cache: int = 0,
        render_mode: str | None = None,
    ) -> None:
        if config is not None and not isinstance(config, ProcedureConfig):
            raise InvalidInputError(
                f"config: expected a ProcedureConfig, got {type(config).__name__}"
            )
        if render_mode is not None:
            raise InvalidInputError(
                f"render_mode: expected None (no rendering), got {render_mode!r}"
            )
        rewards = (
            check_finite(grasp_cost, "grasp_cost"),
            check_finite(fold_reward, "fold_reward"),
            check_finite(invalid_penalty, "invalid_penalty"),
        )
        cache_size = check_int(reset_cache, "reset_cache", 0)
        if depth_shape is not None:
            shape = tuple(depth_shape)
            if len(shape) != 2:
                raise InvalidInputError(
                    f"depth_shape: expected (height, width), got {depth_shape!r}"
                )
            depth_shape = (
                check_int(shape[0], "depth_shape[0]", 1),
                check_int(shape[1], "depth_shape[1]", 1),
            )
        self.render_mode = render_mode
        self.robot = robot = SimRobot(sim_config)
        mesh = robot.scene.mesh
        self._mesh = mesh
        self._D = D = mesh_geodesics(mesh)
        self._chosen = _ChosenVertex()
        self.procedure = build_procedure(
            robot,
            mesh,
            geodesics=D,
            scorer=scorer,
            policy=self._chosen,
            config=config,
            truth=functools.partial(robot.truth, markers=False),
            estimator=marker_estimator(mesh, D),
        )
        cfg = self.procedure.config
        self._greedy = GreedyPolicy(near_tolerance=cfg.shoulder_tolerance)
        self._marker_vertices = dict(mesh.marker_vertices)
        self._n_vertices = n_v = len(mesh.vertices)
        self._n_markers = n_m = len(self._marker_vertices)
        max_id = max(self._marker_vertices, default=0)
        self._depth_shape = depth_shape
        self._rewards = rewards
        self._cache_size = cache_size
        self._cache: OrderedDict[int, _Snapshot] = OrderedDict()
        self._run: _Run | None = None

        self.action_space = spaces.Discrete(n_v)
        obs_spaces: dict[str, spaces.Space[Any]] = {
            "marker_ids": spaces.Box(-1, max_id, shape=(n_m,), dtype=np.int64),
            "marker_positions": spaces.Box(
                -MAX_POSITION, MAX_POSITION, shape=(n_m, 3), dtype=np.float32
            ),
            "n_markers": spaces.Discrete(n_m + 1),
            "held_vertex": spaces.Discrete(n_v + 1, start=-1),
            "holding_arm": spaces.Discrete(3, start=-1),
            "action_mask": spaces.MultiBinary(n_v),
        }
        if depth_shape is not None:
            obs_spaces["depth"] = spaces.Box(0.0, MAX_DEPTH, shape=depth_shape, dtype=np.float32)
        self.observation_space = spaces.Dict(obs_spaces)

    # -- the Gymnasium API -----------------------------------------------------------------
    @property
    def record(self) -> EpisodeRecord:
        """The current episode's record (the procedure's steps)."""
        return self._active().ep.record

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Drop the shirt, pick it up and scan it: the first decision's observation.

        Parameters
        ----------
        seed : int, optional
            Seeds the shirt's crumpled start (:meth:`SimRobot.reset
            <clothfold.sim.SimRobot.reset>`) and the procedure's random choices, as
            :func:`~clothfold.sim.run_episode` does with it. None: a seed drawn from the
            environment's generator (``np_random``).
        options : dict, optional
            None or empty (there are no options).

        Returns
        -------
        observation : dict
            See the class docstring. If the pick-up already failed, ``holding_arm`` is ``-1``,
            ``info["reason"]`` says why and the next :meth:`step` ends the episode.
        info : dict
            Ground truth for evaluation only (see the class docstring).
        """
        if options:
            raise InvalidInputError(f"options: expected None or {{}} (none exist), got {options!r}")
        super().reset(seed=seed)
        sim_seed = int(seed) if seed is not None else int(self.np_random.integers(2**31 - 1))
        snap = self._cache.get(sim_seed)
        if snap is not None:
            self._cache.move_to_end(sim_seed)
            self._run = self._restore(snap)
        else:
            self._run = self._start(sim_seed)
            if self._cache_size:
                self._cache[sim_seed] = self._snapshot(self._run)
                while len(self._cache) > self._cache_size:
                    self._cache.popitem(last=False)
        return self._observation(), self._info(invalid=False)

    def step(self, action: Any) -> tuple[dict[str, Any], SupportsFloat, bool, bool, dict[str, Any]]:
        """Grasp the vertex ``action`` with the free gripper, then go on to the next decision.

        After the grasp the step does what the procedure does: a successful grasp not believed
        to reach the other shoulder releases a gripper (the old one, or with ``keep_shoulder``
        the new one while the old is believed at a shoulder); one believed at both shoulders
        goes to verification and, passed, to the fold; a dropped shirt is picked up again. Then
        the shirt is scanned until an estimate and a valid action exist, or the episode ends.

        Parameters
        ----------
        action : int
            A mesh vertex. Valid when ``observation["action_mask"][action]`` is 1 (a seen
            marker's vertex, not the held one). An invalid vertex grasps nothing: the
            observation stays, the reward is ``-invalid_penalty``, ``info["invalid_action"]``.

        Returns
        -------
        observation, reward, terminated, truncated, info
            ``reward``: ``-grasp_cost`` for the grasp attempt (none when the chosen point had no
            reachable valid pose), ``+fold_reward`` when the shirt was folded. ``terminated``:
            folded, or the procedure ended (verification budget, pick-up failed after a drop,
            too few markers, no reachable pose, a simulator fault); ``truncated``: the grasp
            budget or a time limit. ``info``: ground truth, for evaluation only.

        Raises
        ------
        InvalidInputError
            If ``action`` is not an int in ``[0, V)`` (an action outside ``action_space``).
        gymnasium.error.ResetNeeded
            Before :meth:`reset`, or after a step that ended the episode.
        """
        run = self._active()
        if run.reported:
            raise gymnasium.error.ResetNeeded(
                f"step() after the episode ended ({run.reason!r}): call reset() first"
            )
        vertex = self._as_vertex(action)
        grasp_cost, fold_reward, invalid_penalty = self._rewards
        if run.reason:  # ended before this step (at the reset): report it
            run.reported = True
            return self._observation(), 0.0, *self._ends(run), self._info(invalid=False)
        assert run.decision is not None
        if not self._mask(run)[vertex]:
            return self._observation(), -invalid_penalty, False, False, self._info(invalid=True)
        grasps = run.ep.record.grasps
        self._act(run, vertex)
        reward = -grasp_cost * (run.ep.record.grasps - grasps)
        if run.reason == "folded":
            reward += fold_reward
        run.obs = self._make_obs(run)
        terminated, truncated = self._ends(run)
        run.reported = terminated or truncated
        return self._observation(), float(reward), terminated, truncated, self._info(invalid=False)

    def close(self) -> None:
        """Free the renderer's GL context and the reset cache (closing twice is fine)."""
        self.robot.cameras.rig.close()
        self._cache.clear()
        self._run = None

    def greedy_action(self, obs: dict[str, Any] | None = None) -> int:
        """The action the paper's greedy policy (Sec. III-B step 4) would take.

        The valid vertex with the smallest geodesic distance to the target shoulder(s)
        (:class:`~clothfold.policy.GreedyPolicy`), i.e. the first point the procedure's
        :meth:`~clothfold.procedure.FoldingProcedure.run` would try. (``run`` falls back to the
        next points when that one has no reachable valid pose; a step tries only its action.)

        Parameters
        ----------
        obs : dict, optional
            An observation of this environment; default the current one. Only its
            ``action_mask`` and ``held_vertex`` are read.

        Returns
        -------
        int
            The vertex; 0 when no action is valid (the episode has ended: any action reports
            it).
        """
        if obs is None:
            obs = self._active().obs
        mask = np.asarray(obs["action_mask"]).reshape(-1)
        if mask.shape != (self._n_vertices,):
            raise InvalidInputError(
                f"obs['action_mask']: expected shape ({self._n_vertices},), got {mask.shape}"
            )
        held = int(obs["held_vertex"])
        candidates = np.flatnonzero(mask)
        if len(candidates) == 0:
            return 0
        ranking = self._greedy.rank(
            candidates, None if held < 0 else held, self.procedure.shoulders, self._D
        )
        return int(ranking.vertices[0]) if len(ranking) else 0

    # -- the episode --------------------------------------------------------------------------
    def _active(self) -> _Run:
        if self._run is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        return self._run

    def _as_vertex(self, action: Any) -> int:
        a = action.item() if isinstance(action, np.ndarray) and action.shape == () else action
        if isinstance(a, bool | np.bool_) or not isinstance(a, int | np.integer):
            raise InvalidInputError(
                f"action: expected a vertex index (int) in [0, {self._n_vertices}), "
                f"got {action!r} ({type(action).__name__})"
            )
        if not 0 <= int(a) < self._n_vertices:
            raise InvalidInputError(
                f"action: expected a vertex index in [0, {self._n_vertices}), got {int(a)}"
            )
        return int(a)

    def _start(self, seed: int) -> _Run:
        """Reset the simulator, pick up and scan up to the first decision (or the end)."""
        proc = self.procedure
        self.robot.reset(seed)
        run = _Run(ep=proc._new_episode(seed, None))
        arm = proc._pick_up(run.ep)
        if arm is None:
            self._end(run, proc._over_limits(run.ep) or "pick-up failed")
        else:
            self._advance(run, arm)
        run.obs = self._make_obs(run)
        return run

    def _snapshot(self, run: _Run) -> _Snapshot:
        ep = run.ep
        kept = copy.copy(run)
        kept.ep = copy.copy(ep)
        kept.ep.recorder = cast(Any, None)  # refers to the robot; rebuilt on restore
        kept = copy.deepcopy(kept)
        return _Snapshot(self.robot.save_state(name="gym reset"), kept)

    def _restore(self, snap: _Snapshot) -> _Run:
        self.robot.load_state(snap.state)
        run = copy.deepcopy(snap.run)
        run.ep.recorder = StepRecorder(self.robot, run.ep.record)
        run.ep.wall_start = time.perf_counter()
        return run

    def _end(self, run: _Run, reason: str) -> None:
        run.reason = reason
        run.decision = None
        self.procedure._finish(run.ep, reason, success=reason == "folded")

    def _ends(self, run: _Run) -> tuple[bool, bool]:
        """(terminated, truncated) of the run now."""
        if not run.reason:
            return False, False
        truncated = run.reason in _TRUNCATING
        return not truncated, truncated

    def _advance(self, run: _Run, arm: Arm) -> None:
        """Scan the shirt held by ``arm`` until a decision exists (the procedure's steps 2-3)."""
        proc, cfg, ep = self.procedure, self.procedure.config, run.ep
        run.decision = None
        while True:
            d = proc._next_decision(ep, arm)
            if isinstance(d, str):
                return self._end(run, d)
            run.decision = d
            if self._mask(run).any():
                return None
            # nothing to grasp: as the procedure, a cycle without a reachable valid pose
            run.decision = None
            with ep.recorder.step(
                "plan", compute=True, arm=other_arm(d.arm), candidates_tried=0, found=False
            ):
                pass
            ep.idle_cycles += 1
            if ep.idle_cycles >= cfg.max_idle_cycles:
                return self._end(run, "no reachable valid grasp pose")
            arm = d.arm

    def _act(self, run: _Run, vertex: int) -> None:
        """Steps 4-8 of the procedure's loop with ``vertex`` as the chosen grasp point."""
        proc, ep = self.procedure, run.ep
        d = run.decision
        assert d is not None
        grasps = ep.record.grasps
        self._chosen.vertex = vertex
        try:
            outcome = proc._regrasp(ep, d.arm, d.observation, d.held_vertex, d.views)
        finally:
            self._chosen.vertex = -1
        after = proc._after_regrasp(ep, d, outcome, grasps)
        if isinstance(after, tuple):
            return self._end(run, after[0])
        return self._advance(run, after)

    # -- observation and info -----------------------------------------------------------------
    def _mask(self, run: _Run) -> NDArray[np.int8]:
        mask = np.zeros(self._n_vertices, dtype=np.int8)
        d = run.decision
        if d is None:
            return mask
        for marker in np.asarray(d.observation.marker_ids).tolist():
            v = self._marker_vertices.get(int(marker))
            if v is not None:
                mask[v] = 1
        mask[d.held_vertex] = 0
        for v in run.ep.futile:
            if 0 <= v < self._n_vertices:
                mask[v] = 0
        return mask

    def _make_obs(self, run: _Run) -> dict[str, Any]:
        n_m = self._n_markers
        ids = np.full(n_m, -1, dtype=np.int64)
        pos = np.zeros((n_m, 3), dtype=np.float32)
        d = run.decision
        if d is None and run.reason:  # ended: the last sight stays, nothing is valid
            last = run.obs
            if last:
                out = {k: np.copy(v) if isinstance(v, np.ndarray) else v for k, v in last.items()}
                out["action_mask"] = np.zeros(self._n_vertices, dtype=np.int8)
                out["holding_arm"] = self._holding_arm()
                return out
        held = -1
        if d is not None:
            seen = np.asarray(d.observation.marker_ids, dtype=np.int64).reshape(-1)
            X = np.asarray(d.observation.marker_positions, dtype=float).reshape(-1, 3)
            known = np.array([int(i) in self._marker_vertices for i in seen], dtype=bool)
            seen, X = seen[known], X[known]
            seen, first = np.unique(seen, return_index=True)
            k = min(len(seen), n_m)
            ids[:k] = seen[:k]
            pos[:k] = np.clip(X[first][:k], -MAX_POSITION, MAX_POSITION)
            held = d.held_vertex
        obs: dict[str, Any] = {
            "marker_ids": ids,
            "marker_positions": pos,
            "n_markers": np.int64(np.count_nonzero(ids >= 0)),
            "held_vertex": np.int64(held),
            "holding_arm": self._holding_arm() if d is None else np.int64(ARMS.index(d.arm)),
            "action_mask": self._mask(run),
        }
        if self._depth_shape is not None:
            obs["depth"] = self._depth(None if d is None else _last_stop(d.views))
        return obs

    def _holding_arm(self) -> np.int64:
        holding = [i for i, a in enumerate(ARMS) if self.robot.holding(a)]
        return np.int64(holding[0] if len(holding) == 1 else -1)

    def _depth(self, views: list[View] | None) -> NDArray[np.float32]:
        assert self._depth_shape is not None
        h, w = self._depth_shape
        head = [v for v in views or [] if v.camera == "head"]
        head = [v for v in head if not v.shadows] or head
        if not head:
            return np.zeros((h, w), dtype=np.float32)
        depth = np.asarray(head[-1].depth, dtype=np.float64)
        if depth.dtype.kind in "ui":  # pragma: no cover - the simulator's depth is metric float
            depth = depth / 1000.0
        H, W = depth.shape
        rows = ((np.arange(h) + 0.5) * H / h).astype(int)
        cols = ((np.arange(w) + 0.5) * W / w).astype(int)
        small = depth[np.ix_(rows, cols)]
        small = np.where(np.isfinite(small), small, 0.0)
        return np.clip(small, 0.0, MAX_DEPTH).astype(np.float32)

    def _observation(self) -> dict[str, Any]:
        run = self._active()
        return {k: np.copy(v) if isinstance(v, np.ndarray) else v for k, v in run.obs.items()}

    def _info(self, *, invalid: bool) -> dict[str, Any]:
        run = self._active()
        truth = self.robot.truth(markers=False)
        held = truth.get("held_vertices", {})
        true_held: dict[str, list[int] | None] = {
            a: None if held.get(a) is None else [int(v) for v in held[a]] for a in ARMS
        }
        info: dict[str, Any] = {
            "reason": run.reason,
            "grasps": int(run.ep.record.grasps),
            "robot_time": float(self.robot.time),
            "invalid_action": bool(invalid),
            "true_held": true_held,
            "truly_at_shoulders": bool(
                held_at_shoulders(true_held, self._D, self.procedure.shoulders, TRUTH_TOLERANCE)
            ),
        }
        if any(s.kind == "fold" and s.info.get("ran") for s in run.ep.record.steps):
            info["fold_quality"] = fold_quality(
                truth["cloth_vertices"],
                self._mesh.faces,
                table_height=self.robot.config.table_top,
                outline_size=ideal_fold_outline(getattr(self._mesh, "size", "M")),
            )
        return info


if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="clothfold.sim.gym_env:FoldingEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )
