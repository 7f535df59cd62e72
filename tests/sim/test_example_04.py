"""Smoke test of examples/04_sim_scan.py (coarse mesh, small images, one view)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import cv2
import numpy as np
import pytest

pytestmark = [pytest.mark.sim, pytest.mark.slow]

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "04_sim_scan.py"


def test_example_saves_the_views(tmp_path):
    spec = importlib.util.spec_from_file_location("example_04", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "out"
    summary = mod.main(
        [
            "--out",
            str(out),
            "--views",
            "1",
            "--edge-length",
            "0.08",
            "--width",
            "240",
            "--seed",
            "3",
        ]
    )
    assert summary["arm"] in ("left", "right") and summary["fault"] == ""
    assert len(summary["held_vertices"]) >= 3
    cams = [v["camera"] for v in summary["views"]]
    assert cams.count("head") == 2 and len(cams) == 3  # plain + shadowed head, one forearm
    for kind in ("rgb", "depth", "mask"):
        files = sorted(out.glob(f"*_{kind}.png"))
        assert len(files) == 3
        img = cv2.imread(str(files[0]))
        assert img.shape == (180, 240, 3)
    mask = cv2.imread(str(out / "00_head_mask.png"), cv2.IMREAD_GRAYSCALE)
    assert np.count_nonzero(mask) > 100
