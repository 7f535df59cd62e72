"""Grasp-attempt collection (paper Sec. VII-A): rows, appending, resuming, refusing other CSVs."""

from __future__ import annotations

import csv
import itertools
import math
import multiprocessing
from types import SimpleNamespace
from typing import ClassVar

import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.grasping import (
    FEATURE_NAMES,
    GraspScorer,
    grasp_features,
    hairpin_fold_cloud,
    load_training_csv,
    pad_cover,
    sample_grasp_poses,
    save_training_csv,
    synthetic_feature_table,
)
from clothfold.interface import GraspOutcome, other_arm
from clothfold.sim import collect
from clothfold.sim.collect import (
    COLLECTION_VERSION,
    CSV_COLUMNS,
    TRUTH_COLUMNS,
    collect_grasps,
    grasp_attempts,
    load_attempt_cloud,
)

pytestmark = pytest.mark.sim


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _check_rows(rows, cfg):
    for r in rows:
        assert set(r) == set(CSV_COLUMNS)
        x = np.array([float(r[c]) for c in FEATURE_NAMES])
        assert np.all(np.isfinite(x))
        assert float(r["space_points"]) >= 10  # the sampler's validity rule (min_space_points)
        assert 0.0 < float(r["opening"]) <= cfg.gripper.max_opening + 1e-9
        assert 0.0 <= float(r["palm_gap"]) <= cfg.gripper.finger_length + 1e-9
        for side in ("left", "right"):
            assert 0.0 <= float(r[f"{side}_normal_alignment"]) <= 1.0
            assert 0 <= float(r[f"{side}_margin_points"]) <= float(r["space_points"])
        label = int(r["label"])
        ok, layers, nv = (int(r[c]) for c in TRUTH_COLUMNS[:3])
        assert label in (0, 1) and ok in (0, 1)
        assert ok == int(nv > 0) and layers >= ok
        cover, cause = float(r["true_pad_cover"]), r["true_cause"]
        assert 0.0 <= cover <= 1.0
        assert cause == ("held" if ok else ("empty" if layers == 0 else "grazed"))
        if cfg.grasp_model == "pads":
            assert (cover >= cfg.min_pad_cover) == bool(ok) or cause == "empty"
        assert r["grasp_model"] == cfg.grasp_model
        # The sensed opening is layers x thickness: sensing and truth agree in the simulator.
        assert label == ok
        assert (r["reason"] == "") == bool(label)
        assert r["arm"] in ("left", "right")
        assert int(r["mesh_vertices"]) == cfg.mesh.n_vertices
        assert int(r["image_width"]) == cfg.image_width
        assert int(r["n_valid"]) >= 1 and int(r["n_points"]) >= 50 and int(r["n_lines"]) >= 0
        assert float(r["robot_time"]) > 0 and float(r["wall_time"]) > 0
        assert int(r["version"]) == COLLECTION_VERSION


def test_tiny_run_writes_well_formed_rows_and_resumes(sim_config, episode_seed, tiny_collection):
    out, s = tiny_collection
    rows = _rows(out)
    assert s["rows"] == s["added"] == len(rows) == 1 and s["episodes"] == 1
    assert int(rows[0]["seed"]) == episode_seed and rows[0]["attempt"] == "0"
    _check_rows(rows, sim_config)
    assert s["success_share"] == float(rows[0]["label"])
    assert math.isclose(s["median_attempt_wall_s"], float(rows[0]["wall_time"]))
    data = load_training_csv(out)  # the scorer's reader takes it as is
    assert data.X.shape == (1, len(FEATURE_NAMES)) and data.y.tolist() == [int(rows[0]["label"])]
    assert data.extra["seed"].tolist() == [episode_seed]
    # Resuming a complete file runs nothing and leaves every byte alone.
    before = out.read_bytes()
    again = collect_grasps(1, out, seed=episode_seed, sim_config=sim_config, progress=False)
    assert again["added"] == 0 and again["episodes"] == 0 and out.read_bytes() == before


def _fake_attempts(calls):
    """A stand-in for the simulator: row ``k`` of seed ``s`` has space_points = 100 s + k."""

    def fake(seed, n_attempts, **kw):
        calls.append((seed, n_attempts))
        for k in range(min(n_attempts, 3 if seed != 13 else 0)):  # seed 13: pick-up fails
            row = dict.fromkeys(CSV_COLUMNS, 0)
            row.update(space_points=float(100 * seed + k), label=k % 2, seed=seed, attempt=k)
            row.update(arm="left", reason="", version=COLLECTION_VERSION, wall_time=1.0 + k)
            row.update(robot_time=0.5, opening=0.02)
            yield row

    return fake


def test_appends_and_resumes_without_rewriting(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(collect, "grasp_attempts", _fake_attempts(calls))
    out = tmp_path / "sub" / "g.csv"
    s = collect_grasps(4, out, seed=10, attempts_per_episode=3, progress=False)
    assert calls == [(10, 3), (11, 1)]  # the last episode asks only for what is missing
    assert s["rows"] == s["added"] == 4 and s["episodes"] == 2
    assert s["success_share"] == 0.25 and s["median_attempt_wall_s"] == 1.5
    first = out.read_bytes()
    # Interrupted mid-write: the partial last line is dropped, the complete rows are kept.
    out.write_bytes(first + b"1.0,2.0,3")
    calls.clear()
    s = collect_grasps(9, out, seed=10, attempts_per_episode=3, progress=False)
    assert calls == [(12, 3), (13, 2), (14, 2)]  # after the highest seed; 13 records nothing
    assert out.read_bytes().startswith(first)  # appended, nothing rewritten
    rows = _rows(out)
    assert len(rows) == s["rows"] == 9 and s["added"] == 5
    got = [(int(r["seed"]), int(r["attempt"]), float(r["space_points"])) for r in rows]
    want = [(10, 0, 1000), (10, 1, 1001), (10, 2, 1002), (11, 0, 1100), (12, 0, 1200)]
    want += [(12, 1, 1201), (12, 2, 1202), (14, 0, 1400), (14, 1, 1401)]
    assert got == want


def test_gives_up_after_empty_episodes(tmp_path, monkeypatch):
    calls = []

    def nothing(seed, n_attempts, **kw):
        calls.append(seed)
        return iter(())

    monkeypatch.setattr(collect, "grasp_attempts", nothing)
    s = collect_grasps(3, tmp_path / "g.csv", seed=0, progress=False)
    assert calls == [0, 1, 2, 3, 4] and s["rows"] == 0 and math.isnan(s["success_share"])


def test_refuses_other_csvs(tmp_path):
    other = tmp_path / "other.csv"
    other.write_text(",".join([*FEATURE_NAMES, "label"]) + "\n" + ",".join(["1"] * 8) + "\n")
    with pytest.raises(InvalidInputError, match=r"out: .* not a collection CSV"):
        collect_grasps(2, other, progress=False)
    assert other.read_text().count("\n") == 2  # untouched
    short = tmp_path / "short.csv"
    short.write_text(",".join(CSV_COLUMNS) + "\n1,2\n")
    with pytest.raises(InvalidInputError, match="row 2 has 2 fields"):
        collect_grasps(2, short, progress=False)
    # a file of another kind without a final newline is refused unchanged (it was cut before)
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\nline two\nno newline at the end")
    before = notes.read_bytes()
    with pytest.raises(InvalidInputError, match="not a collection CSV"):
        collect_grasps(2, notes, progress=False)
    assert notes.read_bytes() == before and not (tmp_path / "notes.txt.cut").exists()


def test_a_complete_last_row_without_newline_is_kept_and_a_cut_one_set_aside(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(collect, "grasp_attempts", _fake_attempts(calls))
    out = tmp_path / "g.csv"
    collect_grasps(2, out, seed=10, attempts_per_episode=3, progress=False)
    full = out.read_bytes()
    out.write_bytes(full[:-1])  # the last row complete, its newline missing (an editor, a copy)
    s = collect_grasps(3, out, seed=10, attempts_per_episode=3, progress=False)
    assert s["rows"] == 3 and s["added"] == 1 and out.read_bytes().startswith(full)
    assert [(int(r["seed"]), int(r["attempt"])) for r in _rows(out)] == [(10, 0), (10, 1), (11, 0)]
    cut = out.read_bytes() + b"1.0,2.0,3"  # a write cut short: too few fields
    out.write_bytes(cut)
    s = collect_grasps(3, out, seed=10, progress=False)
    assert s["rows"] == 3 and s["added"] == 0
    assert (tmp_path / "g.csv.cut").read_text() == "1.0,2.0,3\n"  # kept, not lost


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"n": 0}, "n: expected an integer >= 1, got 0"),
        ({"n": 2.5}, "n: expected an integer >= 1"),
        ({"jobs": 0}, "jobs: expected an integer >= 1"),
        ({"seed": -1}, "seed: expected an integer >= 0"),
        ({"attempts_per_episode": 0}, "attempts_per_episode"),
        ({"n_views": 0}, "n_views"),
        ({"sim_config": "coarse"}, "sim_config: expected a SimConfig"),
    ],
)
def test_collect_validates_arguments(tmp_path, kw, match):
    args = {"n": 2, "out": tmp_path / "g.csv", "progress": False, **kw}
    with pytest.raises(InvalidInputError, match=match):
        collect_grasps(**args)
    assert not (tmp_path / "g.csv").exists()


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"seed": True}, "seed: expected an integer"),
        ({"n_attempts": 0}, "n_attempts: expected an integer >= 1"),
        ({"radius": float("nan")}, "radius"),
        ({"radius": 0.0}, "radius"),
        ({"max_candidates": 0}, "max_candidates"),
        ({"max_tries": 0}, "max_tries"),
        ({"max_pickups": 0}, "max_pickups"),
        ({"selection": "worst"}, "selection: expected one of"),
        ({"selection": "best"}, "scorer: expected a fitted GraspScorer for 'best', got None"),
        ({"scorer": GraspScorer()}, r"scorer: .* \(not fitted\)"),
        ({"scorer": "svm"}, "scorer: expected a fitted GraspScorer or None, got str"),
    ],
)
def test_attempts_validate_arguments_before_simulating(kw, match):
    args = {"seed": 0, "n_attempts": 1, **kw}
    with pytest.raises(InvalidInputError, match=match):
        grasp_attempts(**args)


class _FakeRobot:
    """Scripted stand-in for SimRobot: outcomes in order, reachable only at world y > 0.15."""

    outcomes: ClassVar[list[bool]] = []
    last: ClassVar[_FakeRobot | None] = None

    def __init__(self, config=None, *, seed=None):
        self.config = SimpleNamespace(
            image_width=64, view_settle_time=0.0, scan_shadows=True, grasp_model="pads"
        )
        mesh = SimpleNamespace(n_vertices=5, marker_ids=np.arange(3), marker_dictionary="x")
        self.scene = SimpleNamespace(mesh=mesh)
        self.fault, self.time, self.log = "", 0.0, []
        self.closed: set[str] = set()
        self.yaw = {"left": 0.0, "right": 0.0}
        self.grasp_yaw: list[float] = []
        self.outcomes = list(_FakeRobot.outcomes)
        self.grasp_truth: dict[str, dict] = {}
        _FakeRobot.last = self

    def truth(self, *, markers=True):
        return {"grasp": dict(self.grasp_truth)}

    def pick_up_highest_point(self):
        self.closed = {"left"}
        self.log.append(("pickup",))
        return "left"

    def holding(self, arm):
        return arm in self.closed

    def scan(self, arm, n_views):
        self.log.append(("scan", arm, n_views))
        self.time += 1.0
        return [SimpleNamespace(camera="head"), SimpleNamespace(camera="left_forearm")]

    def gripper_pose(self, arm):
        c, s = np.cos(self.yaw[arm]), np.sin(self.yaw[arm])
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:3, 3] = [0.7, 0.0, 1.4]
        return T

    def rotate_held(self, arm, angle):
        self.log.append(("rotate", arm, angle))
        self.yaw[arm] += angle

    min_y: ClassVar[float] = 0.15

    def reachable(self, arm, pose):
        return bool(pose.position[1] > self.min_y)

    def grasp(self, arm, pose):
        assert arm not in self.closed
        T_world_holder = self.gripper_pose(other_arm(arm))
        src = pose.source  # the pose in the holding gripper's frame, mapped to the world
        R, t = T_world_holder[:3, :3], T_world_holder[:3, 3]
        assert np.allclose(pose.position, R @ src.position + t)
        assert np.allclose(pose.rotation, R @ src.rotation)
        ok = self.outcomes.pop(0)
        self.log.append(("grasp", arm, ok))
        self.grasp_yaw.append(self.yaw[other_arm(arm)] % (2 * np.pi))
        self.time += 2.0
        self.grasp_truth[arm] = {}
        if ok is None:  # the motion failed before closing
            return GraspOutcome(False, reason="unreachable")
        if ok:
            self.closed.add(arm)
        self.grasp_truth[arm] = {"held_vertices": [3, 4] if ok else [], "n_layers": int(ok)}
        return GraspOutcome(ok, reason="" if ok else "nothing between the pads")

    def release(self, arm):
        self.log.append(("release", arm))
        self.closed.discard(arm)


def test_attempt_loop_follows_the_paper_protocol(monkeypatch, tmp_path):
    cloud = hairpin_fold_cloud(
        spacing=0.005, transform=np.r_[np.c_[np.eye(3), [0.40, 0.0, -0.2]], [[0, 0, 0, 1]]]
    )
    obs = SimpleNamespace(
        points=cloud.points, normals=cloud.normals, fold_lines=np.zeros((0, 2, 3))
    )
    monkeypatch.setattr(collect, "SimRobot", _FakeRobot)
    monkeypatch.setattr(collect, "default_perceiver", lambda mesh: lambda views, arm: obs)
    _FakeRobot.outcomes = [True, None, False, True]
    rows = list(grasp_attempts(3, 3, n_views=4, max_tries=200))
    robot = _FakeRobot.last
    log = robot.log
    assert [r["label"] for r in rows] == [1, 0, 1] == [r["true_success"] for r in rows]
    assert [r["true_vertices"] for r in rows] == [2, 0, 2]
    # Success: the shirt passes to the grasping gripper, the other releases and grasps next.
    assert [r["arm"] for r in rows] == ["right", "left", "left"]
    assert [e for e in log if e[0] in ("grasp", "release")] == [
        ("grasp", "right", True),
        ("release", "left"),
        ("grasp", "left", None),  # never closed: no row
        ("grasp", "left", False),
        ("grasp", "left", True),
        ("release", "right"),
    ]
    # Version 3: every grasp is planned on a fresh one-stop look by the gripper holding then,
    # taken after a random turn by a scan stop (k · 90°); poses are never turned for reach.
    assert all(e[2] == 1 for e in log if e[0] == "scan")
    events = [e[0] for e in log if e[0] in ("scan", "grasp")]
    assert all(a == "scan" for a, b in itertools.pairwise(events) if b == "grasp")
    assert all(np.isclose(r["turn"] % (np.pi / 2), 0.0) for r in rows)
    # the fake reaches only poses turned to world y > 0.15: the cloud at gripper x = 0.4 must
    # have been turned by 90° (the random turns found it; no turn for reach was made)
    np.testing.assert_allclose(robot.grasp_yaw, np.pi / 2)
    turns = [e[2] for e in log if e[0] == "rotate"]
    assert all(np.isclose(t % (np.pi / 2), 0.0) and t > 0 for t in turns)
    for r in rows:
        x = np.array([r[c] for c in FEATURE_NAMES])
        assert np.all(np.isfinite(x)) and r["space_points"] >= 10
        assert r["n_points"] == len(cloud.points) and r["n_valid"] >= 1 and r["n_lines"] == 0
        assert r["version"] == COLLECTION_VERSION and 0.0 <= r["pad_cover"] <= 1.0
    assert [r["attempt"] for r in rows] == [0, 1, 2]
    # since the previous row: at least one look (1 s) and the grasp (2 s); the second row also
    # holds the grasp that never closed
    assert rows[0]["robot_time"] >= 3.0 and rows[1]["robot_time"] >= 6.0
    assert rows[2]["robot_time"] >= 3.0
    # Same seed, same rows (wall times aside); another seed, other grasp points.
    _FakeRobot.outcomes = [True, None, False, True]
    again = list(grasp_attempts(3, 3, n_views=4, max_tries=200, save_clouds=tmp_path / "c"))
    # save_clouds keeps what each attempt was planned on: its features and pad cover recompute
    saved = sorted((tmp_path / "c").glob("*.npz"))
    assert [p.name for p in saved] == ["seed_3_0.npz", "seed_3_1.npz", "seed_3_2.npz"]
    for path, r in zip(saved, again, strict=True):
        a = load_attempt_cloud(path)
        x = grasp_features(a["points"], a["normals"], [a["pose"]])[0]
        assert x.tolist() == [r[c] for c in FEATURE_NAMES]
        assert pad_cover(a["points"], [a["pose"]])[0] == r["pad_cover"]
        assert a["label"] == r["label"]
    with pytest.raises(InvalidInputError, match="not a saved grasp attempt"):
        load_attempt_cloud(tmp_path / "missing.npz")
    drop = ("wall_time", "decision")  # decision: NaN without a scorer
    assert [{k: v for k, v in r.items() if k not in drop} for r in again] == [
        {k: v for k, v in r.items() if k not in drop} for r in rows
    ]
    _FakeRobot.outcomes = [True, False, True]
    other = list(grasp_attempts(4, 3, n_views=4, max_tries=200))
    assert [r["space_points"] for r in other] != [r["space_points"] for r in rows] or [
        r["opening"] for r in other
    ] != [r["opening"] for r in rows]


def test_best_selection_executes_the_top_scored_pose(monkeypatch):
    cloud = hairpin_fold_cloud(
        spacing=0.005, transform=np.r_[np.c_[np.eye(3), [0.40, 0.0, -0.2]], [[0, 0, 0, 1]]]
    )
    obs = SimpleNamespace(
        points=cloud.points, normals=cloud.normals, fold_lines=np.zeros((0, 2, 3))
    )
    monkeypatch.setattr(collect, "SimRobot", _FakeRobot)
    monkeypatch.setattr(collect, "default_perceiver", lambda mesh: lambda views, arm: obs)
    monkeypatch.setattr(_FakeRobot, "min_y", -np.inf)  # every pose reachable
    searches = []

    def spy(pts, nrm, p, **kw):
        out = sample_grasp_poses(pts, nrm, p, **kw)
        if out.poses:
            searches.append((pts, nrm, out.poses))
        return out

    monkeypatch.setattr(collect, "sample_grasp_poses", spy)
    scorer = GraspScorer().fit(*synthetic_feature_table(200, rng=0), rng=0)
    for selection in ("best", "random"):
        searches.clear()
        _FakeRobot.outcomes = [True, True, False]
        rows = list(grasp_attempts(5, 3, n_views=1, scorer=scorer, selection=selection))
        assert len(searches) == len(rows) == 3  # every pose reachable: one search per row
        for r, (pts, nrm, poses) in zip(rows, searches, strict=True):
            d_all = scorer.decision_function(grasp_features(pts, nrm, poses))
            x = np.array([[r[c] for c in FEATURE_NAMES]])
            assert r["selection"] == selection
            assert np.isclose(r["decision"], scorer.decision_function(x)[0])
            if selection == "best":
                assert np.isclose(r["decision"], d_all.max())
            else:
                assert r["decision"] <= d_all.max() + 1e-12
    rows = list(grasp_attempts(5, 1, n_views=1))
    assert rows[0]["selection"] == "random" and math.isnan(rows[0]["decision"])


def test_parallel_collection_appends_every_row_once(tmp_path, monkeypatch):
    if multiprocessing.get_start_method() != "fork":
        pytest.skip("the stand-in reaches the workers only through fork")
    calls = []
    monkeypatch.setattr(collect, "grasp_attempts", _fake_attempts(calls))  # inherited by fork
    out = tmp_path / "g.csv"
    s = collect_grasps(7, out, seed=20, jobs=2, attempts_per_episode=3, progress=False)
    rows = _rows(out)
    assert s["rows"] == s["added"] == len(rows) == 7 and s["episodes"] == 3
    got = sorted((int(r["seed"]), int(r["attempt"])) for r in rows)
    assert got == [(20, 0), (20, 1), (20, 2), (21, 0), (21, 1), (21, 2), (22, 0)]
    assert all(float(r["space_points"]) == 100 * int(r["seed"]) + int(r["attempt"]) for r in rows)


def _write_collection(path, X, y, *, seeds, selection="random", decision=float("nan")):
    n = len(y)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
        w.writeheader()
        for i in range(n):
            row = dict.fromkeys(CSV_COLUMNS, 0)
            row.update(zip(FEATURE_NAMES, X[i], strict=True))
            row.update(label=int(y[i]), seed=int(seeds[i]), arm="left", version=1)
            row.update(selection=np.broadcast_to(selection, n)[i])
            row.update(decision=float(np.broadcast_to(decision, n)[i]), reason="")
            w.writerow(row)


def test_selection_check_compares_executed_success_with_cv_precision(tmp_path):
    X, y = synthetic_feature_table(200, rng=0)
    train = tmp_path / "train.csv"
    _write_collection(train, X, y, seeds=np.arange(200) // 10)
    scorer = GraspScorer().fit(X, y, rng=0)
    Xh, yh = synthetic_feature_table(120, rng=5)
    d = scorer.decision_function(Xh)
    sel = np.where(np.arange(120) % 3 == 0, "best", "random")
    held = tmp_path / "held.csv"
    seeds = np.r_[np.full(10, 19), np.arange(110) // 10 + 100]  # one seed shared with training
    _write_collection(held, Xh, yh, seeds=seeds, selection=sel, decision=d)
    out = collect.selection_check(train, held, rng=0)
    assert out["n_train"] == 200 and out["seeds_overlap"] == 1
    assert out["threshold"] == scorer.threshold_ and out["cv_precision"] == scorer.report_.precision
    pred = d >= scorer.threshold_
    for s in ("best", "random"):
        m = sel == s
        assert out[s]["n"] == m.sum() and out[s]["success"] == yh[m].mean()
        assert out[s]["n_predicted"] == (m & pred).sum()
        assert out[s]["success_predicted"] == yh[m & pred].mean()
    # Synthetic features separate the classes: predicted successes succeed more often than all.
    assert out["random"]["success_predicted"] > out["random"]["success"]
    # the scorer can be fitted on some protocol versions only (all rows here are version 1)
    assert collect.selection_check(train, held, rng=0, versions=[1]) == out
    with pytest.raises(InvalidInputError, match="versions: expected some of"):
        collect.selection_check(train, held, versions=[3])
    # Held-out rows need decision values, known selections and the collection columns.
    _write_collection(held, Xh, yh, seeds=seeds, selection=sel)
    with pytest.raises(InvalidInputError, match="heldout_csv: expected finite decision values"):
        collect.selection_check(train, held)
    _write_collection(held, Xh, yh, seeds=seeds, selection="first", decision=d)
    with pytest.raises(InvalidInputError, match=r"selection: expected 'best' or 'random'"):
        collect.selection_check(train, held)
    plain = tmp_path / "plain.csv"
    save_training_csv(plain, X, y)
    with pytest.raises(InvalidInputError, match="train_csv: not a collection CSV, missing"):
        collect.selection_check(plain, held)
