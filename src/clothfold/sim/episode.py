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
import os
from collections.abc import Callable
from typing import Any

from clothfold.experiments import fold_quality
from clothfold.garment import tshirt_dimensions
from clothfold.grasping import GraspScorer
from clothfold.procedure import EpisodeRecord, ProcedureConfig, StepRecord, build_procedure
from clothfold.sim.backend import SimRobot
from clothfold.sim.calibration import marker_estimator
from clothfold.sim.scene import SimConfig
from clothfold.sim.video import EpisodeVideo

__all__ = ["run_episode", "ideal_fold_outline"]


def ideal_fold_outline(size: str) -> tuple[float, float]:
    """(width, length) [m] of the shirt after the paper's open-loop fold (Sec. III-B step 8).

    Sleeves and sides are turned in behind the body and the shirt is laid down in one folding
    motion, halving it along its length: the ideal result is the body's chest width by half its
    length.
    """
    dims = tshirt_dimensions(size)
    return dims.chest_width, dims.body_length / 2


def run_episode(
    seed: int,
    *,
    sim_config: SimConfig | None = None,
    config: ProcedureConfig | None = None,
    scorer: GraspScorer | str | None = "default",
    policy: Any = None,
    video: str | os.PathLike[str] | None = None,
    on_step: Callable[[StepRecord], None] | None = None,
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

    Returns
    -------
    EpisodeRecord
        With ``seed`` and, when the fold ran, ``fold_quality``.
    """
    robot = SimRobot(sim_config, seed=int(seed))
    mesh = robot.scene.mesh
    recorder = EpisodeVideo(robot, video) if video is not None else None
    try:
        proc = build_procedure(
            robot if recorder is None else recorder.narrated,
            mesh,
            scorer=scorer,
            policy=policy,
            config=config,
            truth=functools.partial(robot.truth, markers=False),
            estimator=marker_estimator(mesh),
        )
        record = proc.run(rng=int(seed), on_step=on_step)
    finally:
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
    return record
