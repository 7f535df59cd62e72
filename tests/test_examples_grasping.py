import importlib.util
import json
from pathlib import Path

import numpy as np

from clothfold.grasping import FEATURE_NAMES, load_training_csv

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "03_grasp_poses.py"


def _load():
    spec = importlib.util.spec_from_file_location("example_03", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_example_03_grasp_poses(tmp_path):
    summary = _load().main(["--out", str(tmp_path), "--seed", "1", "--n-train", "4"])
    for name in ("grasp_poses.png", "summary.json", "training.csv"):
        assert (tmp_path / name).stat().st_size > 500, name
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["ranking"] == summary["ranking"]
    data = load_training_csv(tmp_path / "training.csv")
    assert data.X.shape == (summary["n_train"], len(FEATURE_NAMES)) and data.X.shape[0] > 20
    assert int(data.y.sum()) == summary["n_positive"]
    assert set(data.extra) == {"cloud", "seed", "version"}
    best = summary["best_poses"]
    assert 1 <= len(best) <= 3
    scores = [p["score"] for p in best]
    assert scores == sorted(scores, reverse=True) and np.all(np.isfinite(scores))
    for p in best:
        assert p["counts"]["left_finger"] == p["counts"]["right_finger"] == 0
        assert p["counts"]["palm"] == 0 and p["counts"]["space"] >= 10
        assert (
            np.linalg.norm(p["approach"]) == np.float64(1.0)
            or abs(np.linalg.norm(p["approach"]) - 1) < 1e-3
        )
    if "cross_validation" in summary:
        assert (tmp_path / "roc.png").stat().st_size > 500
        assert 0.0 <= summary["cross_validation"]["auc"] <= 1.0
