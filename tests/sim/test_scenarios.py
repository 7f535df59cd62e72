"""Scripted scenarios and the shipped state library, against the simulator's truth."""

from __future__ import annotations

import json

import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.experiments import held_at_shoulders
from clothfold.geodesic import mesh_geodesics
from clothfold.sim import SimConfig, SimRobot, SimState
from clothfold.sim.scenarios import (
    LIBRARY_KINDS,
    grasp_vertex,
    hang_from_vertex,
    library_index,
    library_states,
    truth_grasp_pose,
)
from clothfold.sim.scene import build_scene

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def shoulders_held(sim_config, coarse_mesh):
    """The coarse shirt hung from its left shoulder, then the right shoulder grasped."""
    robot = SimRobot(sim_config)
    left, right = coarse_mesh.shoulder_vertices
    hung = hang_from_vertex(robot, left, "left")
    after_hang = robot.truth(markers=False)
    time_after_hang = robot.time
    robot.step(1.0)
    outcome = grasp_vertex(robot, "right", right)
    return robot, hung, after_hang, time_after_hang, outcome


def test_hang_from_vertex_holds_that_vertex(shoulders_held, coarse_mesh):
    robot, hung, truth, t, _ = shoulders_held
    left = coarse_mesh.shoulder_vertices[0]
    assert hung and robot.fault == ""
    assert left in truth["held_vertices"]["left"] and not truth["held_vertices"]["right"]
    assert t == 0.0  # robot time starts again, as after a reset
    # hanging: the held vertex is the top of the shirt, just below the gripper pointing up
    X = truth["cloth_vertices"]
    assert X[left, 2] > np.percentile(X[:, 2], 97)


def test_grasp_vertex_gets_both_shoulders(shoulders_held, coarse_mesh):
    robot, _, _, _, outcome = shoulders_held
    assert outcome is not None and outcome.success
    held = robot.truth(markers=False)["held_vertices"]
    D = mesh_geodesics(coarse_mesh)
    # A pinch holds one triangle per layer where the pads' middle is when they close; the
    # approach pushes the cloth, so it is the shoulder's triangle or one next to it: within one
    # edge of the coarse mesh (6 cm), never further.
    right = coarse_mesh.shoulder_vertices[1]
    ring = coarse_mesh.faces[np.any(coarse_mesh.faces == right, axis=1)]
    edge = max(D[right, v] for v in np.unique(ring))
    assert 3 <= len(held["right"]) <= 6
    assert min(D[right, v] for v in held["right"]) <= edge
    assert held_at_shoulders(held, D, coarse_mesh.shoulder_vertices, edge)


def test_scenario_inputs_are_checked(shoulders_held):
    robot = shoulders_held[0]
    n = robot.scene.mesh.vertices.shape[0]
    with pytest.raises(InvalidInputError, match=r"vertex: expected a vertex index in \[0"):
        hang_from_vertex(robot, n, "left")
    with pytest.raises(InvalidInputError, match="vertex: expected"):
        truth_grasp_pose(robot, "left", -1)
    with pytest.raises(InvalidInputError, match="arm"):
        truth_grasp_pose(robot, "middle", 0)
    with pytest.raises(InvalidInputError, match="settle_time"):
        hang_from_vertex(robot, 0, "left", settle_time=-1.0)


# -- the shipped library (data/states): made for the default scene ---------------------------


@pytest.fixture(scope="module")
def library():
    return library_index()


def test_library_is_for_the_default_scene_and_covers_every_kind(library):
    assert library["fingerprint"] == build_scene(SimConfig()).fingerprint, (
        "the default scene changed: rebuild the library (benchmarks/build_state_library.py)"
    )
    kinds = [e["kind"] for e in library["states"]]
    assert set(kinds) == set(LIBRARY_KINDS)
    assert kinds.count("near_miss") >= 2 and kinds.count("hanging") >= 4
    assert [p.name for p in library_states("both_held")] == [
        e["file"] for e in library["states"] if e["kind"] == "both_held"
    ]
    with pytest.raises(InvalidInputError, match="kind: expected one of"):
        library_states("folded")


def test_library_labels_are_the_truth_of_its_states(library):
    robot = SimRobot(SimConfig())
    mesh = robot.scene.mesh
    D = mesh_geodesics(mesh)
    s = list(mesh.shoulder_vertices)
    tol = library["tolerance"]
    total = 0
    paths = library_states(directory=library["directory"])
    for entry, path in zip(library["states"], paths, strict=True):
        total += path.stat().st_size
        state = SimState.load(path)
        assert state.name == entry["name"]
        assert json.loads(json.dumps(state.info))["held"] == entry["held"]
        robot.load_state(state)
        held = robot.truth(markers=False)["held_vertices"]
        assert {a: list(map(int, held[a] or [])) for a in held} == entry["held"]
        holding = [a for a in ("left", "right") if robot.holding(a)]
        truly = held_at_shoulders(held, D, s, tol)
        assert truly == entry["truly_at_shoulders"]
        if entry["kind"] == "hanging":
            assert holding == [entry["holder"]]
            continue
        assert len(holding) == 2
        free = "right" if entry["holder"] == "left" else "left"
        d_free = [min(D[x, v] for v in held[free]) for x in s]
        if entry["kind"] == "both_held":
            assert truly
        elif entry["kind"] == "near_miss":  # holder at a shoulder, the other 10-20 cm off the other
            k = int(np.argmin([min(D[x, v] for v in held[entry["holder"]]) for x in s]))
            assert not truly and 0.10 <= d_free[1 - k] <= 0.20
        else:
            assert entry["n_layers"][free] >= 2
    assert total < 3_000_000  # a few MB at most


def test_verification_set_keeps_labelled_distinct_states_and_resumes(sim_config, tmp_path):
    from clothfold.sim.scenarios import VERIFICATION_KINDS, build_verification_set

    robot = SimRobot(sim_config)
    tried: list[str] = []
    want = {"both_held": 1, "near_miss": 0, "two_layers": 0}
    entries = build_verification_set(tmp_path, robot=robot, per_kind=want, progress=tried.append)
    assert [e["kind"] for e in entries] == ["both_held"] and entries[0]["truly_at_shoulders"]
    assert tried and tried[-1] == entries[0]["name"]  # tried in order until one was kept
    index = json.loads((tmp_path / "index.json").read_text())
    assert index["fingerprint"] == robot.scene.fingerprint and set(index["tried"]) == set(tried)
    state = SimState.load(tmp_path / entries[0]["file"])
    robot.load_state(state)
    assert robot.truth(markers=False)["held_vertices"] == entries[0]["held"]
    # resumed: nothing is tried again
    again: list[str] = []
    assert build_verification_set(tmp_path, robot=robot, per_kind=want, progress=again.append) == (
        entries
    )
    assert again == []
    assert set(VERIFICATION_KINDS) <= set(LIBRARY_KINDS)
    with pytest.raises(InvalidInputError, match="per_kind"):
        build_verification_set(tmp_path, robot=robot, per_kind={"hanging": 1})
    with pytest.raises(InvalidInputError, match="near_range"):
        build_verification_set(tmp_path, robot=robot, near_range=(0.2, 0.1))


def test_packaged_verification_set_is_of_the_default_scene_and_labelled_by_its_truth():
    from pathlib import Path

    from clothfold.sim.scenarios import VERIFICATION_KINDS, VERIFICATION_SET

    index = library_index(VERIFICATION_SET)
    assert index["fingerprint"] == build_scene().fingerprint  # rebuild it when the scene changes
    entries = index["states"]
    kinds = [e["kind"] for e in entries]
    assert len(kinds) >= 40 and set(kinds) == set(VERIFICATION_KINDS)
    assert kinds.count("both_held") >= 20 and kinds.count("near_miss") >= 20
    held = [json.dumps(e["held"], sort_keys=True) for e in entries]
    assert len(set(held)) == len(held)  # distinct configurations
    for e in entries:
        assert all(e["held"][a] for a in ("left", "right"))  # both grippers hold
        free = "right" if e["holder"] == "left" else "left"
        if e["kind"] == "both_held":
            assert e["truly_at_shoulders"]
        elif e["kind"] == "two_layers":
            assert e["n_layers"][free] >= 2
        else:  # a near miss: the free gripper 5-20 cm from the shoulder the holder does not hold
            k = int(np.argmin(e["shoulder_distance_m"][e["holder"]]))
            assert 0.05 <= e["shoulder_distance_m"][free][1 - k] <= 0.20
    paths = library_states(directory=VERIFICATION_SET)
    assert len(paths) == len(entries) and all(p.is_file() for p in paths)
    robot = SimRobot()
    d = Path(index["directory"])
    for e in entries[:: max(1, len(entries) // 4)]:  # a few: each file holds what it says
        robot.load_state(SimState.load(d / e["file"]))
        assert robot.truth(markers=False)["held_vertices"] == e["held"]
