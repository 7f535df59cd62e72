"""Perception (paper Sec. IV and VI-A): markers, point clouds, fold lines, segmentation.

:mod:`.scan` puts them together: a scan's views → one :class:`Observation` of the held shirt
(:class:`ScanPerceiver`, the folding procedure's perception); :mod:`.print_colours` makes the
grey image the fold detector sees on a printed shirt.

Pure numpy / OpenCV / scipy; nothing here imports the simulator. Synthetic test scenes with
ground truth live in :mod:`clothfold.perception.synthetic` (imported explicitly).
"""

from __future__ import annotations

from clothfold.perception.bent_markers import (
    BENT_THRESHOLD_WINDOWS,
    decode_bent_marker,
    find_bent_markers,
)
from clothfold.perception.cloud import (
    PointCloud,
    VoxelDownsample,
    depth_to_points,
    estimate_normals,
    pixel_rays,
    project_points,
    register_views,
    remove_outliers,
    valid_depth,
    voxel_downsample,
)
from clothfold.perception.folds import (
    MAX_FOLD_IMAGE_PIXELS,
    FoldLine2D,
    FoldLine3D,
    PlaneFit,
    detect_fold_lines,
    fit_plane_ransac,
    fold_ridge_response,
    lift_fold_lines,
)
from clothfold.perception.markers import (
    DEFAULT_DICTIONARY,
    FusedMarkers,
    MarkerDetections,
    MarkerPositions,
    aruco_dictionary,
    detect_markers,
    fuse_marker_observations,
    marker_corners_3d,
    marker_positions_3d,
    marker_vertices_of,
    markers_from_views,
    point_in_marker_frame,
)
from clothfold.perception.print_colours import print_colours, print_grey_weights, weighted_grey
from clothfold.perception.scan import (
    CLOTH_FOLD_OPTIONS,
    CLOTH_MARKER_PARAMETERS,
    FoldDetectorOptions,
    Observation,
    ScanPerceiver,
    ScanPerceiverOptions,
    default_perceiver,
    markers_nearer_to_holder,
    unique_detections,
    views_for_arm,
)
from clothfold.perception.segmentation import (
    CutLines,
    as_lines3d,
    perpendiculars,
    segment_by_fold_lines,
    select_cut_lines,
)

__all__ = [
    # markers (Sec. IV-A)
    "DEFAULT_DICTIONARY",
    "MarkerDetections",
    "MarkerPositions",
    "FusedMarkers",
    "aruco_dictionary",
    "detect_markers",
    "marker_positions_3d",
    "marker_corners_3d",
    "point_in_marker_frame",
    "fuse_marker_observations",
    "markers_from_views",
    "marker_vertices_of",
    # point clouds (Sec. IV-B, VI-B)
    "PointCloud",
    "VoxelDownsample",
    "depth_to_points",
    "valid_depth",
    "project_points",
    "pixel_rays",
    "register_views",
    "voxel_downsample",
    "remove_outliers",
    "estimate_normals",
    # fold lines (Sec. VI-A)
    "MAX_FOLD_IMAGE_PIXELS",
    "FoldLine2D",
    "FoldLine3D",
    "PlaneFit",
    "fold_ridge_response",
    "detect_fold_lines",
    "fit_plane_ransac",
    "lift_fold_lines",
    # segmentation (Sec. VI-A)
    "CutLines",
    "as_lines3d",
    "perpendiculars",
    "select_cut_lines",
    "segment_by_fold_lines",
    # markers bent on the cloth (Sec. IV-A, an extension)
    "BENT_THRESHOLD_WINDOWS",
    "decode_bent_marker",
    "find_bent_markers",
    # print colours (Sec. VI-A, an extension)
    "print_colours",
    "print_grey_weights",
    "weighted_grey",
    # the scan → observation (Sec. IV, VI-A)
    "Observation",
    "CLOTH_MARKER_PARAMETERS",
    "FoldDetectorOptions",
    "CLOTH_FOLD_OPTIONS",
    "ScanPerceiver",
    "ScanPerceiverOptions",
    "default_perceiver",
    "markers_nearer_to_holder",
    "unique_detections",
    "views_for_arm",
]
