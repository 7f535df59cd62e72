"""Property-based tests of the core API (issue 18): geodesics, estimation, policy, experiment
helpers (``clothfold.transforms`` trusts its inputs by design: the functions that call it
validate, ``docs/conventions.md``).

Every case calls a public function with one argument of a valid baseline call replaced by an
arbitrary value (wrong type, dtype, rank or size, NaN / inf, huge, negative); the call must
return a documented result or raise InvalidInputError naming the argument
(``property_helpers.check_call``).
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import clothfold
from clothfold import estimation, experiments, geodesic, policy
from clothfold import transforms as tf
from clothfold.garment import TshirtMesh
from clothfold.perception import Observation
from property_helpers import Case, check_call, finite_array, garbage, run_case, scalars


def _grid_mesh(n: int = 4, h: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    V = np.c_[ii.ravel() * h, jj.ravel() * h, np.zeros(n * n)]
    F = []
    for i in range(n - 1):
        for j in range(n - 1):
            a, b, c, d = i * n + j, i * n + j + 1, (i + 1) * n + j, (i + 1) * n + j + 1
            F += [[a, c, b], [b, c, d]]
    return V, np.array(F)


GRID_V, GRID_F = _grid_mesh()
GRID = SimpleNamespace(vertices=GRID_V, faces=GRID_F)
GRID_D = geodesic.GeodesicSolver(GRID_V, GRID_F).distances(np.arange(len(GRID_V)))
SHIRT = clothfold.build_tshirt_mesh(edge_length=0.08)
SHIRT_D = clothfold.mesh_geodesics(SHIRT)

T = tf.make_pose(tf.rot_z(0.3), [0.1, -0.2, 0.5])
K = np.array([[300.0, 0.0, 80.0], [0.0, 300.0, 60.0], [0.0, 0.0, 1.0]])
PTS = np.array([[0.0, 0.0, -1.0], [0.1, 0.2, -2.0], [0.3, -0.1, 1.0]])


def _is_pose_batch(out: Any) -> None:
    assert isinstance(out, np.ndarray) and out.shape[-2:] == (4, 4)
    assert np.all(np.isfinite(out))


def _projection(out: Any) -> None:
    pixels, depth = out
    assert pixels.shape == (len(depth), 2) and depth.ndim == 1
    assert np.all(np.isfinite(depth))
    front = depth > 1e-12
    assert np.all(np.isfinite(pixels[front]))


def _vertex_estimate(out: Any) -> None:
    assert isinstance(out, estimation.VertexEstimate)
    assert 0 <= out.vertex < out.cost.shape[0]
    assert not np.isnan(out.cost).any()


def _ranking(out: Any) -> None:
    assert isinstance(out, policy.GraspPointRanking)
    assert out.vertices.shape == out.distances.shape
    assert np.all(np.isfinite(out.distances))


def _interval(out: Any) -> None:
    lo, hi = out
    assert isinstance(lo, float) and isinstance(hi, float)
    assert 0.0 <= lo <= hi <= 1.0


def _quality(out: Any) -> None:
    assert set(out) == {"iou", "coverage", "area", "on_table", "off_table"}
    assert all(np.isfinite(v) and v >= 0 for v in out.values())


def _summary(out: Any) -> None:
    assert isinstance(out, dict) and out["episodes"] >= 0


def _check_mesh(out: Any) -> None:
    V, F = out
    assert V.dtype == np.float64 and F.dtype == np.int64 and V.shape[1] == 3 == F.shape[1]


def _table(out: Any) -> None:
    assert out.ndim == 2 and out.shape[0] == out.shape[1] and np.all(np.isfinite(out))
    assert out.min() >= 0


RECORD = {
    "seed": 0,
    "success": True,
    "grasps": 3,
    "failed_grasps": 1,
    "steps": [{"kind": "scan", "robot_time": 2.0}],
    "robot_time": 10.0,
    "wall_time": 5.0,
    "reason": "",
    "estimates": [{"vertex": 1, "true_vertices": [1, 2]}],
}

MARKER_V = np.array([0, 5, 10, 15])
HANG = estimation.simulate_hanging_markers(GRID_D, 6, MARKER_V, rng=0)
SHIRT_OBS = Observation(
    marker_ids=np.array(SHIRT.marker_ids[:6]),
    gripper_pose=np.eye(4),
    marker_positions=np.array(
        estimation.simulate_hanging_markers(
            SHIRT_D,
            10,
            SHIRT.marker_vertex_array(SHIRT.marker_ids[:6]),
            rng=1,
            gripper_position=(0, 0, 0),
        ).marker_positions
    ),
)
ESTIMATOR = estimation.MarkerEstimator(SHIRT, SHIRT_D)
EST = estimation.estimate_grasped_vertex(
    HANG.marker_positions, MARKER_V, HANG.gripper_position, GRID_D[MARKER_V]
)

CASES: dict[str, Case] = {
    # geodesics
    "check_mesh": Case(
        geodesic.check_mesh,
        {"vertices": GRID_V, "faces": GRID_F, "consistent_winding": True},
        _check_mesh,
        related={"vertices": ("faces",), "faces": ("vertices",)},
        integer=("faces",),
    ),
    "GeodesicSolver": Case(
        geodesic.GeodesicSolver,
        {"vertices": GRID_V, "faces": GRID_F, "method": "heat", "t_coef": 0.5, "refine": 0},
        related={"vertices": ("faces",), "faces": ("vertices",)},
        integer=("faces",),
    ),
    "geodesic_distances": Case(
        geodesic.geodesic_distances,
        {
            "vertices": GRID_V,
            "faces": GRID_F,
            "sources": [0, 3],
            "method": "fmm",
            "t_coef": 0.5,
            "refine": 0,
        },
        finite_array((None, 16)),
        related={"vertices": ("faces",), "faces": ("vertices",)},
        integer=("faces", "sources"),
    ),
    "GeodesicSolver.distances": Case(
        geodesic.GeodesicSolver(GRID_V, GRID_F, refine=0).distances,
        {"sources": [1, 2]},
        finite_array((None, 16)),
        integer=("sources",),
    ),
    "mesh_geodesics": Case(
        geodesic.mesh_geodesics,
        {"mesh": GRID, "method": "heat", "t_coef": 0.5, "refine": 0, "symmetric": True},
        _table,
    ),
    "geodesic_table": Case(
        geodesic.geodesic_table,
        {"geodesics_or_mesh": GRID_D, "name": "geodesics_or_mesh"},
        _table,
        skip=("name",),
    ),
    # estimation
    "estimate_grasped_vertex": Case(
        estimation.estimate_grasped_vertex,
        {
            "marker_positions": HANG.marker_positions,
            "marker_vertices": MARKER_V,
            "gripper_position": HANG.gripper_position,
            "geodesics": GRID_D[MARKER_V],
            "sigma0": 0.005,
            "sigma_slope": 0.05,
            "shrink": 0.05,
            "log_sigma_term": False,
            "prior_cost": np.zeros(16),
        },
        _vertex_estimate,
        related={
            "marker_positions": ("marker_vertices", "geodesics"),
            "marker_vertices": ("marker_positions", "geodesics"),
            "geodesics": ("marker_vertices", "marker_positions", "prior_cost"),
        },
        integer=("marker_vertices",),
    ),
    "VertexEstimate.best": Case(EST.best, {"k": 3}, finite_array((None,))),
    "grasp_target_prior": Case(
        estimation.grasp_target_prior,
        {"geodesics_to_target": GRID_D[3], "sigma": 0.05, "miss_rate": 0.2},
        finite_array((None,)),
    ),
    "verify_shoulder_grasp": Case(
        estimation.verify_shoulder_grasp,
        {
            "estimate_a": EST,
            "estimate_b": 12,
            "shoulder_vertices": [3, 12],
            "geodesics_or_mesh": GRID_D,
            "tolerance": 0.1,
        },
        lambda out: isinstance(out, estimation.ShoulderGraspCheck),
        related={"geodesics_or_mesh": ("estimate_a", "estimate_b", "shoulder_vertices")},
        integer=("shoulder_vertices",),
    ),
    "simulate_hanging_markers": Case(
        estimation.simulate_hanging_markers,
        {
            "geodesics_or_mesh": GRID_D,
            "held_vertex": 6,
            "marker_vertices": MARKER_V,
            "gripper_position": (0.0, 0.0, 1.0),
            "rng": 3,
            "slack": (0.0, 0.1),
            "noise": 0.01,
            "cone": 0.2,
        },
        lambda out: np.all(np.isfinite(out.marker_positions)),
        related={"geodesics_or_mesh": ("held_vertex", "marker_vertices")},
        integer=("marker_vertices",),
    ),
    "MarkerEstimator": Case(
        estimation.MarkerEstimator,
        {
            "mesh": SHIRT,
            "geodesics": SHIRT_D,
            "min_markers": 4,
            "sigma0": 0.005,
            "sigma_slope": 0.05,
            "shrink": 0.05,
            "max_residual": 3.0,
            "max_rejected": 0.25,
            "stretch_tolerance": 0.03,
            "target_sigma": 0.05,
        },
        related={"mesh": ("geodesics",)},
    ),
    "MarkerEstimator.__call__": Case(
        ESTIMATOR,
        {"obs": SHIRT_OBS, "target_vertex": 10},
        lambda out: out is None or _vertex_estimate(out),
    ),
    "MarkerEstimator.consistent_markers": Case(
        ESTIMATOR.consistent_markers,
        {
            "positions": SHIRT_OBS.marker_positions,
            "vertices": SHIRT.marker_vertex_array(SHIRT_OBS.marker_ids),
        },
        lambda out: out.dtype == np.bool_,
        related={"positions": ("vertices",), "vertices": ("positions",)},
        integer=("vertices",),
    ),
    # policy
    "rank_grasp_points": Case(
        policy.rank_grasp_points,
        {
            "candidate_vertices": [1, 5, 9],
            "shoulder_vertices": [3, 12],
            "geodesics": GRID_D,
            "held_vertex": 3,
            "near_tolerance": 0.1,
            "min_separation": 0.0,
        },
        _ranking,
        related={"geodesics": ("candidate_vertices", "shoulder_vertices", "held_vertex")},
        integer=("candidate_vertices", "shoulder_vertices"),
    ),
    "GreedyPolicy": Case(policy.GreedyPolicy, {"near_tolerance": 0.1, "min_separation": 0.0}),
    "GreedyPolicy.rank": Case(
        policy.GreedyPolicy().rank,
        {"candidates": [1, 5, 9], "held_vertex": None, "shoulders": [3, 12], "geodesics": GRID_D},
        _ranking,
        related={
            "geodesics": ("candidate", "shoulder", "held_vertex"),
            "candidates": ("candidate",),
            "shoulders": ("shoulder",),
        },
        integer=("candidates", "shoulders"),
    ),
    # experiments
    "wilson_interval": Case(
        experiments.wilson_interval,
        {"successes": 3, "n": 5, "confidence": 0.9},
        _interval,
        related={"successes": ("n",), "n": ("successes",)},
    ),
    "fold_quality": Case(
        experiments.fold_quality,
        {
            "vertices": GRID_V + np.array([0, 0, 0.7]),
            "faces": GRID_F,
            "table_height": 0.7,
            "outline_size": (0.2, 0.3),
            "max_height": 0.06,
            "resolution": 0.01,
        },
        _quality,
        related={"vertices": ("faces",), "faces": ("vertices",)},
        integer=("faces",),
    ),
    "held_at_shoulders": Case(
        experiments.held_at_shoulders,
        {
            "held": {"left": [3], "right": [12, 13]},
            "geodesics": GRID_D,
            "shoulders": [3, 12],
            "tolerance": 0.05,
        },
        lambda out: isinstance(out, bool),
        related={"geodesics": ("shoulders", "held")},
        integer=("shoulders",),
    ),
    "summarise_episodes": Case(
        experiments.summarise_episodes,
        {"records": [RECORD], "geodesics": GRID_D, "hit_tolerance": 0.05, "shoulders": [3, 12]},
        _summary,
        related={"geodesics": ("records", "shoulders"), "shoulders": ("geodesics",)},
        integer=("shoulders",),
    ),
}

PAIRS = [(c, a) for c, case in CASES.items() for a in case.kwargs if a not in case.skip]


@pytest.mark.parametrize("name", list(CASES))
def test_baseline_call_returns_a_documented_result(name):
    case = CASES[name]
    out = case.fn(**case.kwargs)
    if case.check is not None:
        case.check(out)


@pytest.mark.parametrize(("name", "arg"), PAIRS)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_one_perturbed_argument_returns_or_names_it(name, arg, data):
    run_case(CASES[name], arg, data)


def _small_mesh_edge(value):
    """``value``, except that valid edge lengths become 0.08 m (finer meshes take seconds)."""
    try:
        ok = 0.0 < float(value) < 1.0
    except (TypeError, ValueError, OverflowError):
        ok = False
    return 0.08 if ok and not isinstance(value, bool | str) else value


@settings(max_examples=30, deadline=None)
@given(edge_length=scalars().map(_small_mesh_edge))
def test_build_tshirt_mesh_edge_length(edge_length):
    check_call(
        clothfold.build_tshirt_mesh,
        kwargs={"edge_length": edge_length},
        names=("edge_length",),
        check=lambda out: isinstance(out, TshirtMesh),
    )


@settings(max_examples=30, deadline=None)
@given(size=st.one_of(st.sampled_from(["M", "S", "XL", "m", ""]), garbage()))
def test_build_tshirt_mesh_size(size):
    check_call(
        clothfold.build_tshirt_mesh,
        kwargs={"size": size, "edge_length": 0.08},
        names=("size",),
        check=lambda out: isinstance(out, TshirtMesh),
    )
