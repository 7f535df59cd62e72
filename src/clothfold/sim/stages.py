"""One stage of the folding procedure from many saved simulator states, scored against the truth.

A saved state (:mod:`clothfold.sim.state`, e.g. from ``clothfold fold --save-states``) is a
moment of an episode. :func:`run_stage` loads each state into one simulator and runs a single
stage of the procedure (paper Fig. 1) from it:

* ``"verify"`` — Sec. III-B step 7 with the procedure's own perception and estimator
  (:meth:`clothfold.procedure.FoldingProcedure.verify`), beside the truth: whether each gripper
  truly holds a different shoulder (:func:`clothfold.experiments.held_at_shoulders`);
* ``"fold"`` — step 8, the open-loop fold, and the quality of the result
  (:func:`clothfold.experiments.fold_quality`), beside whether the shoulders were truly held;
* ``"scan"`` — steps 2-3 from a state where one gripper holds the shirt: the scan, the markers
  decoded and the held-vertex estimate against the truly held vertices;
* ``"regrasp"`` — steps 2-6 once (:meth:`clothfold.procedure.FoldingProcedure.regrasp`): the
  scan and estimate as above, then the grasp of the best reachable point with the other
  gripper, and where that gripper truly holds the shirt against the point it aimed at.

Each state gives one row; the rows are what a benchmark of that stage needs (e.g. the
verification's true- and false-positive rates over a library of labelled states).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from clothfold.errors import InvalidInputError
from clothfold.experiments import fold_quality, held_at_shoulders
from clothfold.geodesic import mesh_geodesics
from clothfold.procedure import ProcedureConfig, build_procedure

from .backend import SimRobot
from .calibration import marker_estimator
from .episode import ideal_fold_outline
from .scene import SimConfig
from .state import SimState

__all__ = ["STAGES", "run_stage"]

STAGES = ("verify", "fold", "scan", "regrasp")
"""The stages :func:`run_stage` runs."""


def run_stage(
    stage: str,
    states: Iterable[SimState | str | os.PathLike[str]],
    *,
    sim_config: SimConfig | None = None,
    shoulder_tolerance: float = 0.05,
    robot: SimRobot | None = None,
    config: ProcedureConfig | None = None,
) -> list[dict[str, Any]]:
    """Run ``stage`` from every state and return one row per state.

    Parameters
    ----------
    stage : {"verify", "fold", "scan", "regrasp"}
        Which stage (module docstring).
    states : iterable of SimState or path-like
        Saved states (``.npz`` files or loaded :class:`SimState`).
    sim_config : SimConfig, optional
        The scene the states were saved from (default ``SimConfig()``); a state of another scene
        is refused with :class:`~clothfold.errors.InvalidInputError`.
    shoulder_tolerance : float
        Geodesic distance [m] within which a held vertex counts as the shoulder (truth).
    robot : SimRobot, optional
        Run in this simulator (its scene must be the states'; it is left in the state after the
        last stage) instead of a new one built from ``sim_config``.
    config : ProcedureConfig, optional
        The procedure's settings for ``"verify"``, ``"scan"`` and ``"regrasp"`` (default
        ``ProcedureConfig()``), e.g. to compare two on the same states.

    Returns
    -------
    list of dict
        ``state`` (its name), ``file`` (or ``None``), ``stage``, ``truly_at_shoulders`` (truth
        at the start), ``true_held`` (held vertices by arm), and for ``"verify"``: ``ok``,
        ``held``, ``at_shoulder``, ``n_views``, ``keep``; for ``"fold"``: ``ran``, ``fault``
        and the :func:`~clothfold.experiments.fold_quality` figures (``iou``, ``on_table``, ...);
        for ``"scan"`` and ``"regrasp"``: ``arm`` (holding), ``n_markers``, ``vertex`` (the
        estimate or ``None``), ``error_m`` (its geodesic distance to the nearest truly held
        vertex), ``hit`` (error within ``shoulder_tolerance``), and for ``"regrasp"`` also
        ``target`` (the vertex aimed at or ``None``), ``located`` (how its point was located:
        ``"seen"``, ``"cloud"``), ``success``, ``grasped`` (the vertices the other gripper truly
        holds), ``target_error_m`` and ``both_at_shoulders`` (truth after the grasp). Every row
        has ``robot_time`` [s].
    """
    if stage not in STAGES:
        raise InvalidInputError(f"stage: expected one of {list(STAGES)}, got {stage!r}")
    items: Sequence[SimState | str | os.PathLike[str]] = list(states)
    if not items:
        raise InvalidInputError("states: expected at least one saved state, got none")
    if config is not None and not isinstance(config, ProcedureConfig):
        raise InvalidInputError(
            f"config: expected a ProcedureConfig or None, got {type(config).__name__}"
        )
    if robot is None:
        robot = SimRobot(sim_config)
    elif not isinstance(robot, SimRobot):
        raise InvalidInputError(f"robot: expected a SimRobot or None, got {type(robot).__name__}")
    mesh = robot.scene.mesh
    D = mesh_geodesics(mesh)
    shoulders = list(mesh.shoulder_vertices)
    proc = build_procedure(  # one procedure for every state: it reads the robot as it is now
        robot,
        mesh,
        geodesics=D,
        config=config,
        scorer=None,
        truth=functools.partial(robot.truth, markers=False),
        estimator=marker_estimator(mesh, D),
    )
    rows = []
    for item in items:
        state = item if isinstance(item, SimState) else SimState.load(item)
        robot.load_state(state)
        held = robot.truth(markers=False)["held_vertices"]
        row: dict[str, Any] = {
            "state": state.name,
            "file": None if isinstance(item, SimState) else str(Path(item)),
            "stage": stage,
            "true_held": held,
            "truly_at_shoulders": held_at_shoulders(held, D, shoulders, shoulder_tolerance),
        }
        if stage == "verify":
            step = proc.verify()
            row.update({k: step.info.get(k) for k in ("ok", "held", "at_shoulder", "n_views")})
            row["keep"] = step.info.get("keep")
            row["robot_time"] = step.robot_time
        elif stage in ("scan", "regrasp"):
            row.update(_regrasp_row(proc, robot, held, D, shoulders, stage, shoulder_tolerance))
        else:
            t0 = robot.time
            ran = bool(robot.fold())
            row["robot_time"] = robot.time - t0
            row.update(ran=ran, fault=robot.fault)
            if ran:
                row.update(
                    fold_quality(
                        robot.truth(markers=False)["cloth_vertices"],
                        mesh.faces,
                        table_height=robot.config.table_top,
                        outline_size=ideal_fold_outline(getattr(mesh, "size", "M")),
                    )
                )
        rows.append(row)
    return rows


def _nearest(D: Any, vertex: int | None, vertices: Sequence[int]) -> float | None:
    """Geodesic distance [m] from ``vertex`` to the nearest of ``vertices`` (None: no data)."""
    if vertex is None or not len(vertices):
        return None
    return float(min(D[int(vertex), int(v)] for v in vertices))


def _regrasp_row(
    proc: Any,
    robot: SimRobot,
    held: dict[str, list[int]],
    D: Any,
    shoulders: list[int],
    stage: str,
    tolerance: float,
) -> dict[str, Any]:
    holding = [a for a, h in held.items() if h]
    if len(holding) != 1:
        raise InvalidInputError(
            f"states: a {stage!r} stage needs one gripper holding the shirt, got {holding}"
        )
    arm = holding[0]
    t0 = robot.time
    steps = proc.regrasp(arm, grasp=stage == "regrasp", rng=0)
    est: dict[str, Any] = next((st.info for st in steps if st.kind == "estimate"), {})
    vertex = est.get("vertex")
    error = _nearest(D, vertex, held[arm])
    row: dict[str, Any] = {
        "arm": arm,
        "n_markers": est.get("n_markers", 0),
        "vertex": vertex,
        "error_m": error,
        "hit": error is not None and error <= tolerance,
    }
    if stage == "regrasp":
        g = next((st.info for st in steps if st.kind == "grasp"), None)
        after = robot.truth(markers=False)["held_vertices"]
        free = "right" if arm == "left" else "left"
        grasped = list(after.get(free) or [])
        target = None if g is None else g.get("vertex")
        plans = [st.info for st in steps if st.kind == "plan" and st.info.get("reachable")]
        row.update(
            target=target,
            located=plans[-1].get("located") if plans else None,
            success=bool(g and g.get("success")),
            grasped=grasped,
            target_error_m=_nearest(D, target, grasped),
            both_at_shoulders=held_at_shoulders(after, D, shoulders, tolerance),
        )
    row["robot_time"] = robot.time - t0
    return row
