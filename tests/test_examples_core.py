import importlib.util
import re
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name):
    spec = importlib.util.spec_from_file_location(name.replace(".py", ""), EXAMPLES / name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_example_01_estimate_grasped_vertex(tmp_path, capsys):
    from matplotlib.image import imread

    example = _load("01_estimate_grasped_vertex.py")
    result = example.main(["--out", str(tmp_path), "--seed", "0", "--markers", "8"])
    out = capsys.readouterr().out
    match = re.search(r"geodesic error: ([0-9.]+) m \(([0-9.]+) edge lengths\)", out)
    assert match, out
    error = float(match.group(1))
    assert error == round(result["error_m"], 4)
    assert error <= result["edge_length"]  # within one edge of the true vertex
    assert f"true held vertex: {result['held_vertex']}" in out
    png = tmp_path / "estimate.png"
    assert png.exists() and str(png) == result["figure"]
    image = imread(png)
    assert image.ndim == 3 and image.shape[0] > 400 and image.shape[1] > 400
    assert np.std(image[..., :3]) > 0.05  # not a blank canvas
