import json
import math

import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.experiments import (
    format_report_markdown,
    run_episodes,
    summarise_episodes,
    wilson_interval,
    write_report,
)
from clothfold.procedure import EpisodeRecord, StepRecord


def test_wilson_known_values():
    # 18/20 (the paper): 0.699-0.972; closed form with z = 1.959964
    lo, hi = wilson_interval(18, 20)
    assert lo == pytest.approx(0.6990, abs=5e-4) and hi == pytest.approx(0.9721, abs=5e-4)
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=5e-4)
    lo, hi = wilson_interval(10, 10)
    assert hi == pytest.approx(1.0) and lo == pytest.approx(0.7225, abs=5e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    # symmetric: k/n and (n-k)/n mirror each other
    a, b = wilson_interval(3, 17)
    c, d = wilson_interval(14, 17)
    assert a == pytest.approx(1 - d) and b == pytest.approx(1 - c)


def test_wilson_rejects_bad_input():
    with pytest.raises(InvalidInputError, match="successes"):
        wilson_interval(5, 3)
    with pytest.raises(InvalidInputError, match="confidence"):
        wilson_interval(1, 3, confidence=1.5)


def _record(success, grasps, failed, robot_time, reason="folded", estimates=(), seed=0):
    steps = [StepRecord("scan", 100.0, 1.0), StepRecord("scan", 140.0, 1.0)]
    return EpisodeRecord(
        success=success,
        reason=reason,
        steps=steps,
        grasps=grasps,
        failed_grasps=failed,
        robot_time=robot_time,
        wall_time=robot_time / 10,
        estimates=list(estimates),
        seed=seed,
        fold_quality={"iou": 0.8} if success else {},
    )


def test_summary_matches_hand_computed_values():
    geo = np.array([[0.0, 0.1, 0.2], [0.1, 0.0, 0.1], [0.2, 0.1, 0.0]])
    recs = [
        _record(True, 4, 1, 600.0, estimates=[{"vertex": 0, "true_vertices": [0]}]),
        _record(True, 2, 0, 300.0, estimates=[{"vertex": 0, "true_vertices": [2, 1]}]),
        _record(False, 6, 3, 900.0, reason="grasp budget exhausted"),
        _record(False, 0, 0, 60.0, reason="pick-up failed"),
    ]
    s = summarise_episodes(recs, geodesics=geo, hit_tolerance=0.05)
    assert s["episodes"] == 4 and s["successes"] == 2 and s["success_rate"] == 0.5
    assert s["grasps_per_run"] == {"mean": 3.0, "median": 3.0, "min": 0.0, "max": 6.0}
    # per-run failed share over runs with grasps: 1/4, 0, 3/6
    assert s["failed_grasp_share"]["mean"] == pytest.approx((0.25 + 0 + 0.5) / 3)
    assert s["failed_grasp_share"]["pooled"] == pytest.approx(4 / 12)
    assert s["robot_time_per_run_s"]["max"] == 900.0
    assert s["scan_time_per_scan_s"]["mean"] == pytest.approx(120.0)
    assert s["failure_reasons"] == {"grasp budget exhausted": 1, "pick-up failed": 1}
    assert s["estimation"]["n"] == 2
    assert s["estimation"]["geodesic_error_m"]["max"] == pytest.approx(0.1)
    assert s["estimation"]["hit_rate"] == 0.5
    assert s["fold_quality"]["iou"]["mean"] == pytest.approx(0.8)
    # dicts from JSON give the same summary
    again = summarise_episodes([json.loads(json.dumps(r.to_dict())) for r in recs], geodesics=geo)
    assert again == s


def test_strict_count_needs_the_fold_check_and_the_truth():
    from clothfold.experiments import strictly_folded

    geo = 0.1 * np.abs(np.subtract.outer(np.arange(4), np.arange(4))).astype(float)

    def run(success, iou, off, left, right):
        r = _record(success, 3, 0, 400.0)
        r.fold_quality = {"iou": iou, "off_table": off} if success else {}
        r.steps.append(
            StepRecord(
                "verify", 4.0, 20.0, {"ok": True, "true_held": {"left": left, "right": right}}
            )
        )
        return r

    good = run(True, 0.72, 0.0, [0], [3])
    cases = [
        (good, True),
        (run(True, 0.55, 0.0, [0], [3]), False),  # IoU below 0.6
        (run(True, 0.72, 0.05, [0], [3]), False),  # 5 % hangs off the table
        (run(True, 0.72, 0.0, [1], [3]), False),  # verified 10 cm off a shoulder
        (run(True, 0.72, 0.0, [3], [0]), True),  # arms the other way round
        (run(False, 0.0, 0.0, [0], [3]), False),  # the fold did not run
    ]
    for rec, want in cases:
        assert strictly_folded(rec, geodesics=geo, shoulders=(0, 3)) is want
    # without the truth only the fold check decides; a record without off_table is not strict
    assert strictly_folded(run(True, 0.72, 0.0, [1], [3])) is True
    old = _record(True, 3, 0, 400.0)  # fold_quality {"iou": 0.8}, no off_table
    assert strictly_folded(old) is False
    s = summarise_episodes([r for r, _ in cases], geodesics=geo, shoulders=(0, 3))
    assert s["successes"] == 5 and s["strict_successes"] == 2
    assert s["strict_success_rate"] == pytest.approx(2 / 6)
    lo, hi = s["strict_wilson95"]
    assert lo < 2 / 6 < hi
    md = format_report_markdown(s)
    assert "Folded, strictly counted: **2 / 6**" in md and "The fold ran in **5 / 6**" in md


def test_verification_scored_against_the_truth():
    # a path 0 - 1 - 2 - 3 (10 cm edges); the shoulders are vertices 0 and 3
    geo = 0.1 * np.abs(np.subtract.outer(np.arange(4), np.arange(4))).astype(float)

    def verify(ok, left, right):
        return StepRecord(
            "verify", 4.0, 20.0, {"ok": ok, "true_held": {"left": left, "right": right}}
        )

    rec = _record(True, 3, 0, 400.0)
    rec.steps += [
        verify(False, [1, 0], [3]),  # truly at the shoulders, failed
        verify(True, [3], [0]),  # truly (arms swapped), passed
        verify(True, [1], [3]),  # left 10 cm off: not truly, passed
        verify(False, [0], [0]),  # both at the same shoulder: not truly
        verify(False, None, [3]),  # left held nothing
        StepRecord("verify", 4.0, 20.0, {"ok": False}),  # no truth recorded
    ]
    v = summarise_episodes([rec], geodesics=geo, shoulders=(0, 3), hit_tolerance=0.05)[
        "verification"
    ]
    assert v == {
        "n": 6,
        "passed": 2,
        "scored": 5,
        "truly_at_shoulders": 2,
        "passed_when_truly": 1,
        "passed_when_not": 1,
        "tolerance_m": 0.05,
    }
    md = format_report_markdown(summarise_episodes([rec], geodesics=geo, shoulders=(0, 3)))
    assert "Verifications (Sec. III-B step 7): 6, passed 2; of the 5 scored" in md
    assert summarise_episodes([rec])["verification"] == {"n": 6, "passed": 2}
    with pytest.raises(InvalidInputError, match="shoulders"):
        summarise_episodes([rec], geodesics=geo, shoulders=(0, 7))
    with pytest.raises(InvalidInputError, match="shoulders: expected 2"):
        summarise_episodes([rec], geodesics=geo, shoulders=(0, 1, 3))


def test_report_files(tmp_path):
    recs = [_record(True, 3, 0, 400.0), _record(False, 5, 5, 800.0, reason="verification failed")]
    s = summarise_episodes(recs)
    md = format_report_markdown(s)
    assert "The fold ran in **1 / 2**" in md and "strictly counted: **0 / 2**" in md
    assert "| Total number of grasps per run | 4.0 | 3 | 5 |" in md
    assert "verification failed: 1" in md
    paths = write_report(s, recs, tmp_path / "out")
    data = json.loads(paths["json"].read_text())
    assert data["summary"]["successes"] == 1 and len(data["episodes"]) == 2
    assert paths["markdown"].read_text() == md


def fake_episode(seed):
    return _record(seed % 2 == 0, seed, 0, 10.0 * seed, seed=seed)


@pytest.mark.parametrize("jobs", [1, 2])
def test_run_episodes_keeps_seed_order(jobs):
    recs = run_episodes(fake_episode, [3, 0, 2, 1], jobs=jobs, progress=False)
    assert [r.seed for r in recs] == [3, 0, 2, 1]
    assert [r.grasps for r in recs] == [3, 0, 2, 1]
    with pytest.raises(InvalidInputError, match="jobs"):
        run_episodes(fake_episode, [0], jobs=0)


def flaky_episode(seed):
    if seed == 2:
        raise RuntimeError("the simulator blew up")
    return fake_episode(seed)


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_episode_keeps_the_others(jobs):
    from clothfold.errors import EpisodesFailed

    got = {}
    with pytest.raises(
        EpisodesFailed, match=r"1 episode\(s\) failed \(seeds 2\); 3 finished"
    ) as exc:
        run_episodes(
            flaky_episode, [3, 2, 0, 1], jobs=jobs, progress=False, on_result=got.__setitem__
        )
    assert sorted(got) == [0, 1, 3] and all(got[s].seed == s for s in got)
    assert list(exc.value.errors) == [2] and "the simulator blew up" in exc.value.errors[2]
    assert "Traceback" in exc.value.errors[2] and exc.value.finished == 3


def test_saved_episode_is_checked_before_it_is_reused(tmp_path):
    from clothfold.experiments import load_saved_episode

    good = {**_record(True, 3, 0, 400.0, seed=1).to_dict(), "config": {"max_grasps": 3}}
    f = tmp_path / "seed_1.json"
    f.write_text(json.dumps(good))
    no_config = {k: v for k, v in good.items() if k != "config"}
    # the record as the run made it: its config is checked, and held once by the report
    assert load_saved_episode(f, 1, {"max_grasps": 3}) == no_config
    with pytest.raises(InvalidInputError, match=r"seed_1.json: .* differs in \['max_grasps'\]"):
        load_saved_episode(f, 1, {"max_grasps": 4})
    f.write_text(json.dumps(no_config))
    with pytest.raises(InvalidInputError, match="without a stored configuration"):
        load_saved_episode(f, 1, {"max_grasps": 3})
    # not a record of this seed: set aside (kept) and to be run again
    for text in (
        "{}",
        "null",
        "[]",
        '{"seed": 1, "gras',
        json.dumps({**good, "seed": 7}),
        json.dumps({**good, "grasps": "3"}),
        "\x00\xff",
    ):
        f.write_text(text, encoding="latin-1")
        assert load_saved_episode(f, 1, {"max_grasps": 3}) is None
        assert (
            not f.exists()
            and (tmp_path / "seed_1.json.invalid").read_text(encoding="latin-1") == text
        )


def test_summary_of_nothing():
    s = summarise_episodes([])
    assert s["episodes"] == 0 and s["success_rate"] is None
    assert math.isclose(s["success_wilson95"][1], 1.0)


def _grid(w, h, n=20, z=0.75, angle=0.0, shift=(0.0, 0.0)):
    xs, ys = np.meshgrid(np.linspace(-w / 2, w / 2, n), np.linspace(-h / 2, h / 2, n))
    P = np.c_[xs.ravel(), ys.ravel()]
    c, s = np.cos(angle), np.sin(angle)
    P = P @ np.array([[c, s], [-s, c]]) + shift
    idx = np.arange(n * n).reshape(n, n)
    a, b, cc, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    F = np.r_[np.c_[a.ravel(), b.ravel(), d.ravel()], np.c_[a.ravel(), d.ravel(), cc.ravel()]]
    return np.c_[P, np.full(len(P), z)], F


def test_fold_quality_counts_overlapping_layers_once():
    """A folded shirt is layers over layers: two coincident sheets score as one (the union).

    OpenCV's fillPoly over a list of polygons is even-odd: drawn in one call, the overlap of two
    layers came out empty and a two-layer fold scored about 0.
    """
    from clothfold.experiments import fold_quality

    V, F = _grid(0.5, 0.37)
    one = fold_quality(V, F, table_height=0.75, outline_size=(0.5, 0.37))
    V2 = np.r_[V, V + np.array([0.0, 0.0, 0.01])]  # a second layer 1 cm above the first
    F2 = np.r_[F, F + len(V)]
    two = fold_quality(V2, F2, table_height=0.75, outline_size=(0.5, 0.37))
    assert two["iou"] == pytest.approx(one["iou"], abs=1e-9) and two["iou"] > 0.95
    assert two["area"] == pytest.approx(one["area"], abs=1e-9)
    # half of the second layer shifted by a quarter: the union grows by that much, no less
    V3 = np.r_[V, V + np.array([0.125, 0.0, 0.01])]
    three = fold_quality(V3, F2, table_height=0.75, outline_size=(0.5, 0.37))
    assert three["area"] == pytest.approx(one["area"] * 1.25, rel=0.03)


def test_fold_outline_fit_is_the_cloths_rectangle():
    from clothfold.experiments import fold_outline_fit

    # a 0.5 x 0.37 sheet turned by 0.7 rad and moved: the fit is its own corners
    V, F = _grid(0.5, 0.37, angle=0.7, shift=(0.3, -0.2))
    fit = fold_outline_fit(V, F, table_height=0.75, outline_size=(0.5, 0.37))
    assert fit is not None and fit.shape == (4, 2)
    corners = V[[0, 19, 399, 380], :2]
    # each fitted corner is one of the sheet's corners (within two pixels)
    d = np.linalg.norm(fit[:, None] - corners[None], axis=2)
    assert d.min(axis=1).max() < 0.01
    assert np.mean(fit, axis=0) == pytest.approx(V[:, :2].mean(axis=0), abs=0.005)
    # nothing on the table: no fit
    V4, _ = _grid(0.5, 0.37, z=1.2)
    assert fold_outline_fit(V4, F, table_height=0.75, outline_size=(0.5, 0.37)) is None


def test_fold_top_view_draws_the_fitted_outline(tmp_path):
    pytest.importorskip("matplotlib")
    from clothfold.experiments import fold_outline_fit, fold_top_view

    V, F = _grid(0.5, 0.37, angle=0.3)
    out = tmp_path / "top.png"
    fig = fold_top_view(V, F, table_height=0.75, outline_size=(0.5, 0.37), path=out, title="t")
    assert out.stat().st_size > 1000
    (line,) = [ln for ln in fig.axes[0].lines if ln.get_label() == "ideal folded outline"]
    fit = fold_outline_fit(V, F, table_height=0.75, outline_size=(0.5, 0.37))
    np.testing.assert_allclose(np.c_[line.get_xdata(), line.get_ydata()][:4], fit)
    # every triangle is drawn
    assert len(fig.axes[0].collections[0].get_paths()) == len(F)


def test_fold_quality_known_answers():
    from clothfold.experiments import fold_quality

    V, F = _grid(0.5, 0.37)
    q = fold_quality(V, F, table_height=0.75, outline_size=(0.5, 0.37))
    assert q["iou"] > 0.95 and q["coverage"] > 0.97
    assert q["area"] == pytest.approx(0.5 * 0.37, rel=0.05)
    # where and how it lies does not matter
    V2, _ = _grid(0.5, 0.37, angle=0.7, shift=(0.3, -0.2))
    q2 = fold_quality(V2, F, table_height=0.75, outline_size=(0.5, 0.37))
    assert q2["iou"] == pytest.approx(q["iou"], abs=0.03)
    # half the outline covered: coverage and IoU about 0.5
    V3, _ = _grid(0.25, 0.37)
    q3 = fold_quality(V3, F, table_height=0.75, outline_size=(0.5, 0.37))
    assert q3["coverage"] == pytest.approx(0.5, abs=0.05) and q3["iou"] == pytest.approx(
        0.5, abs=0.05
    )
    # cloth in the air is not on the table
    V4, _ = _grid(0.5, 0.37, z=1.2)
    assert fold_quality(V4, F, table_height=0.75, outline_size=(0.5, 0.37))["iou"] == 0.0
    with pytest.raises(InvalidInputError, match="outline_size"):
        fold_quality(V, F, table_height=0.75, outline_size=(0.5, -1))
    with pytest.raises(InvalidInputError, match="faces"):
        fold_quality(V, F + 10_000, table_height=0.75, outline_size=(0.5, 0.37))
    # a mask too fine to allocate is refused, down to denormal pixel sizes (no overflow)
    for res in (1e-7, 2.225073858507e-311, 5e-324):
        with pytest.raises(InvalidInputError, match=r"resolution: .* too fine"):
            fold_quality(V, F, table_height=0.75, outline_size=(0.5, 0.37), resolution=res)


def test_report_stores_the_config_and_a_refusal_names_the_differing_leaves(tmp_path):
    from clothfold.experiments import load_saved_episode

    recs = [EpisodeRecord(success=True, reason="folded", grasps=2, seed=0)]
    config = {"sim": {"scene": {"timestep": 0.005}}, "procedure": {"max_grasps": 3}}
    write_report(summarise_episodes(recs), recs, tmp_path, config=config)
    report = json.loads((tmp_path / "report.json").read_text())
    assert list(report) == ["summary", "config", "episodes"] and report["config"] == config
    with pytest.raises(InvalidInputError, match="config: expected a mapping or None, got list"):
        write_report(summarise_episodes(recs), recs, tmp_path, config=[1])
    f = tmp_path / "seed_0.json"
    f.write_text(json.dumps({**recs[0].to_dict(), "config": config}))
    other = {"sim": {"scene": {"timestep": 0.001}}, "procedure": {"max_grasps": 3, "n_views": 4}}
    with pytest.raises(InvalidInputError) as exc:
        load_saved_episode(f, 0, other)
    text = str(exc.value)
    assert "differs in ['procedure', 'sim']" in text
    assert "procedure.n_views: '<missing>' in the record, 4 now" in text
    assert "sim.scene.timestep: 0.005 in the record, 0.001 now" in text


def test_run_episodes_fold_view_writes_the_picture(tmp_path):
    pytest.importorskip("matplotlib")
    from types import SimpleNamespace

    from clothfold.sim.episode import _write_fold_view

    V, F = _grid(0.508, 0.3685, z=0.56)
    robot = SimpleNamespace(config=SimpleNamespace(table_top=0.55))
    out = tmp_path / "views" / "seed_3.png"
    _write_fold_view(V, F, robot, "M", 3, out)  # an ideal fold: the picture, its IoU in the title
    assert out.stat().st_size > 1000


def test_grasp_aims_score_successful_grasps_against_the_truly_held_vertices_by_location():
    # a path of 5 vertices, 0.06 m apart
    geo = 0.06 * np.abs(np.subtract.outer(np.arange(5), np.arange(5))).astype(float)

    def plan(located, reachable=True):
        return StepRecord("plan", 1.0, 0.1, {"reachable": reachable, "located": located})

    def grasp(vertex, held, success=True):
        info = {"vertex": vertex, "success": success}
        if held is not None:
            info["truth"] = {"held_vertices": held}
        return StepRecord("grasp", 5.0, 0.1, info)

    rec = _record(True, 5, 1, 600.0)
    rec.steps += [
        plan("seen"), grasp(0, [0, 1]),  # 0 m
        plan("cloud"), grasp(0, [3]),  # 0.18 m: far
        plan("lost", reachable=False), grasp(1, [2]),  # 0.06 m, still "cloud" (lost had no pose)
        plan("seen"), grasp(2, [], success=True),  # held nothing recorded: not scored
        plan("seen"), grasp(2, None, success=False),  # failed: not scored
        plan("seen"), grasp(4, [4]),  # 0 m
    ]  # fmt: skip
    s = summarise_episodes([rec], geodesics=geo, hit_tolerance=0.05)
    a = s["grasp_aims"]
    assert a["n"] == 4 and a["far"] == 1 and a["within_tolerance"] == pytest.approx(0.5)
    assert a["by_located"]["seen"]["n"] == 2 and a["by_located"]["seen"]["far"] == 0
    assert a["by_located"]["cloud"]["n"] == 2 and a["by_located"]["cloud"]["far"] == 1
    assert a["by_located"]["cloud"]["geodesic_error_m"]["median"] == pytest.approx(0.12)
    md = format_report_markdown(s)
    assert "more than 10 cm away: 1 (by how the point was located: cloud 1 of 2, seen 0 of 2)" in md
    # without geodesics nothing is scored; a vertex outside the table is refused by name
    assert summarise_episodes([rec])["grasp_aims"]["n"] == 0
    rec.steps.append(grasp(9, [0]))
    with pytest.raises(InvalidInputError, match=r"steps\[\d+\]\.info\.vertex"):
        summarise_episodes([rec], geodesics=geo)
