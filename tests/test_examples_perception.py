from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "02_fold_lines.py"


def test_example_02_fold_lines_writes_figures(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg", OMP_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, str(EXAMPLE), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=True,
    )
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["fold_lines_2d"] == 4 and summary["fold_lines_3d"] == 4
    assert summary["markers"] == [3, 4, 5, 6, 7]
    assert 0 < summary["part_points"] < summary["cloud_points"] / 3  # one panel of five
    assert np.allclose(sorted(summary["flat_fold_lines"]), [30.0, 110.0], atol=3.0)
    import matplotlib.image as mpimg

    for name in ("fold_lines.png", "segmentation.png", "fold_lines_flat.png"):
        img = mpimg.imread(tmp_path / name)
        assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
        assert img[..., :3].std() > 0.05  # not blank
