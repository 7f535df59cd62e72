"""A ready :class:`~clothfold.procedure.FoldingProcedure` with the default components."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from clothfold.errors import InvalidInputError
from clothfold.estimation import MarkerEstimator
from clothfold.garment import TshirtMesh
from clothfold.geodesic import mesh_geodesics
from clothfold.grasping import GraspScorer, default_scorer
from clothfold.grasping.planner import CloudGraspPlanner
from clothfold.interface import Robot
from clothfold.perception.scan import ScanPerceiver, default_perceiver
from clothfold.policy import GreedyPolicy

from .config import ProcedureConfig
from .loop import FoldingProcedure
from .protocols import HeldVertexEstimator

__all__ = ["build_procedure"]


def build_procedure(
    robot: Robot,
    mesh: TshirtMesh,
    *,
    geodesics: NDArray[np.floating] | None = None,
    scorer: GraspScorer | str | None = "default",
    policy: Any = None,
    config: ProcedureConfig | None = None,
    perceiver: ScanPerceiver | None = None,
    planner: CloudGraspPlanner | None = None,
    truth: Any = None,
    estimator: HeldVertexEstimator | None = None,
) -> FoldingProcedure:
    """A :class:`~clothfold.procedure.FoldingProcedure` with the default components.

    Parameters
    ----------
    robot : Robot
        The robot (simulated or real).
    mesh : TshirtMesh
        The shirt's model: markers, shoulders, texture.
    geodesics : (V, V) array, optional
        Geodesic table of ``mesh`` [m]; default :func:`~clothfold.geodesic.mesh_geodesics`.
    scorer : GraspScorer, "default" or None
        The grasp score function (Sec. VI-C): a fitted :class:`~clothfold.grasping.GraspScorer`,
        ``"default"`` (:func:`~clothfold.grasping.default_scorer`, fitted on the shipped
        simulator grasps) or ``None`` (no scoring: the sampler's order, every valid pose kept).
        ``planner`` overrides it.
    policy : GraspPointPolicy, optional
        Default: the paper's :class:`~clothfold.policy.GreedyPolicy`.
    config : ProcedureConfig, optional
    perceiver : ScanPerceiver, optional
        Default :func:`~clothfold.perception.default_perceiver` of ``mesh``.
    planner : CloudGraspPlanner, optional
        Default :class:`~clothfold.grasping.CloudGraspPlanner` with ``scorer``.
    truth : callable, optional
        The robot's ground truth (e.g. ``SimRobot.truth``), recorded for evaluation only.
    estimator : HeldVertexEstimator, optional
        Default :class:`~clothfold.estimation.MarkerEstimator` of ``mesh`` with the hanging
        model's noise (the simulator passes its calibrated one,
        :func:`clothfold.sim.calibration.marker_estimator`).
    """
    if not isinstance(mesh, TshirtMesh):
        raise InvalidInputError(f"mesh: expected a TshirtMesh, got {type(mesh).__name__}")
    if isinstance(scorer, str):
        if scorer != "default":
            raise InvalidInputError(
                f"scorer: expected a GraspScorer, 'default' or None, got {scorer!r}"
            )
        scorer = default_scorer() if planner is None else None
    elif scorer is not None and not isinstance(scorer, GraspScorer):
        raise InvalidInputError(
            f"scorer: expected a GraspScorer, 'default' or None, got {type(scorer).__name__}"
        )
    if estimator is not None and not callable(estimator):
        raise InvalidInputError(
            f"estimator: expected a callable or None, got {type(estimator).__name__}"
        )
    D = mesh_geodesics(mesh) if geodesics is None else np.asarray(geodesics)
    cfg = config or ProcedureConfig()
    return FoldingProcedure(
        robot,
        shoulders=mesh.shoulder_vertices,
        geodesics=D,
        marker_vertices=mesh.marker_vertices,
        perceive=perceiver or default_perceiver(mesh),
        estimate=MarkerEstimator(mesh, D) if estimator is None else estimator,
        plan=planner or CloudGraspPlanner(scorer=scorer),
        policy=policy or GreedyPolicy(near_tolerance=cfg.shoulder_tolerance),
        config=cfg,
        truth=truth,
        marker_offsets=dict(
            zip(
                (int(i) for i in mesh.marker_ids),
                mesh.marker_frame_coordinates(mesh.shoulder_vertices),
                strict=True,
            )
        ),
    )
