"""The simulator's calibration of the Sec. V estimate against the simulator's own truth.

``tests/data/loop_scans.json.gz``: the 128 scan observations of the folding loop on seeds 0-19
(every ``estimate`` step of ``clothfold fold --episodes 20 --seed 0 --save-states``, replayed from
the saved states by ``benchmarks/bench_estimation_states.py --export``), each with the vertices
the gripper truly held and the vertex it aimed at. Rebuild it when the scene changes.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from clothfold.estimation import MarkerEstimator
from clothfold.garment import load_tshirt_mesh
from clothfold.geodesic import mesh_geodesics
from clothfold.perception.scan import Observation
from clothfold.sim import SimConfig
from clothfold.sim.calibration import marker_estimator
from clothfold.sim.scene import build_scene

FIXTURE = Path(__file__).parents[1] / "data" / "loop_scans.json.gz"


@pytest.fixture(scope="module")
def loop_scans():
    with gzip.open(FIXTURE, "rt") as fh:
        return json.load(fh)


@pytest.fixture(scope="module")
def mesh_and_table():
    mesh = load_tshirt_mesh()
    return mesh, mesh_geodesics(mesh)


def _hit_rate(estimator: MarkerEstimator, scans, D, *, prior: bool = True) -> float:
    hits = []
    for r in scans["observations"]:
        obs = Observation(
            marker_ids=np.asarray(r["marker_ids"], dtype=np.int64),
            marker_positions=np.asarray(r["marker_positions_mm"], dtype=float).reshape(-1, 3)
            / 1000.0,
            gripper_pose=np.eye(4),
        )
        est = estimator(obs, target_vertex=r["aimed"] if prior else None)
        hits.append(est is not None and D[est.vertex, r["true_held"]].min() <= 0.05)
    return float(np.mean(hits))


def test_fixture_is_of_the_default_scene(loop_scans):
    assert loop_scans["scene_fingerprint"] == build_scene(SimConfig()).fingerprint, (
        "the default scene changed: rebuild tests/data/loop_scans.json.gz "
        "(benchmarks/bench_estimation_states.py --export)"
    )
    assert loop_scans["n"] == len(loop_scans["observations"]) >= 100


def test_simulator_calibration_finds_the_held_vertex_on_the_loops_scans(loop_scans, mesh_and_table):
    mesh, D = mesh_and_table
    sim = marker_estimator(mesh, D)
    rate = _hit_rate(sim, loop_scans, D)
    assert rate >= 0.95  # 0.977 when the fixture was made
    # the estimate beats the vertex the grasp aimed at (the prior's centre), which held the
    # shirt within 5 cm on about 3 of 4 regrasps
    aimed = [r for r in loop_scans["observations"] if r["aimed"] is not None]
    aimed_rate = np.mean([D[r["aimed"], r["true_held"]].min() <= 0.05 for r in aimed])
    assert aimed_rate < 0.85 and rate > aimed_rate + 0.1
    # without the prior the markers alone still find it
    assert _hit_rate(sim, loop_scans, D, prior=False) >= 0.9


def test_the_previous_calibration_misses_on_the_softer_cloth(loop_scans, mesh_and_table):
    # the stiff cloth's numbers (15 % shortening, a 3 cm inextensibility tolerance) against the
    # cloth that hangs straight and stretches: a third of the estimates more than 5 cm off
    mesh, D = mesh_and_table
    sim = marker_estimator(mesh, D)
    before = MarkerEstimator(
        mesh, D, sigma0=sim.sigma0, sigma_slope=sim.sigma_slope, shrink=0.15, stretch_tolerance=0.03
    )
    assert _hit_rate(before, loop_scans, D) <= 0.75  # 0.63
