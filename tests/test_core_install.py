"""Every CLI command works on the core install: the viz extra's features degrade with a message."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import clothfold
from clothfold.cli import main
from clothfold.grasping import save_training_csv, synthetic_feature_table

COMMANDS = ("fold", "collect-grasps", "stage", "train-scorer", "build-mesh", "doctor")
OPTIONAL = (
    "matplotlib",
    "imageio",
    "imageio_ffmpeg",
    "pygeodesic",
    "hypothesis",
    "pytest",
    "gymnasium",
)
"""Top-level modules of the optional extras (viz, test, gym), none of which the core install has."""

_BLOCK = f"""
import importlib.abc, sys
class _NotInstalled(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {OPTIONAL!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None
sys.meta_path.insert(0, _NotInstalled())
for m in [m for m in sys.modules if m.split(".")[0] in {OPTIONAL!r}]:
    del sys.modules[m]
"""
"""Makes the optional extras unimportable in a child interpreter, as on a core install."""


def _without_extras(code, tmp_path):
    env = {
        **os.environ,
        "PYTHONPATH": str(Path(clothfold.__file__).parents[1]),
        "OMP_NUM_THREADS": "1",
    }
    return subprocess.run(
        [sys.executable, "-c", _BLOCK + code],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=600,
        check=False,
    )


def _grasp_csv(tmp_path, n=120):
    X, y = synthetic_feature_table(n, rng=0)
    path = tmp_path / "grasps.csv"
    save_training_csv(path, X, y)
    return path


def test_every_command_help_works_without_the_extras(tmp_path):
    code = f"""
from clothfold.cli import main
codes = {{}}
for command in (None, *{COMMANDS!r}):
    try:
        main(["--help"] if command is None else [command, "--help"])
    except SystemExit as exc:
        codes[str(command)] = exc.code
print("codes", codes)
print("loaded", sorted({{m.split(".")[0] for m in sys.modules}} & set({OPTIONAL!r})))
"""
    proc = _without_extras(code, tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = dict(
        line.split(" ", 1)
        for line in proc.stdout.splitlines()
        if line.startswith(("codes ", "loaded "))
    )
    assert lines["codes"] == str({c: 0 for c in ("None", *COMMANDS)})
    assert lines["loaded"] == "[]"


def test_the_gym_environment_without_gymnasium_names_the_extra(tmp_path):
    code = """
import clothfold, clothfold.sim
try:
    import clothfold.sim.gym_env
except ImportError as exc:
    print("error", exc)
"""
    proc = _without_extras(code, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (
        "error clothfold.sim.gym_env needs gymnasium: pip install 'clothfold[gym]'" in proc.stdout
    )


def test_train_scorer_without_matplotlib_writes_the_report_and_says_so(tmp_path):
    csv = _grasp_csv(tmp_path)
    out = tmp_path / "s"
    code = f"""
from clothfold.cli import main
sys.exit(main(["train-scorer", "--csv", {str(csv)!r}, "--out", {str(out)!r}, "--folds", "3"]))
"""
    proc = _without_extras(code, tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["n_samples"] == 120
    assert json.loads((out / "scorer_report.json").read_text())["auc"] == summary["auc"]
    assert not (out / "roc.png").exists()
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "figure skipped" in err[0] and "clothfold[viz]" in err[0]


def test_train_scorer_skips_the_figure_when_matplotlib_cannot_be_imported(
    tmp_path, capsys, monkeypatch
):
    csv = _grasp_csv(tmp_path)
    for name in ("matplotlib", "matplotlib.figure"):
        monkeypatch.setitem(sys.modules, name, None)  # import matplotlib -> ImportError
    argv = ["train-scorer", "--csv", str(csv), "--out", str(tmp_path / "s"), "--folds", "3"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["n_samples"] == 120
    assert (tmp_path / "s" / "scorer_report.json").is_file()
    assert not (tmp_path / "s" / "roc.png").exists()
    assert captured.err.startswith(
        "clothfold train-scorer: figure skipped, roc.png needs matplotlib"
    )
    assert captured.err.count("\n") == 1


def test_train_scorer_draws_the_figure_when_matplotlib_is_there(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    csv = _grasp_csv(tmp_path)
    argv = ["train-scorer", "--csv", str(csv), "--out", str(tmp_path / "s"), "--folds", "3"]
    assert main(argv) == 0
    assert "figure skipped" not in capsys.readouterr().err
    assert (tmp_path / "s" / "roc.png").stat().st_size > 1000


def test_fold_video_without_imageio_runs_the_episodes_and_says_so(tmp_path, capsys, monkeypatch):
    import clothfold.sim.episode as episode_module
    from clothfold.procedure import EpisodeRecord

    videos = []

    def fake_run_episode(seed, *, video=None, **kw):
        videos.append(video)
        return EpisodeRecord(success=True, reason="folded", grasps=2, seed=seed)

    monkeypatch.setattr(episode_module, "run_episode", fake_run_episode)
    for name in ("imageio", "imageio.v2"):
        monkeypatch.setitem(sys.modules, name, None)
    out = tmp_path / "fold"
    argv = ["fold", "--episodes", "2", "--out", str(out), "--video", "--quiet"]
    assert main(argv) == 0
    assert videos == [None, None]
    err = capsys.readouterr().err
    assert err.startswith("clothfold fold: --video skipped, writing MP4 needs imageio")
    assert (out / "report.json").is_file()
