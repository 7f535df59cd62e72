"""One folding episode in the simulator, end to end (paper Fig. 1), for notebooks and the CLI.

>>> from clothfold.sim import run_episode                       # doctest: +SKIP
>>> record = run_episode(seed=0)                                # doctest: +SKIP
>>> record.success, record.grasps, record.reason                # doctest: +SKIP

:func:`run_episode` builds a :class:`~clothfold.sim.SimRobot`, drops the shirt, runs the
:class:`~clothfold.procedure.FoldingProcedure` with the default perception, estimation and grasp
planning (:func:`clothfold.build_procedure`) and scores the fold against the ideal folded
outline with the simulator's ground truth. Everything random comes from ``seed``.
"""

from __future__ import annotations

import functools
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from clothfold.experiments import fold_quality
from clothfold.garment import tshirt_dimensions
from clothfold.grasping import GraspScorer
from clothfold.procedure import EpisodeRecord, ProcedureConfig, StepRecord, build_procedure
from clothfold.procedure.records import jsonable
from clothfold.sim.backend import SimRobot
from clothfold.sim.calibration import marker_estimator
from clothfold.sim.scene import SimConfig
from clothfold.sim.video import EpisodeVideo
from clothfold.views_io import ViewRecorder

__all__ = ["run_episode", "ideal_fold_outline"]


def ideal_fold_outline(size: str) -> tuple[float, float]:
    """(width, length) [m] of the shirt after the paper's open-loop fold (Sec. III-B step 8).

    Sleeves and sides are turned in behind the body and the shirt is laid down in one folding
    motion, halving it along its length: the ideal result is the body's chest width by half its
    length.
    """
    dims = tshirt_dimensions(size)
    return dims.chest_width, dims.body_length / 2


class _StateSaver:
    """An ``on_step`` hook that saves the simulator state after each step, then chains on."""

    def __init__(
        self,
        robot: SimRobot,
        directory: Path,
        seed: int,
        then: Callable[[StepRecord], None] | None,
    ) -> None:
        directory.mkdir(parents=True, exist_ok=True)
        self.robot, self.directory, self.seed, self.then = robot, directory, seed, then
        self.k = 0

    def __call__(self, step: StepRecord) -> None:
        info = {"seed": self.seed, "step": self.k, "kind": step.kind}
        info["step_info"] = json.loads(json.dumps(jsonable(step.info), default=str))
        self.robot.save_state(
            self.directory / f"{self.k:03d}_{step.kind}.npz", name=f"after {step.kind}", info=info
        )
        self.k += 1
        if self.then is not None:
            self.then(step)


def run_episode(
    seed: int,
    *,
    sim_config: SimConfig | None = None,
    config: ProcedureConfig | None = None,
    scorer: GraspScorer | str | None = "default",
    policy: Any = None,
    video: str | os.PathLike[str] | None = None,
    on_step: Callable[[StepRecord], None] | None = None,
    save_states: str | os.PathLike[str] | None = None,
    save_views: str | os.PathLike[str] | None = None,
    fold_view: str | os.PathLike[str] | None = None,
) -> EpisodeRecord:
    """Run one episode on a fresh simulator and return its record.

    Parameters
    ----------
    seed : int
        Seeds the shirt's crumpled start and every random choice of the procedure.
    sim_config : SimConfig, optional
        Scene variant (mesh resolution, stiffness, cameras).
    config : ProcedureConfig, optional
        Limits of the procedure (grasp budget, time limits, views per scan).
    scorer : GraspScorer, "default" or None
        Grasp score function (Sec. VI-C): by default the one fitted on the shipped simulator
        grasps (:func:`clothfold.grasping.default_scorer`); ``None`` keeps the sampler's order.
    policy : object with ``rank``, optional
        Grasp-point policy; the paper's greedy policy by default.
    video : str or path-like, optional
        Write an MP4 of the episode from a viewing camera, the current step written on it
        (:class:`~clothfold.sim.video.EpisodeVideo`; needs the ``viz`` extra).
    on_step : callable, optional
        Called with each :class:`~clothfold.procedure.StepRecord` as it ends (live logging).
    save_states : str or path-like, optional
        Directory: save the simulator state (:mod:`clothfold.sim.state`) at the end of every step
        as ``<k:03d>_<kind>.npz`` (``k`` the step's index in the record). The moments of an
        episode are there: after the pick-up (``000_pickup``), before each grasp (the ``plan``
        step before it), before each verification (the ``grasp`` step before it) and before the
        fold (the ``verify`` step). ``SimRobot.load_state`` continues from any of them
        bit-identically. Saving does not change the run.
    save_views : str or path-like, optional
        Directory: save every view the robot captures (scan stops, one-stop looks,
        verification) as ``view_<k:04d>_<kind>/`` plus ``index.json``
        (:class:`clothfold.views_io.ViewRecorder`, ``meta`` ``{"seed": seed}``; read them with
        :func:`clothfold.views_io.load_views`). Views carry no ground truth. Saving does not
        change the run.
    fold_view : str or path-like, optional
        When the fold ran, write a top view of the folded shirt there (PNG,
        :func:`clothfold.experiments.fold_top_view`; skipped without the ``viz`` extra).

    Returns
    -------
    EpisodeRecord
        With ``seed`` and, when the fold ran, ``fold_quality``.
    """
    robot = SimRobot(sim_config, seed=int(seed))
    mesh = robot.scene.mesh
    recorder = EpisodeVideo(robot, video) if video is not None else None
    views = None
    try:
        driven: Any = robot if recorder is None else recorder.narrated
        if save_views is not None:
            views = ViewRecorder(driven, save_views, meta={"seed": int(seed)})
            driven = views.robot
        proc = build_procedure(
            driven,
            mesh,
            scorer=scorer,
            policy=policy,
            config=config,
            truth=functools.partial(robot.truth, markers=False),
            estimator=marker_estimator(mesh),
        )
        step_hook = on_step
        if save_states is not None:
            step_hook = _StateSaver(robot, Path(save_states), int(seed), on_step)
        if views is not None:
            views.then = step_hook
            step_hook = views
        record = proc.run(rng=int(seed), on_step=step_hook)
    finally:
        if views is not None:
            views.close()
        if recorder is not None:
            recorder.close()
    record.seed = int(seed)
    if any(s.kind == "fold" and s.info.get("ran") for s in record.steps):
        truth = robot.truth()
        size = getattr(mesh, "size", "M")
        record.fold_quality = fold_quality(
            truth["cloth_vertices"],
            mesh.faces,
            table_height=robot.config.table_top,
            outline_size=ideal_fold_outline(size),
        )
        if fold_view is not None:
            _write_fold_view(truth["cloth_vertices"], mesh.faces, robot, size, seed, fold_view)
    return record


def _write_fold_view(
    vertices: Any, faces: Any, robot: SimRobot, size: str, seed: int, path: Any
) -> None:
    """The top view of the folded shirt (``run_episode(fold_view=)``); none without matplotlib."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return
    from clothfold.experiments import fold_top_view

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    outline = ideal_fold_outline(size)
    q = fold_quality(vertices, faces, table_height=robot.config.table_top, outline_size=outline)
    fold_top_view(
        vertices,
        faces,
        table_height=robot.config.table_top,
        outline_size=outline,
        path=path,
        title=f"seed {seed}: IoU {q['iou']:.2f} with the ideal folded outline",
    )
