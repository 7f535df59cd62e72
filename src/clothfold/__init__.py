"""clothfold: bimanual robotic T-shirt folding after Bersch, Pitzer & Kammel (IROS 2011).

The top level exposes the pure algorithms (numpy in, numpy / dataclasses out); the sub-packages
:mod:`clothfold.perception` and :mod:`clothfold.grasping` hold the rest of their modules' names.
The MuJoCo simulator lives in :mod:`clothfold.sim` and is imported explicitly; importing
:mod:`clothfold` never imports :mod:`mujoco`.
"""

from __future__ import annotations

from .errors import ClothfoldError, InvalidInputError, SimulationError
from .estimation import (
    MarkerEstimator,
    ShoulderGraspCheck,
    VertexEstimate,
    estimate_grasped_vertex,
    simulate_hanging_markers,
    verify_shoulder_grasp,
)
from .experiments import summarise_episodes, wilson_interval, write_report
from .garment import TshirtMesh, build_tshirt_mesh, load_tshirt_mesh
from .geodesic import GeodesicSolver, check_mesh, geodesic_distances, mesh_geodesics
from .grasping import (
    FEATURE_NAMES,
    CloudGraspPlanner,
    GraspPose,
    GraspScorer,
    GripperModel,
    evaluate_scorer,
    grasp_features,
    sample_grasp_poses,
)
from .interface import GraspOutcome, Robot, View
from .perception import (
    FoldLine2D,
    FoldLine3D,
    MarkerDetections,
    ScanPerceiver,
    default_perceiver,
    detect_fold_lines,
    detect_markers,
    lift_fold_lines,
    markers_from_views,
    register_views,
    segment_by_fold_lines,
)
from .policy import GraspPointRanking, GreedyPolicy, rank_grasp_points
from .procedure import (
    EpisodeRecord,
    FoldingProcedure,
    Observation,
    ProcedureConfig,
    build_procedure,
)

# The one version source: the build reads it from here (pyproject [tool.hatch.version]), and
# `clothfold --version` and the run records print it.
__version__ = "0.1.0"

__all__ = [
    "__version__",
    # errors
    "ClothfoldError",
    "InvalidInputError",
    "SimulationError",
    # the T-shirt model and geodesics (Sec. IV-A)
    "TshirtMesh",
    "build_tshirt_mesh",
    "load_tshirt_mesh",
    "check_mesh",
    "GeodesicSolver",
    "geodesic_distances",
    "mesh_geodesics",
    # held-vertex estimation (Sec. V) and the greedy policy (Sec. III-B)
    "VertexEstimate",
    "estimate_grasped_vertex",
    "ShoulderGraspCheck",
    "verify_shoulder_grasp",
    "simulate_hanging_markers",
    "GraspPointRanking",
    "GreedyPolicy",
    "rank_grasp_points",
    # perception (Sec. IV, VI-A)
    "MarkerDetections",
    "detect_markers",
    "markers_from_views",
    "register_views",
    "FoldLine2D",
    "FoldLine3D",
    "detect_fold_lines",
    "lift_fold_lines",
    "segment_by_fold_lines",
    # grasping (Sec. VI-B, VI-C)
    "GripperModel",
    "GraspPose",
    "sample_grasp_poses",
    "FEATURE_NAMES",
    "grasp_features",
    "GraspScorer",
    "evaluate_scorer",
    # the procedure (Fig. 1) and experiments (Sec. VII-B)
    "Robot",
    "View",
    "GraspOutcome",
    "Observation",
    "ProcedureConfig",
    "EpisodeRecord",
    "FoldingProcedure",
    "ScanPerceiver",
    "MarkerEstimator",
    "CloudGraspPlanner",
    "build_procedure",
    "default_perceiver",
    "summarise_episodes",
    "wilson_interval",
    "write_report",
]
