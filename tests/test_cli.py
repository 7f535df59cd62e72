import json

import numpy as np
import pytest

from clothfold.cli import main
from clothfold.garment import read_tshirt_mesh
from clothfold.grasping import (
    FEATURE_NAMES,
    GraspScorer,
    load_training_csv,
    save_training_csv,
    synthetic_feature_table,
)


def test_build_mesh_writes_a_readable_mesh(tmp_path, capsys):
    assert main(["build-mesh", "--out", str(tmp_path / "m"), "--edge-length", "0.07"]) == 0
    info = json.loads(capsys.readouterr().out)
    mesh = read_tshirt_mesh(tmp_path / "m")
    assert mesh.n_vertices == info["n_vertices"] and mesh.edge_length == 0.07
    assert info["out"] == str(tmp_path / "m") and info["size"] == "M"
    assert info["markers_front"] + info["markers_back"] == len(mesh.marker_ids)


def test_build_mesh_help_describes_every_option(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["build-mesh", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--out OUT output directory" in text
    assert "--size {S,M,L,XL} T-shirt size from the size chart (default: M)" in text
    assert "target triangle edge length [m], in [0.01, 0.08] (default: 0.043)" in text


def test_build_mesh_rejects_bad_size_and_edge_length(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["build-mesh", "--out", str(tmp_path), "--size", "XXL"])
    assert exc.value.code == 2 and "invalid choice: 'XXL'" in capsys.readouterr().err
    assert main(["build-mesh", "--out", str(tmp_path), "--edge-length", "0.2"]) == 2
    assert "edge_length: expected a value in [0.01, 0.08] m" in capsys.readouterr().err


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
    share = out["positive_share"]
    assert share == pytest.approx(np.mean(y)) and out["f_all_positive"] == pytest.approx(
        2 * share / (1 + share)
    )
    paper = out["at_paper_share"]
    assert paper["positive_share"] == pytest.approx(271 / 487)
    assert 0.0 < paper["f_measure"] <= 1.0 and out["versions"] is None
    # --versions needs the collection's version column
    assert main(["train-scorer", "--csv", str(csv), "--versions", "3"]) == 2
    assert "no numeric 'version' column" in capsys.readouterr().err


def test_collect_grasps_appends_rows_and_reports(tmp_path, capsys, monkeypatch):
    pytest.importorskip("mujoco")
    from clothfold.sim import collect

    seen = []

    kwargs = []

    def fake(seed, n_attempts, *, sim_config=None, n_views=4, **kw):
        kwargs.append(kw)
        seen.append(
            (seed, n_attempts, sim_config.image_width, sim_config.mesh.edge_length, n_views)
        )
        for k in range(n_attempts):
            row = dict.fromkeys(collect.CSV_COLUMNS, 0)
            row.update(space_points=20.0 + k, label=1, seed=seed, attempt=k, arm="left")
            row.update(reason="", version=collect.COLLECTION_VERSION, wall_time=30.0)
            yield row

    monkeypatch.setattr(collect, "grasp_attempts", fake)
    out = tmp_path / "g.csv"
    argv = ["collect-grasps", "--n", "3", "--seed", "5", "--out", str(out), "--quiet"]
    opts = [
        "--per-episode",
        "2",
        "--views",
        "3",
        "--edge-length",
        "0.07",
        "--image-size",
        "160x120",
    ]
    assert main(argv + opts) == 0
    info = json.loads(capsys.readouterr().out)
    assert seen == [(5, 2, 160, 0.07, 3), (6, 1, 160, 0.07, 3)]
    assert info["rows"] == info["added"] == 3 and info["success_share"] == 1.0
    assert info["median_attempt_wall_s"] == 30.0
    assert info["sim_config"] == {"edge_length": 0.07, "image_width": 160, "image_height": 120}
    assert kwargs[-1]["save_clouds"] is None  # no clouds unless asked for
    assert load_training_csv(out).X[:, 0].tolist() == [20.0, 21.0, 20.0]
    assert main([*argv, "--image-size", "big"]) == 2
    assert "--image-size: expected WIDTHxHEIGHT" in capsys.readouterr().err
    # Best-scored selection with a scorer fitted from a training CSV.
    X, y = synthetic_feature_table(60, rng=1)
    train = tmp_path / "train.csv"
    save_training_csv(train, X, y)
    seen.clear()
    argv = ["collect-grasps", "--n", "4", "--seed", "5", "--out", str(out), "--quiet"]
    assert main([*argv, *opts, "--scorer-csv", str(train), "--selection", "best"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["added"] == 1 and info["scorer_csv"] == str(train)
    assert kwargs[-1]["selection"] == "best" and kwargs[-1]["scorer"].threshold_ == pytest.approx(
        GraspScorer.from_csv(train, rng=0).threshold_
    )
    argv = ["collect-grasps", "--n", "5", "--seed", "5", "--out", str(out), "--quiet"]
    assert main([*argv, *opts, "--save-clouds", str(tmp_path / "clouds")]) == 0
    assert kwargs[-1]["save_clouds"] == str(tmp_path / "clouds")
    assert json.loads(capsys.readouterr().out)["added"] == 1


def test_train_scorer_refuses_too_few_samples_with_a_message(tmp_path, capsys):
    X, y = synthetic_feature_table(30, rng=0)
    y = np.r_[np.ones(25, int), np.zeros(5, int)]
    csv = tmp_path / "few.csv"
    save_training_csv(csv, X, y)
    assert main(["train-scorer", "--csv", str(csv), "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert "train-scorer: error: y: expected at least n_splits=10 samples of each class" in err
    assert "got 25 positive and 5 negative" in err
    assert (
        main(["train-scorer", "--csv", str(csv), "--out", str(tmp_path / "s"), "--folds", "5"]) == 0
    )
    assert json.loads(capsys.readouterr().out)["n_splits"] == 5


def test_fold_runs_episodes_writes_the_report_and_films_the_first(tmp_path, capsys, monkeypatch):
    import clothfold.sim.episode as episode_module
    from clothfold.procedure import EpisodeRecord

    calls, views = [], []

    def fake_run_episode(seed, *, video=None, **kw):
        calls.append((seed, video))
        views.append(kw.get("fold_view"))
        return EpisodeRecord(success=seed % 2 == 0, reason="folded", grasps=3, seed=seed)

    monkeypatch.setattr(episode_module, "run_episode", fake_run_episode)
    out = tmp_path / "fold"
    argv = ["fold", "--episodes", "3", "--seed", "4", "--out", str(out), "--video", "--quiet"]
    assert main(argv) == 0
    assert [s for s, _ in calls] == [4, 5, 6]
    assert calls[0][1] == out / "episode_4.mp4" and calls[1][1] is None and calls[2][1] is None
    # every run gets its fold's top view in the report directory
    assert views == [out / "fold_views" / f"seed_{s}.png" for s in (4, 5, 6)]
    summary = json.loads(capsys.readouterr().out)["summary"]
    assert summary["episodes"] == 3 and summary["successes"] == 2
    assert summary["verification"]["n"] == 0 and summary["verification"]["scored"] == 0
    assert (out / "report.md").exists() and (out / "report.json").exists()


def test_fold_saves_each_episode_and_a_rerun_resumes(tmp_path, capsys, monkeypatch):
    import clothfold.sim.episode as episode_module
    from clothfold.procedure import EpisodeRecord

    calls = []

    def fake_run_episode(seed, *, video=None, **kw):
        calls.append(seed)
        if seed == 2 and len(calls) < 4:
            raise KeyboardInterrupt  # the first run is cut off in its third episode
        return EpisodeRecord(success=True, reason="folded", grasps=seed + 1, seed=seed)

    monkeypatch.setattr(episode_module, "run_episode", fake_run_episode)
    out = tmp_path / "fold"
    argv = ["fold", "--episodes", "4", "--seed", "0", "--out", str(out), "--quiet"]
    assert main(argv) == 130
    assert "interrupted; the finished work is saved" in capsys.readouterr().err
    assert sorted(p.name for p in (out / "episodes").iterdir()) == ["seed_0.json", "seed_1.json"]
    assert not (out / "report.json").exists()
    (out / "episodes" / "seed_1.json").write_text('{"seed": 1, "gras')  # cut short: run again
    capsys.readouterr()
    assert main(argv) == 0
    assert calls == [0, 1, 2, 1, 2, 3]  # seed 0 was kept
    summary = json.loads(capsys.readouterr().out)["summary"]
    assert summary["episodes"] == 4 and summary["successes"] == 4
    episodes = json.loads((out / "report.json").read_text())["episodes"]
    assert [e["grasps"] for e in episodes] == [1, 2, 3, 4]


def test_fold_steps_prints_each_step(tmp_path, capsys, monkeypatch):
    import clothfold.sim.episode as episode_module
    from clothfold.procedure import EpisodeRecord, StepRecord

    def fake_run_episode(seed, *, video=None, on_step=None, **kw):
        rec = EpisodeRecord(reason="grasp budget exhausted", seed=seed)
        for step in (
            StepRecord("pickup", 4.5, 20.0, {"arm": "left"}),
            StepRecord("scan", 9.0, 40.0),
        ):
            rec.steps.append(step)
            if on_step is not None:
                on_step(step)
        return rec

    monkeypatch.setattr(episode_module, "run_episode", fake_run_episode)
    argv = ["fold", "--episodes", "1", "--seed", "3", "--out", str(tmp_path), "--quiet", "--steps"]
    assert main(argv) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("seed 3: pickup") and '"arm": "left"' in err[0]
    assert err[1].startswith("seed 3: scan") and "robot    9.0 s" in err[1]


def _help_text(capsys, *argv):
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--help"])
    assert exc.value.code == 0
    return capsys.readouterr().out


def test_every_option_has_help_and_shows_its_default(capsys):
    import re

    for command in ("fold", "collect-grasps", "stage", "train-scorer", "build-mesh", "doctor"):
        text = _help_text(capsys, command)
        options = text.split("options:", 1)[1]
        # every "--flag METAVAR" line is followed by words on the same or the next line
        entries = re.split(r"\n  (?=-)", options)
        for entry in entries[1:]:
            flag, _, rest = entry.partition("  ")
            words = " ".join(rest.split())
            assert words, f"{command} {flag.split()[0]}: no help"
    text = " ".join(_help_text(capsys, "fold").split())
    assert "--max-grasps MAX_GRASPS grasp budget per episode (default: 20)" in text
    assert "--seed SEED first seed; episode i uses seed + i (default: 0)" in text
    assert "(default: None)" not in text and "(default: False)" not in text


def test_version(capsys):
    from clothfold import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"clothfold {__version__}"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fold", "--episodes", "0"], "--episodes: expected an integer >= 1, got 0"),
        (["fold", "--seed", "-1"], "--seed: expected an integer >= 0, got -1"),
        (["fold", "--jobs", "0"], "--jobs: expected an integer >= 1, got 0"),
        (["fold", "--max-grasps", "0"], "--max-grasps: expected an integer >= 1, got 0"),
        (["fold", "--scorer-versions", "2"], "--scorer-versions: needs --scorer-csv"),
        (["fold", "--no-scorer", "--scorer-csv", "x.csv"], "--no-scorer: cannot be combined"),
        (["fold", "--edge-length", "0"], "edge_length: expected a finite value > 0, got 0.0"),
        (["collect-grasps", "--n", "0"], "--n: expected an integer >= 1, got 0"),
        (["collect-grasps", "--n", "5", "--scan-rate", "0"], "scan_rate: expected a finite"),
        (["collect-grasps", "--n", "5", "--image-size", "big"], "--image-size: expected WIDTH"),
        (["collect-grasps", "--n", "5", "--scorer-versions", "1"], "needs --scorer-csv"),
        (["train-scorer", "--csv", "x.csv", "--folds", "1"], "--folds: expected an integer >= 2"),
        (["build-mesh", "--out", "m", "--edge-length", "0"], "edge_length: expected"),
        (["stage", "verify", "--edge-length", "0"], "states: expected saved states"),
    ],
)
def test_out_of_range_flags_are_refused_with_a_message(
    tmp_path, capsys, monkeypatch, argv, message
):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "runs").exists()  # nothing was written


def test_unwritable_out_is_a_message_not_a_traceback(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    assert main(["fold", "--out", str(blocker / "run"), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "clothfold fold: error:" in err and str(blocker) in err


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_fold_keeps_the_finished_episodes_when_one_fails(tmp_path, capsys, monkeypatch, jobs):
    import clothfold.sim.episode as episode_module
    from clothfold.procedure import EpisodeRecord

    broken = {"seed": 1}

    def fake_run_episode(seed, *, video=None, **kw):
        if seed == broken["seed"]:
            raise RuntimeError("the simulator blew up")
        return EpisodeRecord(success=True, reason="folded", grasps=seed + 1, seed=seed)

    monkeypatch.setattr(episode_module, "run_episode", fake_run_episode)
    out = tmp_path / "fold"
    argv = ["fold", "--episodes", "3", "--out", str(out), "--quiet", "--jobs", jobs]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "1 episode(s) failed (seeds 1); 2 finished and were kept" in err
    assert "RuntimeError: the simulator blew up" in err and "Traceback" not in err
    assert "the simulator blew up" in (out / "errors" / "seed_1.txt").read_text()
    assert sorted(p.name for p in (out / "episodes").iterdir()) == ["seed_0.json", "seed_2.json"]
    assert not (out / "report.json").exists()
    broken["seed"] = None  # fixed: the rerun runs seed 1 only and writes the report
    assert main(argv) == 0
    episodes = json.loads((out / "report.json").read_text())["episodes"]
    assert [e["grasps"] for e in episodes] == [1, 2, 3]


def test_fold_resume_refuses_another_configuration_and_reruns_bad_records(
    tmp_path, capsys, monkeypatch
):
    import clothfold.sim.episode as episode_module
    from clothfold.procedure import EpisodeRecord

    calls = []

    def fake_run_episode(seed, *, video=None, config=None, **kw):
        calls.append(seed)
        return EpisodeRecord(reason="grasp budget exhausted", grasps=config.max_grasps, seed=seed)

    monkeypatch.setattr(episode_module, "run_episode", fake_run_episode)
    out = tmp_path / "fold"
    argv = ["fold", "--episodes", "3", "--out", str(out), "--quiet", "--max-grasps", "3"]
    assert main(argv) == 0
    saved = json.loads((out / "episodes" / "seed_0.json").read_text())
    assert (
        saved["config"]["procedure"]["max_grasps"] == 3 and saved["config"]["scorer"] == "default"
    )
    capsys.readouterr()
    # another grasp budget: refused, naming the file, nothing run or changed
    assert main([*argv[:-1], "4"]) == 2
    err = capsys.readouterr().err
    assert "seed_0.json: expected an episode record made with this run's configuration" in err
    assert "'procedure'" in err and calls == [0, 1, 2]
    assert main([*argv, "--no-scorer"]) == 2
    assert "'scorer'" in capsys.readouterr().err
    # malformed or misplaced records are set aside and run again
    (out / "episodes" / "seed_1.json").write_text("{}")
    seven = {**saved, "seed": 7}
    (out / "episodes" / "seed_2.json").write_text(json.dumps(seven))
    assert main(argv) == 0
    assert calls == [0, 1, 2, 1, 2]
    assert (out / "episodes" / "seed_1.json.invalid").read_text() == "{}"
    assert "seed_2.json: not a record of seed 2" in capsys.readouterr().err
    summary = json.loads((out / "report.json").read_text())["summary"]
    assert summary["episodes"] == 3


def _fake_fold(monkeypatch):
    """``run_episode`` replaced: records each call's seed and configs, returns at once."""
    import clothfold.sim.episode as episode_module
    from clothfold.procedure import EpisodeRecord

    calls = []

    def fake_run_episode(seed, *, video=None, config=None, sim_config=None, **kw):
        calls.append((seed, config, sim_config))
        return EpisodeRecord(reason="grasp budget exhausted", grasps=config.max_grasps, seed=seed)

    monkeypatch.setattr(episode_module, "run_episode", fake_run_episode)
    return calls


RUN_TOML = """
[sim.cameras]
image_width = 320
image_height = 240
[procedure]
max_grasps = 3
n_views = 6
[run]
episodes = 2
seed = 10
quiet = true
"""


def test_fold_reads_a_config_file_and_flags_given_override_it(tmp_path, capsys, monkeypatch):
    from clothfold.config_file import load_config

    calls = _fake_fold(monkeypatch)
    config = tmp_path / "run.toml"
    config.write_text(RUN_TOML)
    out = tmp_path / "fold"
    argv = ["fold", "--config", str(config), "--out", str(out)]
    assert main([*argv, "--max-grasps", "5", "--seed", "20"]) == 0
    assert [s for s, _, _ in calls] == [20, 21]  # episodes from the file, seed from the flag
    _, procedure, sim = calls[0]
    assert procedure.max_grasps == 5 and procedure.n_views == 6  # flag over file, file over default
    assert sim.image_width == 320 and sim.image_height == 240
    # --print-config prints the same resolution, every field, as a file --config reads
    capsys.readouterr()
    assert main([*argv, "--max-grasps", "5", "--seed", "20", "--print-config"]) == 0
    printed = tmp_path / "printed.toml"
    printed.write_text(capsys.readouterr().out)
    again = load_config(printed, command="fold")
    assert again.procedure == procedure and again.sim == sim
    assert again.run["seed"] == 20 and again.run["episodes"] == 2 and again.run["quiet"] is True
    assert again.run["out"] == str(out) and again.run["jobs"] == 1  # defaults written too
    assert len(calls) == 2  # printing ran nothing


def test_fold_paper_walk_flag_sets_the_papers_walk(tmp_path, monkeypatch):
    from clothfold.procedure import ProcedureConfig

    calls = _fake_fold(monkeypatch)
    argv = ["fold", "--episodes", "1", "--quiet", "--max-grasps", "4"]
    assert main([*argv, "--out", str(tmp_path / "a"), "--paper-walk"]) == 0
    assert main([*argv, "--out", str(tmp_path / "b")]) == 0
    paper, ours = calls[0][1], calls[1][1]
    assert paper == ProcedureConfig.paper_walk(max_grasps=4)
    assert ours == ProcedureConfig(max_grasps=4) and ours.keep_shoulder


def test_fold_writes_the_resolved_config_into_the_records_and_the_report(
    tmp_path, capsys, monkeypatch
):
    import dataclasses

    from clothfold.config_file import load_config
    from clothfold.procedure import ProcedureConfig
    from clothfold.sim import SimConfig

    calls = _fake_fold(monkeypatch)
    config = tmp_path / "run.toml"
    config.write_text(RUN_TOML)
    out = tmp_path / "fold"
    assert main(["fold", "--config", str(config), "--out", str(out)]) == 0
    paths = json.loads(capsys.readouterr().out)["report"]
    assert paths["config"] == str(out / "config.toml")
    written = load_config(out / "config.toml", command="fold")
    assert written.sim == calls[0][2] and written.procedure == calls[0][1]
    assert written.run["episodes"] == 2 and written.run["out"] == str(out)
    report = json.loads((out / "report.json").read_text())
    record = json.loads((out / "episodes" / "seed_10.json").read_text())
    for stored in (report["config"], record["config"]):
        scene = stored["sim"]["scene"]
        assert set(scene) == {f.name for f in dataclasses.fields(SimConfig().scene)}
        assert stored["sim"]["cameras"]["image_width"] == 320
        assert set(stored["procedure"]) == {f.name for f in dataclasses.fields(ProcedureConfig)}
        assert stored["procedure"]["max_grasps"] == 3 and stored["scorer"] == "default"
    assert report["config"]["run"]["seed"] == 10 and "run" not in record["config"]


def test_fold_resume_refuses_a_changed_config_file_and_resumes_the_same(
    tmp_path, capsys, monkeypatch
):
    calls = _fake_fold(monkeypatch)
    config = tmp_path / "run.toml"
    config.write_text(RUN_TOML)
    out = tmp_path / "fold"
    argv = ["fold", "--config", str(config), "--out", str(out)]
    assert main(argv) == 0 and len(calls) == 2
    before = (out / "config.toml").read_text()
    config.write_text(RUN_TOML.replace("image_width = 320", "image_width = 400"))
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "seed_10.json: expected an episode record made with this run's configuration" in err
    assert "sim.cameras.image_width: 320 in the record, 400 now" in err
    assert len(calls) == 2 and (out / "config.toml").read_text() == before  # nothing changed
    config.write_text(RUN_TOML.replace("episodes = 2", "episodes = 3"))  # same config, one more
    assert main(argv) == 0
    assert [s for s, _, _ in calls] == [10, 11, 12]


def test_a_bad_config_file_is_a_message(tmp_path, capsys):
    config = tmp_path / "run.toml"
    config.write_text("[sim]\ntimestp = 0.1\n")
    assert main(["fold", "--config", str(config), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"clothfold fold: error: {config}: sim.timestp: unknown key in [sim]" in err
    assert "timestep" in err and "Traceback" not in err
    config.write_text("[run]\nepisodes = 2\n")
    assert main(["collect-grasps", "--config", str(config)]) == 2
    assert "run.episodes: unknown key in [run] (not an option of clothfold collect-grasps)" in (
        capsys.readouterr().err
    )
    assert main(["collect-grasps", "--out", str(tmp_path / "g.csv")]) == 2
    assert "--n: required (on the command line or as n in [run] of --config)" in (
        capsys.readouterr().err
    )
    assert main(["fold", "--config", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_collect_grasps_reads_a_config_file(tmp_path, capsys, monkeypatch):
    pytest.importorskip("mujoco")
    from clothfold.config_file import load_config
    from clothfold.sim import collect

    seen = []

    def fake(seed, n_attempts, *, sim_config=None, n_views=4, **kw):
        seen.append((seed, n_attempts, sim_config.image_width, sim_config.scan_rate, n_views))
        for k in range(n_attempts):
            row = dict.fromkeys(collect.CSV_COLUMNS, 0)
            row.update(space_points=20.0 + k, label=1, seed=seed, attempt=k, arm="left")
            row.update(reason="", version=collect.COLLECTION_VERSION, wall_time=30.0)
            yield row

    monkeypatch.setattr(collect, "grasp_attempts", fake)
    config = tmp_path / "collect.toml"
    out = tmp_path / "g.csv"
    config.write_text(
        f"[sim]\nimage_width = 160\nimage_height = 120\nscan_rate = 2.0\n[run]\nn = 3\n"
        f'per_episode = 2\nviews = 3\nquiet = true\nout = "{out}"\n'
    )
    assert main(["collect-grasps", "--config", str(config), "--scan-rate", "3.0"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert seen == [(0, 2, 160, 3.0, 3), (1, 1, 160, 3.0, 3)]
    assert info["rows"] == 3 and info["config"]["run"]["n"] == 3
    assert info["config"]["sim"]["skills"]["scan_rate"] == 3.0  # every field, the flag's value
    assert len(info["config"]["sim"]["skills"]) > 20 and "procedure" not in info["config"]
    assert info["sim_config"] == {"image_width": 160, "image_height": 120, "scan_rate": 3.0}
    assert main(["collect-grasps", "--config", str(config), "--print-config"]) == 0
    printed = tmp_path / "printed.toml"
    printed.write_text(capsys.readouterr().out)
    again = load_config(printed, command="collect-grasps")
    assert again.sim.scan_rate == 2.0 and again.run["per_episode"] == 2 and again.procedure is None


def test_fold_save_views_writes_each_episodes_views_and_load_views_reads_them(
    tmp_path, capsys, monkeypatch
):
    import clothfold.sim.episode as episode_module
    from clothfold.procedure import EpisodeRecord, StepRecord
    from clothfold.views_io import ViewRecorder, load_views
    from view_helpers import Camera, assert_views_equal

    captured = {}

    def fake_run_episode(seed, *, save_views=None, on_step=None, **kw):
        # what run_episode does with save_views, on a stand-in robot: scan, look, verify
        rec = EpisodeRecord(reason="grasp budget exhausted", seed=seed)
        views = ViewRecorder(Camera(), save_views, meta={"seed": seed}, then=on_step)
        captured[seed] = []
        for kind, take in (
            ("pickup", lambda: []),
            ("scan", lambda: views.robot.scan("left", 2)),
            ("look", lambda: views.robot.scan("left", 1)),
            ("verify", views.robot.present_for_verification),
        ):
            captured[seed] += take()
            step = StepRecord(kind, 1.0, 1.0)
            rec.steps.append(step)
            views(step)
        views.close()
        return rec

    monkeypatch.setattr(episode_module, "run_episode", fake_run_episode)
    out, saved = tmp_path / "fold", tmp_path / "views"
    argv = ["fold", "--episodes", "2", "--seed", "3", "--quiet"]
    assert main([*argv, "--out", str(out), "--max-grasps", "1", "--save-views", str(saved)]) == 0
    assert sorted(p.name for p in saved.iterdir()) == ["seed_3", "seed_4"]
    names = ["view_0000_scan", "view_0001_scan", "view_0002_look"]
    names += ["view_0003_verify", "view_0004_verify"]
    for seed in (3, 4):
        d = saved / f"seed_{seed}"
        assert sorted(p.name for p in d.iterdir()) == ["index.json", *names]
        index = json.loads((d / "index.json").read_text())
        assert [e["directory"] for e in index["views"]] == names and index["meta"]["seed"] == seed
        assert [e["step"] for e in index["views"]] == [1, 1, 2, 3, 3]
        for a, b in zip(load_views(d), captured[seed], strict=True):
            assert_views_equal(a, b)
    report = json.loads((out / "report.json").read_text())
    assert report["config"]["run"]["save_views"] == str(saved)
    # the same from [run] save_views of a config file; without it nothing is saved
    config = tmp_path / "run.toml"
    config.write_text(f'[run]\nsave_views = "{tmp_path / "from_file"}"\n')
    assert main([*argv, "--out", str(tmp_path / "o2"), "--config", str(config)]) == 0
    assert len(load_views(tmp_path / "from_file" / "seed_3")) == 5
    given = {}

    def no_views(seed, *, save_views=None, **kw):
        given[seed] = save_views
        return EpisodeRecord(seed=seed)

    monkeypatch.setattr(episode_module, "run_episode", no_views)
    assert main([*argv, "--out", str(tmp_path / "o3")]) == 0
    assert given == {3: None, 4: None}
