"""Grasp pose generation and evaluation on cloth point clouds (paper Sec. VI-B, VI-C, VII-A).

* :mod:`.gripper` — the box gripper model and vectorised point-in-box counts;
* :mod:`.sampling` — random-tree pose sampling with roll / lateral / opening adjustment;
* :mod:`.features` — the paper's geometric grasp features;
* :mod:`.scoring` — the RBF-SVM score function, cross-validation, ROC, CSV training data;
* :mod:`.planner` — the folding procedure's grasp planner: segment, sample, score (Sec. VI-A..C);
* :mod:`.synthetic` — synthetic clouds and feature tables with known answers.
"""

from __future__ import annotations

from .features import FEATURE_NAMES, PAD_COVER_CELLS, grasp_features, pad_cover
from .gripper import BOX_NAMES, GraspPose, GripperModel, count_points_in_boxes
from .planner import CloudGraspPlanner
from .sampling import GraspSearch, SamplerOptions, point_spacing, sample_grasp_poses
from .scoring import (
    GRASP_DATA_FILENAME,
    PAPER_OPERATING_POINT,
    GraspScorer,
    ScorerReport,
    TrainingData,
    default_scorer,
    evaluate_scorer,
    grasp_data_path,
    load_training_csv,
    plot_roc,
    save_training_csv,
)
from .synthetic import (
    SyntheticCloud,
    flat_sheet_cloud,
    hairpin_fold_cloud,
    synthetic_feature_table,
)

__all__ = [
    # gripper model
    "BOX_NAMES",
    "GripperModel",
    "GraspPose",
    "count_points_in_boxes",
    # sampling
    "GraspSearch",
    "SamplerOptions",
    "point_spacing",
    "sample_grasp_poses",
    # features
    "FEATURE_NAMES",
    "PAD_COVER_CELLS",
    "grasp_features",
    "pad_cover",
    # scoring
    "PAPER_OPERATING_POINT",
    "GraspScorer",
    "ScorerReport",
    "TrainingData",
    "evaluate_scorer",
    "save_training_csv",
    "load_training_csv",
    "plot_roc",
    "GRASP_DATA_FILENAME",
    "grasp_data_path",
    "default_scorer",
    # the procedure's planner
    "CloudGraspPlanner",
    # synthetic data
    "SyntheticCloud",
    "hairpin_fold_cloud",
    "flat_sheet_cloud",
    "synthetic_feature_table",
]
