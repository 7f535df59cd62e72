"""One stage from saved states: verification, the fold, the scan and a regrasp, beside the truth."""

from __future__ import annotations

import pytest

from clothfold.cli import main
from clothfold.errors import InvalidInputError
from clothfold.experiments import fold_quality, held_at_shoulders
from clothfold.geodesic import mesh_geodesics
from clothfold.sim.episode import ideal_fold_outline
from clothfold.sim.stages import run_stage

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def both_held(episode):
    if "state" not in episode.records.get("edge", {}):
        pytest.fail("edge grasp failed: no two-gripper state")
    return episode.records["edge"]["state"], episode.records


def test_verify_stage_repeats_the_episodes_verification(both_held, sim_config, coarse_mesh):
    state, rec = both_held
    (row,) = run_stage("verify", [state], sim_config=sim_config)
    held = rec["edge"]["truth"]["held_vertices"]
    assert row["state"] == "both held" and row["stage"] == "verify" and row["file"] is None
    assert row["true_held"] == held
    D = mesh_geodesics(coarse_mesh)
    assert row["truly_at_shoulders"] == held_at_shoulders(held, D, coarse_mesh.shoulder_vertices)
    # the same state, the same presentation: as many views as the episode's own verification
    assert row["n_views"] == len(rec["verify"]["views"])
    assert isinstance(row["ok"], bool) and row["keep"] in ("left", "right")
    assert row["ok"] == (
        None not in row["at_shoulder"].values()
        and row["at_shoulder"]["left"] != row["at_shoulder"]["right"]
    )


def test_fold_stage_scores_the_result(episode, coarse_mesh, sim_config):
    rec = episode.records
    if "fold_stage" not in rec:
        pytest.fail("edge grasp failed: no fold")
    row = rec["fold_stage"]  # the scripted episode folds through run_stage (conftest)
    assert row["state"] == "before fold" and row["stage"] == "fold"
    assert row["ran"] and row["fault"] == ""
    assert 0.0 <= row["iou"] <= 1.0 and 0.0 < row["on_table"] <= 1.0
    want = fold_quality(
        rec["fold"]["truth"]["cloth_vertices"],
        coarse_mesh.faces,
        table_height=sim_config.table_top,
        outline_size=ideal_fold_outline(coarse_mesh.size),
    )
    assert {k: row[k] for k in want} == want


def test_stage_inputs_are_checked(both_held, sim_config, tmp_path, capsys):
    state, _ = both_held
    with pytest.raises(InvalidInputError, match="stage: expected one of"):
        run_stage("grasp", [state], sim_config=sim_config)
    with pytest.raises(InvalidInputError, match="needs one gripper holding the shirt"):
        run_stage("regrasp", [state], sim_config=sim_config)
    with pytest.raises(InvalidInputError, match="states: expected at least one"):
        run_stage("verify", [], sim_config=sim_config)
    with pytest.raises(InvalidInputError, match="robot: expected a SimRobot"):
        run_stage("fold", [state], robot="sim")
    with pytest.raises(InvalidInputError, match="config: expected a ProcedureConfig"):
        run_stage("verify", [state], sim_config=sim_config, config={"n_views": 2})
    # the command builds the default scene: a state of the tests' (coarser) shirt is refused,
    # not run; with the same shirt it runs, though the cameras differ (the fingerprint covers
    # the physics)
    path = state.save(tmp_path / "s.npz")
    assert main(["stage", "verify", str(path)]) == 2
    assert "state: expected a state of this robot's scene" in capsys.readouterr().err
    assert sim_config.image_width != 640
    assert main(["stage", "verify", str(path), "--edge-length", "0.06"]) == 0


def test_scan_and_regrasp_stages_score_the_estimate_and_the_grasp(hanging, sim_config, coarse_mesh):
    D = mesh_geodesics(coarse_mesh)
    (scan,) = run_stage("scan", [hanging.state], sim_config=sim_config)
    (regrasp,) = run_stage("regrasp", [hanging.state], sim_config=sim_config)
    held = hanging.records["pickup"]["held"][hanging.arm]
    for row in (scan, regrasp):
        assert row["arm"] == hanging.arm and row["true_held"][hanging.arm] == held
        assert row["robot_time"] > 0 and row["n_markers"] >= 0
        if row["vertex"] is None:
            assert row["error_m"] is None and not row["hit"]
        else:
            assert row["error_m"] == pytest.approx(min(D[row["vertex"], v] for v in held))
            assert row["hit"] == (row["error_m"] <= 0.05)
    # the same state, the same scan and estimate (the simulator and the stage are deterministic)
    assert (regrasp["n_markers"], regrasp["vertex"]) == (scan["n_markers"], scan["vertex"])
    assert regrasp["robot_time"] > scan["robot_time"]
    # with a target, its point was located by one of the procedure's ways (reobserve is on)
    assert (regrasp["target"] is None) or regrasp["located"] in ("seen", "cloud")
    if regrasp["success"]:
        assert regrasp["grasped"] and regrasp["target"] is not None
        want = min(D[regrasp["target"], v] for v in regrasp["grasped"])
        assert regrasp["target_error_m"] == pytest.approx(want)
    else:
        assert regrasp["grasped"] == [] and regrasp["both_at_shoulders"] is False
