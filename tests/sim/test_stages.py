"""One stage from saved states: verification and the fold, beside the truth."""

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
        run_stage("regrasp", [state], sim_config=sim_config)
    with pytest.raises(InvalidInputError, match="states: expected at least one"):
        run_stage("verify", [], sim_config=sim_config)
    with pytest.raises(InvalidInputError, match="robot: expected a SimRobot"):
        run_stage("fold", [state], robot="sim")
    # the command builds the default scene: a state of the tests' scene is refused, not run
    path = state.save(tmp_path / "s.npz")
    assert main(["stage", "verify", str(path), "--edge-length", "0.06"]) == 2
    assert "state: expected a state of this robot's scene" in capsys.readouterr().err
