import numpy as np
import pytest

from clothfold.errors import ClothfoldError, InvalidInputError
from clothfold.grasping import (
    FEATURE_NAMES,
    PAPER_OPERATING_POINT,
    GraspPose,
    GraspScorer,
    ScorerReport,
    evaluate_scorer,
    grasp_features,
    hairpin_fold_cloud,
    load_training_csv,
    plot_roc,
    sample_grasp_poses,
    save_training_csv,
    synthetic_feature_table,
)


@pytest.fixture(scope="module")
def separable():
    return synthetic_feature_table(300, informative=True, separation=5.0, rng=0)


@pytest.fixture(scope="module")
def separable_report(separable):
    return evaluate_scorer(*separable, rng=1)


def test_separable_set_high_f_measure(separable_report):
    r = separable_report
    assert isinstance(r, ScorerReport) and r.n_splits == 10 and r.n_samples == 300
    assert r.f_measure >= 0.9 and r.auc >= 0.95
    assert r.fpr[0] == 0 and r.tpr[-1] == 1 and np.all(np.diff(r.fpr) >= 0)
    assert r.decision.shape == (300,)


def test_noise_set_is_at_chance():
    X, y = synthetic_feature_table(400, informative=False, rng=3)
    r = evaluate_scorer(X, y, rng=4)
    assert 0.4 <= r.auc <= 0.6


def test_operating_point_maximises_out_of_fold_f(separable_report):
    r = separable_report
    best = 0.0
    for t in np.unique(r.decision):
        pred = r.decision >= t
        tp = np.sum(pred & (r.y == 1))
        if tp == 0:
            continue
        p, rec = tp / pred.sum(), tp / r.y.sum()
        best = max(best, 2 * p * rec / (p + rec))
    assert r.f_measure == pytest.approx(best)
    pred = r.decision >= r.threshold
    tp = np.sum(pred & (r.y == 1))
    assert r.precision == pytest.approx(tp / pred.sum())
    assert r.recall == pytest.approx(tp / r.y.sum())
    assert r.operating_fpr == pytest.approx(np.sum(pred & (r.y == 0)) / np.sum(r.y == 0))


def test_figures_at_another_success_share(separable_report):
    r = separable_report
    # at the data's own share the ROC-based figures are the report's operating point
    own = r.at_positive_share(r.positive_share)
    assert own["f_measure"] == pytest.approx(r.f_measure)
    assert own["precision"] == pytest.approx(r.precision)
    assert own["recall"] == pytest.approx(r.recall)
    # precision at share pi, by reweighting the counts of the negatives
    pi = 0.3
    at = r.at_positive_share(pi)
    pred = r.decision >= at["threshold"]
    tp, fp = np.sum(pred & (r.y == 1)), np.sum(pred & (r.y == 0))
    w = (1 - pi) / pi * r.n_positive / (r.n_samples - r.n_positive)
    assert at["precision"] == pytest.approx(tp / (tp + w * fp))
    assert at["recall"] == pytest.approx(tp / r.n_positive)
    assert at["f_all_positive"] == pytest.approx(2 * pi / (1 + pi))
    for bad in (0.0, 1.0, -0.5, float("nan"), [0.5, 0.5]):
        with pytest.raises(InvalidInputError, match="share"):
            r.at_positive_share(bad)


def test_uninformative_scorer_is_at_the_all_positive_f_at_any_share():
    X, y = synthetic_feature_table(400, informative=False, rng=3)
    r = evaluate_scorer(X, y, rng=4)
    for pi in (0.3, 0.56, 0.8):
        at = r.at_positive_share(pi)
        assert at["f_measure"] == pytest.approx(at["f_all_positive"], abs=0.06)


def test_training_data_versions(tmp_path, separable):
    X, y = separable
    path = tmp_path / "train.csv"
    version = np.where(np.arange(len(y)) < 100, 2, 3)
    save_training_csv(path, X, y, {"version": version, "seed": np.arange(len(y))})
    data = load_training_csv(path)
    v3 = data.with_versions([3])
    assert v3.y.size == 200 and np.all(v3.extra["version"] == 3)
    np.testing.assert_array_equal(v3.X, X[100:])
    np.testing.assert_array_equal(v3.extra["seed"], np.arange(100, 300))
    assert data.with_versions([2, 3]).y.size == 300
    a = GraspScorer.from_csv(path, rng=0, versions=[3])
    b = GraspScorer().fit(X[100:], y[100:], rng=0)
    np.testing.assert_array_equal(a.decision_function(X[:20]), b.decision_function(X[:20]))
    with pytest.raises(InvalidInputError, match="versions: expected some of"):
        data.with_versions([7])
    with pytest.raises(InvalidInputError, match="mask: expected shape"):
        data.subset(np.ones(5, bool))
    save_training_csv(path, X, y)  # no version column
    with pytest.raises(InvalidInputError, match="no numeric 'version' column"):
        load_training_csv(path).with_versions([3])


def test_same_rng_same_report(separable):
    a = evaluate_scorer(*separable, rng=7, n_splits=5)
    b = evaluate_scorer(*separable, rng=7, n_splits=5)
    np.testing.assert_array_equal(a.decision, b.decision)
    assert a.threshold == b.threshold and a.seed == b.seed


def test_scorer_fit_predict_threshold(separable):
    X, y = separable
    s = GraspScorer().fit(X, y, rng=0)
    assert s.report_ is not None and s.threshold_ == s.report_.threshold
    d = s.decision_function(X)
    assert d.shape == (300,)
    np.testing.assert_array_equal(s.predict(X), d >= s.threshold_)
    assert np.mean(s.predict(X) == (y == 1)) > 0.95
    fixed = GraspScorer(threshold=0.25).fit(X, y)
    assert fixed.threshold_ == 0.25 and fixed.report_ is None
    np.testing.assert_allclose(fixed.decision_function(X), d)  # threshold does not change the SVM


def test_score_poses_ranks_by_decision_value(separable):
    fold = hairpin_fold_cloud()
    search = sample_grasp_poses(fold.points, fold.normals, fold.grasp_point, rng=0, max_samples=64)
    scorer = GraspScorer().fit(*separable, rng=0)
    ranked = scorer.score_poses(fold.points, fold.normals, search.poses)
    assert len(ranked) == len(search.poses) > 1
    scores = [p.score for p in ranked]
    assert scores == sorted(scores, reverse=True)
    X = grasp_features(fold.points, fold.normals, search.poses)
    np.testing.assert_allclose(sorted(scores), np.sort(scorer.decision_function(X)))
    assert all(isinstance(p, GraspPose) for p in ranked)
    assert scorer.score_poses(fold.points, fold.normals, []) == []


def test_csv_round_trip_and_refit(tmp_path, separable):
    X, y = separable
    path = tmp_path / "train.csv"
    seeds = np.arange(len(y))
    save_training_csv(path, X, y, {"seed": seeds, "version": "0.1.0"})
    header = path.read_text().splitlines()[0].split(",")
    assert header == [*FEATURE_NAMES, "label", "seed", "version"]
    data = load_training_csv(path)
    np.testing.assert_array_equal(data.X, X)  # repr() of floats round-trips exactly
    np.testing.assert_array_equal(data.y, y)
    np.testing.assert_array_equal(data.extra["seed"], seeds)
    assert data.extra["version"].tolist() == ["0.1.0"] * len(y)
    a = GraspScorer.from_csv(path, rng=0)
    b = GraspScorer().fit(X, y, rng=0)
    np.testing.assert_array_equal(a.decision_function(X[:20]), b.decision_function(X[:20]))
    assert a.threshold_ == b.threshold_


def test_csv_errors(tmp_path, separable):
    X, y = separable
    bad = tmp_path / "bad.csv"
    bad.write_text("space_points,label\n1,0\n")
    with pytest.raises(InvalidInputError, match="missing column"):
        load_training_csv(bad)
    with pytest.raises(InvalidInputError, match="cannot read"):
        load_training_csv(tmp_path / "nope.csv")
    with pytest.raises(InvalidInputError, match="reserved column name"):
        save_training_csv(tmp_path / "x.csv", X, y, {"label": y})
    with pytest.raises(InvalidInputError, match=r"extra_columns\['seed'\]: expected shape"):
        save_training_csv(tmp_path / "x.csv", X, y, {"seed": [1, 2]})


def test_scorer_bad_inputs(separable):
    X, y = separable
    with pytest.raises(InvalidInputError, match=r"X: expected shape \(N, 7\), got \(300, 6\)"):
        GraspScorer().fit(X[:, :6], y)
    with pytest.raises(InvalidInputError, match="X: contains 1 NaN"):
        Xn = X.copy()
        Xn[0, 0] = np.nan
        evaluate_scorer(Xn, y)
    with pytest.raises(InvalidInputError, match="y: expected labels 0 or 1, got 2"):
        evaluate_scorer(X, np.where(y == 1, 2, 0))
    with pytest.raises(InvalidInputError, match=r"y: expected shape \(300,\)"):
        evaluate_scorer(X, y[:-1])
    with pytest.raises(InvalidInputError, match="at least n_splits=10 samples of each class"):
        evaluate_scorer(X[:12], np.r_[np.ones(3), np.zeros(9)])
    with pytest.raises(InvalidInputError, match="X: expected at least 1 row"):
        evaluate_scorer(np.zeros((0, 7)), np.zeros(0))
    with pytest.raises(InvalidInputError, match="expected both classes"):
        GraspScorer().fit(X, np.ones(300))
    with pytest.raises(InvalidInputError, match="gamma"):
        GraspScorer(gamma="wide")
    with pytest.raises(ClothfoldError, match="fit"):
        GraspScorer().decision_function(X)


def test_plot_roc(tmp_path, separable_report):
    pytest.importorskip("matplotlib")
    out = tmp_path / "roc.png"
    ax = plot_roc(separable_report, out)
    assert out.stat().st_size > 1000
    xs = [tuple(line.get_xdata()) for line in ax.get_lines()]
    assert (PAPER_OPERATING_POINT["fpr"],) in xs
    assert PAPER_OPERATING_POINT["fpr"] == pytest.approx(0.309, abs=0.002)
    ax2 = plot_roc(separable_report, paper_point=False)
    assert len(ax2.get_lines()) == len(ax.get_lines()) - 1
    with pytest.raises(InvalidInputError, match="report"):
        plot_roc({"auc": 1.0})


# --- the shipped data and the default scorer -------------------------------------------------


def test_shipped_grasp_data_and_default_scorer():
    from clothfold.grasping import default_scorer, grasp_data_path

    path = grasp_data_path()
    data = load_training_csv(path)
    assert data.X.shape == (len(data.y), len(FEATURE_NAMES)) and np.all(np.isfinite(data.X))
    assert set(np.unique(data.y)) == {0, 1}
    # one collection protocol, the packaged shirt; the sensed label agrees with the truth
    assert set(data.extra["version"].tolist()) == {4.0}  # COLLECTION_VERSION: the pinch model
    assert set(data.extra["grasp_model"].tolist()) == {"pads"}
    assert set(data.extra["mesh_vertices"].tolist()) == {525.0}
    assert np.mean(data.y == data.extra["true_success"]) >= 0.95
    scorer = default_scorer()
    assert default_scorer() is scorer  # fitted once per process
    ref = GraspScorer.from_csv(path, rng=0)
    np.testing.assert_array_equal(scorer.decision_function(data.X), ref.decision_function(data.X))
    assert scorer.threshold_ == ref.threshold_


def test_shipped_data_ranks_grasps():
    from clothfold.grasping import grasp_data_path

    data = load_training_csv(grasp_data_path())
    assert data.y.size >= 500  # issue 17: at least 500 attempts with the pinch model
    share = float(data.y.mean())
    assert 0.45 <= share <= 0.70  # the pinch model: the paper's range (56 %)
    r = evaluate_scorer(data.X, data.y, rng=0)  # the paper's protocol: stratified 10-fold CV
    # docs/grasp-scorer.md: AUC 0.81, precision 0.14 above the success share, F 0.78 (the paper:
    # 0.77) where "every grasp succeeds" has F 0.69; at the paper's 56 % share the best F is 0.79.
    assert r.auc >= 0.75
    assert r.f_measure >= PAPER_OPERATING_POINT["f_measure"]
    assert r.precision >= share + 0.10
    assert r.f_measure >= 2 * share / (1 + share) + 0.05
    paper = PAPER_OPERATING_POINT["n_positive"] / PAPER_OPERATING_POINT["n_samples"]
    assert r.at_positive_share(paper)["f_measure"] >= PAPER_OPERATING_POINT["f_measure"]


def test_csv_with_a_utf8_bom_is_read(tmp_path, separable):
    X, y = separable
    path = tmp_path / "train.csv"
    save_training_csv(path, X, y)
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())  # as Excel saves "CSV UTF-8"
    data = load_training_csv(bom)
    np.testing.assert_array_equal(data.X, X)
    np.testing.assert_array_equal(data.y, y)
    assert data.extra == {}


@pytest.mark.parametrize(
    "content",
    [b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", b"space_points,label\n1,\x000\n", b"\xff\xfe\x00a"],
    ids=["png", "nul", "utf16"],
)
def test_binary_or_undecodable_csv_names_the_file(tmp_path, content):
    path = tmp_path / "grasps.csv"
    path.write_bytes(content)
    with pytest.raises(InvalidInputError, match=r"path: .*grasps\.csv.* is not a UTF-8 text CSV"):
        load_training_csv(path)


def test_evaluate_scorer_compares_feature_sets():
    # Noise features plus one informative extra column: cross-validation takes any columns
    # (e.g. the paper's seven plus pad_cover), and the extra column shows in the AUC.
    rng = np.random.default_rng(11)
    y = (rng.random(400) < 0.5).astype(int)
    X = rng.normal(size=(400, 7))
    extra = y + 0.3 * rng.normal(size=400)
    base = evaluate_scorer(X, y, rng=3)
    more = evaluate_scorer(np.column_stack([X, extra]), y, rng=3)
    assert 0.35 < base.auc < 0.65 and more.auc > 0.9
    with pytest.raises(InvalidInputError, match="X: expected shape"):
        evaluate_scorer(np.zeros(10), np.zeros(10))
