import json

import numpy as np

from clothfold.cli import main
from clothfold.garment import read_tshirt_mesh
from clothfold.grasping import FEATURE_NAMES, save_training_csv, synthetic_feature_table


def test_build_mesh_writes_a_readable_mesh(tmp_path, capsys):
    assert main(["build-mesh", "--out", str(tmp_path / "m"), "--edge-length", "0.07"]) == 0
    info = json.loads(capsys.readouterr().out)
    mesh = read_tshirt_mesh(tmp_path / "m")
    assert mesh.n_vertices == info["n_vertices"] and mesh.edge_length == 0.07


def test_train_scorer_reports_the_paper_protocol(tmp_path, capsys):
    X, y = synthetic_feature_table(200, rng=0)
    csv = tmp_path / "grasps.csv"
    save_training_csv(csv, X, y)
    assert main(["train-scorer", "--csv", str(csv), "--out", str(tmp_path / "s")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_samples"] == 200 and out["n_splits"] == 10
    assert 0.0 <= out["f_measure"] <= 1.0 and out["auc"] > 0.8
    assert (tmp_path / "s" / "roc.png").stat().st_size > 1000
    assert json.loads((tmp_path / "s" / "scorer_report.json").read_text())["auc"] == out["auc"]
    assert len(FEATURE_NAMES) == np.asarray(X).shape[1]
