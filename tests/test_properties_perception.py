"""Property-based tests of perception and grasping (issue 18): clouds, segmentation, markers,
fold-line helpers, print colours, the gripper model, grasp features and sampling.

Same contract as ``test_properties_core.py``: one argument of a valid baseline call replaced by
an arbitrary value; the call returns a documented result or raises InvalidInputError naming it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from clothfold import transforms as tf
from clothfold.grasping import (
    GraspPose,
    GripperModel,
    count_points_in_boxes,
    grasp_features,
    sample_grasp_poses,
)
from clothfold.grasping.synthetic import flat_sheet_cloud
from clothfold.perception import (
    as_lines3d,
    depth_to_points,
    detect_markers,
    estimate_normals,
    fit_plane_ransac,
    fold_ridge_response,
    marker_vertices_of,
    perpendiculars,
    pixel_rays,
    print_grey_weights,
    project_points,
    remove_outliers,
    segment_by_fold_lines,
    select_cut_lines,
    valid_depth,
    voxel_downsample,
    weighted_grey,
)
from property_helpers import Case, finite_array, run_case

K = np.array([[50.0, 0.0, 8.0], [0.0, 50.0, 6.0], [0.0, 0.0, 1.0]])
DEPTH = np.full((12, 16), 1.5)
MASK = np.ones((12, 16), bool)
CAM = tf.make_pose(np.eye(3), [0.0, 0.0, 2.0])
RNG = np.random.default_rng(0)
CLOUD = RNG.normal(size=(40, 3)) * [0.1, 0.1, 0.001]
LINES = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [[0.0, 0.05, 0.0], [1.0, 0.0, 0.0]]])
IMAGE = np.full((32, 32), 200, np.uint8)
IMAGE[10:20, 10:20] = 30
SHEET = flat_sheet_cloud(rng=0)
GRIPPER = GripperModel()
POSE = GraspPose(
    position=np.asarray(SHEET.grasp_point, float),
    rotation=tf.frame_from_axes([1.0, 0, 0], [0.0, 1, 0]),
    opening=0.02,
)
BOXES_C, BOXES_H = GRIPPER.box_arrays()


def _pixels(out: Any) -> None:
    assert out.ndim == 2 and out.shape[1] == 2


def _rays(out: Any) -> None:
    origin, d = out
    assert origin.shape == (3,) and np.all(np.isfinite(origin))
    assert d.ndim == 2 and d.shape[1] == 3 and np.all(np.isfinite(d))


def _voxels(out: Any) -> None:
    assert np.all(np.isfinite(out.points)) and len(out.counts) == len(out.points)


def _bool_vector(out: Any) -> None:
    assert isinstance(out, np.ndarray) and out.dtype == np.bool_ and out.ndim == 1


def _normals(out: Any) -> None:
    assert out.ndim == 2 and out.shape[1] == 3
    ok = ~np.isnan(out).any(axis=1)
    assert np.allclose(np.linalg.norm(out[ok], axis=1), 1.0)


def _ridge(out: Any) -> None:
    r, e = out
    assert r.shape == e.shape and np.all(np.isfinite(r)) and np.all(np.isfinite(e))


def _plane(out: Any) -> None:
    assert out is None or np.all(np.isfinite(out.normal))


def _markers(out: Any) -> None:
    assert len(out.ids) == len(out.corners)


def _grey(out: Any) -> None:
    assert out.dtype == np.uint8 and out.ndim == 2


def _poses(out: Any) -> None:
    assert all(np.all(np.isfinite(p.position)) for p in out.poses)


CASES: dict[str, Case] = {
    "valid_depth": Case(
        valid_depth,
        {"depth": DEPTH, "mask": MASK, "max_range": 3.0},
        lambda out: out.dtype == np.bool_,
        related={"depth": ("mask",), "mask": ("depth",)},
    ),
    "depth_to_points": Case(
        depth_to_points,
        {"depth": DEPTH, "intrinsics": K, "mask": MASK, "camera_pose": CAM, "max_range": 3.0},
        finite_array((None, 3)),
        related={"depth": ("mask",), "mask": ("depth",)},
    ),
    "project_points": Case(
        project_points, {"points": CLOUD, "intrinsics": K, "camera_pose": CAM}, _pixels
    ),
    "pixel_rays": Case(
        pixel_rays, {"pixels": [[1.0, 2.0], [8, 6]], "intrinsics": K, "camera_pose": CAM}, _rays
    ),
    "voxel_downsample": Case(
        voxel_downsample,
        {"points": CLOUD, "voxel_size": 0.05, "extras": (CLOUD[:, :2],)},
        _voxels,
        related={"points": ("extras",)},
    ),
    "remove_outliers": Case(
        remove_outliers, {"points": CLOUD, "k": 4, "std_ratio": 2.0, "workers": 1}, _bool_vector
    ),
    "estimate_normals": Case(
        estimate_normals,
        {
            "points": CLOUD,
            "radius": 0.1,
            "viewpoints": [0.0, 0.0, 1.0],
            "max_neighbors": 10,
            "min_neighbors": 3,
            "workers": 1,
        },
        _normals,
        related={"points": ("viewpoints",), "min_neighbors": ("max_neighbors",)},
    ),
    "as_lines3d": Case(as_lines3d, {"lines3d": LINES}, finite_array((None, 2, 3))),
    "perpendiculars": Case(
        perpendiculars, {"points": CLOUD, "lines3d": LINES}, finite_array((None, None, 3))
    ),
    "select_cut_lines": Case(
        select_cut_lines, {"grasp_point": [0.0, 0.02, 0.0], "lines3d": LINES}, None
    ),
    "segment_by_fold_lines": Case(
        segment_by_fold_lines,
        {"points": CLOUD, "grasp_point": [0.0, 0.02, 0.0], "lines3d": LINES, "radius": 0.15},
        _bool_vector,
    ),
    "detect_markers": Case(
        detect_markers,
        {"image": IMAGE, "dictionary": "DICT_4X4_250", "known_ids": [1, 2], "refine_corners": True},
        _markers,
    ),
    "marker_vertices_of": Case(
        marker_vertices_of,
        {"ids": [1, 2, 7], "marker_vertices": {1: 10, 2: 20}},
        None,
        integer=("ids",),
    ),
    "fold_ridge_response": Case(
        fold_ridge_response, {"image": IMAGE, "sigma": 1.5, "edge_weight": 2.0}, _ridge
    ),
    "fit_plane_ransac": Case(
        fit_plane_ransac,
        {"points": CLOUD, "threshold": 0.005, "n_hypotheses": 16, "rng": 0, "refit": True},
        _plane,
    ),
    "print_grey_weights": Case(
        print_grey_weights,
        {"colours": [[230.0, 153.0, 153.0], [153.0, 153.0, 230.0]]},  # RGB in [0, 255]
        finite_array((3,)),
    ),
    "weighted_grey": Case(
        weighted_grey,
        {"rgb": np.zeros((4, 5, 3), np.uint8), "weights": [0.3, 0.6, 0.1]},
        _grey,
    ),
    "count_points_in_boxes": Case(
        count_points_in_boxes,
        {
            "points": SHEET.points,
            "positions": POSE.position[None],
            "rotations": POSE.rotation[None],
            "centres": BOXES_C,
            "half_extents": BOXES_H,
            "chunk_size": 8,
        },
        lambda out: out.dtype == np.int64 and out.min() >= 0,
        related={
            "positions": ("rotations",),
            "rotations": ("positions",),
            "centres": ("half_extents",),
            "half_extents": ("centres",),
        },
    ),
    "grasp_features": Case(
        grasp_features,
        {
            "points": SHEET.points,
            "normals": SHEET.normals,
            "poses": [POSE],
            "margin": 0.01,
            "signed_normals": False,
            "chunk_size": 8,
        },
        finite_array((1, None)),
        related={"points": ("normals",), "normals": ("points",)},
    ),
    "sample_grasp_poses": Case(
        sample_grasp_poses,
        {
            "points": SHEET.points,
            "normals": SHEET.normals,
            "grasp_point": SHEET.grasp_point,
            "rng": 0,
            "max_samples": 8,
            "batch_size": 4,
            "n_roll": 2,
        },
        _poses,
        related={"points": ("normals",), "normals": ("points",)},
    ),
}

# Pairs whose perturbations this test showed to raise the wrong exception (ragged lists reaching
# np.asarray, non-bool flags, non-int ``workers``, overflowing values, ...) and that are not fixed
# yet. They run as strict xfails (derandomized, so the verdict does not depend on the seed): a fix
# turns one into an XPASS, which fails the suite until its entry is removed here.
KNOWN_DEFECTS = {
    ("valid_depth", "depth"),
    ("depth_to_points", "depth"),
    ("voxel_downsample", "extras"),
    ("estimate_normals", "radius"),
    ("segment_by_fold_lines", "lines3d"),
    ("detect_markers", "known_ids"),
    ("count_points_in_boxes", "positions"),
}

# Defects that random runs found but the derandomized search above does not reproduce: run with
# the random search and a non-strict xfail (a strict one would flip with the seed). Not fixed yet.
SEED_DEPENDENT_DEFECTS = {
    ("grasp_features", "points"),
    ("sample_grasp_poses", "normals"),
    ("count_points_in_boxes", "centres"),
    ("count_points_in_boxes", "half_extents"),
    ("sample_grasp_poses", "grasp_point"),
    ("depth_to_points", "camera_pose"),
    ("pixel_rays", "camera_pose"),
    ("fit_plane_ransac", "points"),
    ("project_points", "camera_pose"),
    ("pixel_rays", "pixels"),
    ("remove_outliers", "points"),
    ("estimate_normals", "points"),
    ("perpendiculars", "lines3d"),
    ("select_cut_lines", "grasp_point"),
    ("select_cut_lines", "lines3d"),
    ("segment_by_fold_lines", "grasp_point"),
    ("segment_by_fold_lines", "radius"),
    ("count_points_in_boxes", "points"),
    ("grasp_features", "normals"),
    ("grasp_features", "poses"),
}

_XFAIL = pytest.mark.xfail(strict=True, reason="issue 18: known defect, not fixed yet")

PAIRS = [(c, a) for c, case in CASES.items() for a in case.kwargs if a not in case.skip]
_MAYBE = pytest.mark.xfail(strict=False, reason="issue 18: known, seed-dependent defect")
FIXED_PAIRS = [
    pytest.param(*p, marks=_MAYBE) if p in SEED_DEPENDENT_DEFECTS else p
    for p in PAIRS
    if p not in KNOWN_DEFECTS
]
DEFECT_PAIRS = [pytest.param(*p, marks=_XFAIL) for p in PAIRS if p in KNOWN_DEFECTS]


def test_known_defects_name_existing_pairs():
    assert KNOWN_DEFECTS | SEED_DEPENDENT_DEFECTS <= set(PAIRS)
    assert not KNOWN_DEFECTS & SEED_DEPENDENT_DEFECTS


@pytest.mark.parametrize("name", list(CASES))
def test_baseline_call_returns_a_documented_result(name):
    case = CASES[name]
    out = case.fn(**case.kwargs)
    if case.check is not None:
        case.check(out)


@pytest.mark.parametrize(("name", "arg"), FIXED_PAIRS)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_one_perturbed_argument_returns_or_names_it(name, arg, data):
    run_case(CASES[name], arg, data)


@pytest.mark.parametrize(("name", "arg"), DEFECT_PAIRS)
@settings(
    max_examples=50,
    deadline=None,
    derandomize=True,
    database=None,
    phases=[Phase.explicit, Phase.generate],  # no shrinking: the verdict is all an xfail needs
    suppress_health_check=[HealthCheck.too_slow],
)
@given(data=st.data())
def test_known_defect_still_fails(name, arg, data):
    run_case(CASES[name], arg, data)
