"""SVM grasp score function, its evaluation and its training data (paper Sec. VI-C, VII-A).

The paper trains a support vector machine with a Gaussian kernel (LIBSVM, ref. [17]) on the
features of :mod:`clothfold.grasping.features`, evaluates it with 10-fold cross-validation (ROC
curve, Fig. 4), chooses an operating point (precision 76 %, recall 78 %, F-measure 77 % on 487
grasps, 271 successful) and ranks the valid poses of a grasp point by the decision value.

Here:

* the model is ``Pipeline([StandardScaler(), SVC(kernel="rbf", class_weight="balanced")])`` (the
  scaler inside the pipeline, so cross-validation does not leak; class weights balance the
  success / failure counts — an extension to the paper);
* :func:`evaluate_scorer` reproduces the protocol: stratified 10-fold cross-validation
  (``StratifiedKFold(shuffle=True)``), out-of-fold decision values
  (``cross_val_predict(method="decision_function")``), ROC / AUC, and the operating point;
* **operating-point rule:** the threshold on the decision value that maximises the F-measure of
  the successful class on the out-of-fold decision values (the paper reports its chosen point by
  F-measure); it is stored with the model as :attr:`GraspScorer.threshold_`;
* persistence: the training data as CSV is the canonical artifact (columns
  :data:`~clothfold.grasping.FEATURE_NAMES`, ``label`` and optional metadata);
  :meth:`GraspScorer.from_csv` refits from it. No pickles;
* :func:`default_scorer` is the scorer the folding procedure uses unless told otherwise: fitted,
  on first use, from the grasp attempts collected in the simulator and shipped with the package
  (:func:`grasp_data_path`, written by ``clothfold collect-grasps``; Sec. VII-A).
"""

from __future__ import annotations

import csv
import functools
import io
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._resources import data_dirs
from clothfold._validation import as_array, as_int, as_mask, as_points, as_rng, check_positive
from clothfold.errors import ClothfoldError, InvalidInputError
from clothfold.interface import PoseLike

from .features import FEATURE_NAMES, grasp_features
from .gripper import GraspPose, GripperModel

__all__ = [
    "PAPER_OPERATING_POINT",
    "ScorerReport",
    "GraspScorer",
    "TrainingData",
    "evaluate_scorer",
    "save_training_csv",
    "load_training_csv",
    "plot_roc",
    "GRASP_DATA_FILENAME",
    "grasp_data_path",
    "default_scorer",
]

GRASP_DATA_FILENAME = "grasp_attempts.csv"
"""File name of the shipped simulator grasp attempts (package data / the repository's ``data/``)."""

PAPER_OPERATING_POINT: dict[str, float] = {
    "precision": 0.76,
    "recall": 0.78,
    "f_measure": 0.77,
    "n_samples": 487,
    "n_positive": 271,
    # Derived, not printed in the paper: TP = 0.78 * 271, FP = TP * (1 / 0.76 - 1), FPR = FP / 216.
    "fpr": 0.78 * 271 * (1 / 0.76 - 1) / 216,
    "tpr": 0.78,
}
"""The paper's operating point (Sec. VII-A); ``fpr`` ≈ 0.31 is derived from its counts."""


def _check_xy(
    X: ArrayLike, y: ArrayLike, *, n_features: int | None = len(FEATURE_NAMES)
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    if n_features is None:  # any number of feature columns (a comparison with extra features)
        Xa = as_array(X, "X", (None, None), min_len=1)
        if Xa.shape[1] < 1:
            raise InvalidInputError(f"X: expected at least one feature column, got {Xa.shape}")
    else:
        Xa = as_points(X, "X", dim=n_features, min_len=1)
    ya_raw = np.asarray(y)
    if ya_raw.ndim != 1 or ya_raw.shape[0] != Xa.shape[0]:
        raise InvalidInputError(
            f"y: expected shape ({Xa.shape[0]},) like X's rows, got {tuple(ya_raw.shape)}"
        )
    if ya_raw.dtype.kind == "b":
        ya = ya_raw.astype(np.int64)
    else:
        ya = as_array(ya_raw, "y", (None,), dtype=np.int64)
    bad = ~np.isin(ya, [0, 1])
    if np.any(bad):
        raise InvalidInputError(f"y: expected labels 0 or 1, got {int(ya[bad][0])}")
    return Xa, ya


def _check_classes(y: NDArray[np.int64], n_splits: int) -> None:
    n_pos = int(y.sum())
    n_neg = int(y.size - n_pos)
    if min(n_pos, n_neg) < n_splits:
        raise InvalidInputError(
            f"y: expected at least n_splits={n_splits} samples of each class, "
            f"got {n_pos} positive and {n_neg} negative"
        )


def _make_pipeline(C: float, gamma: float | str) -> Any:
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    return Pipeline(
        [
            ("scale", StandardScaler()),
            ("svc", SVC(kernel="rbf", C=C, gamma=gamma, class_weight="balanced")),
        ]
    )


def _check_gamma(gamma: float | str) -> float | str:
    if isinstance(gamma, str):
        if gamma not in ("scale", "auto"):
            raise InvalidInputError(
                f"gamma: expected 'scale', 'auto' or a float > 0, got {gamma!r}"
            )
        return gamma
    return check_positive(gamma, "gamma")


def _f_max_threshold(
    y: NDArray[np.int64], d: NDArray[np.float64]
) -> tuple[float, float, float, float]:
    """(threshold, precision, recall, F) maximising F of class 1 over thresholds on ``d``."""
    order = np.argsort(-d, kind="stable")
    ds, ys = d[order], y[order]
    tp = np.cumsum(ys)
    fp = np.cumsum(1 - ys)
    last = np.r_[np.flatnonzero(np.diff(ds) != 0), ds.size - 1]  # distinct thresholds
    tp, fp, thr = tp[last], fp[last], ds[last]
    precision = tp / (tp + fp)
    recall = tp / max(int(y.sum()), 1)
    f = np.where(tp > 0, 2 * precision * recall / np.maximum(precision + recall, 1e-300), 0.0)
    i = int(np.argmax(f))
    return float(thr[i]), float(precision[i]), float(recall[i]), float(f[i])


@dataclass(frozen=True, eq=False)
class ScorerReport:
    """Cross-validated evaluation of the grasp score function (paper Sec. VII-A, Fig. 4)."""

    fpr: NDArray[np.float64]
    """(T,) false-positive rates of the ROC curve."""
    tpr: NDArray[np.float64]
    """(T,) true-positive rates (recall)."""
    roc_thresholds: NDArray[np.float64]
    """(T,) decision thresholds of the ROC points."""
    auc: float
    """Area under the ROC curve."""
    decision: NDArray[np.float64]
    """(n,) out-of-fold decision values."""
    y: NDArray[np.int64]
    """(n,) labels."""
    threshold: float
    """The operating point: decision threshold maximising the out-of-fold F-measure."""
    precision: float
    """Precision at the operating point."""
    recall: float
    """Recall (TPR) at the operating point."""
    f_measure: float
    """F-measure (harmonic mean of precision and recall) at the operating point."""
    operating_fpr: float
    """False-positive rate at the operating point."""
    n_splits: int
    """Folds of the stratified cross-validation."""
    seed: int
    """``random_state`` of the fold shuffling (drawn from ``rng``)."""

    @property
    def n_samples(self) -> int:
        """Number of labelled grasps."""
        return int(self.y.size)

    @property
    def n_positive(self) -> int:
        """Number of successful grasps."""
        return int(self.y.sum())

    @property
    def positive_share(self) -> float:
        """Share of successful grasps in the evaluated data."""
        return self.n_positive / self.n_samples

    def at_positive_share(self, share: float) -> dict[str, float]:
        """The max-F operating point were successes ``share`` of the grasps (same ROC curve).

        Precision depends on how common successes are; the ROC curve does not. With the curve's
        true- and false-positive rates, precision at a success share ``π`` is
        ``π·TPR / (π·TPR + (1 − π)·FPR)``, so data collected where grasps succeed more (or less)
        often than on the paper's robot (271 of 487, 56 %) can be compared with its figures at
        its share. An extension to the paper's protocol.

        Parameters
        ----------
        share : float
            Success share in (0, 1), e.g. ``PAPER_OPERATING_POINT["n_positive"] /
            PAPER_OPERATING_POINT["n_samples"]``.

        Returns
        -------
        dict
            ``positive_share``, ``threshold``, ``precision``, ``recall``, ``f_measure`` (the ROC
            point of maximal F at that share) and ``f_all_positive`` (F of predicting every grasp
            successful, ``2π / (1 + π)``: what a scorer without information reaches).

        Raises
        ------
        InvalidInputError
            If ``share`` is not a number in (0, 1).
        """
        pi = float(as_array(share, "share", shape=()))
        if not 0.0 < pi < 1.0:
            raise InvalidInputError(f"share: expected a success share in (0, 1), got {pi}")
        tp, fp = pi * self.tpr, (1.0 - pi) * self.fpr
        with np.errstate(invalid="ignore", divide="ignore"):
            precision = np.where(tp > 0, tp / (tp + fp), 0.0)
            f = np.where(tp > 0, 2 * precision * self.tpr / (precision + self.tpr), 0.0)
        i = int(np.argmax(f))
        return {
            "positive_share": pi,
            "threshold": float(self.roc_thresholds[i]),
            "precision": float(precision[i]),
            "recall": float(self.tpr[i]),
            "f_measure": float(f[i]),
            "f_all_positive": 2 * pi / (1 + pi),
        }

    def summary(self) -> dict[str, float]:
        """The scalar figures as a JSON-friendly dict."""
        return {
            "n_samples": self.n_samples,
            "n_positive": self.n_positive,
            "n_splits": self.n_splits,
            "auc": self.auc,
            "threshold": self.threshold,
            "precision": self.precision,
            "recall": self.recall,
            "f_measure": self.f_measure,
            "operating_fpr": self.operating_fpr,
        }


def evaluate_scorer(
    X: ArrayLike,
    y: ArrayLike,
    *,
    n_splits: int = 10,
    rng: np.random.Generator | int | None = None,
    C: float = 1.0,
    gamma: float | str = "scale",
) -> ScorerReport:
    """Stratified k-fold cross-validation of the SVM score function (paper Sec. VII-A).

    Parameters
    ----------
    X : (n, F) array_like of float
        Features in :data:`~clothfold.grasping.FEATURE_NAMES` order (what :class:`GraspScorer`
        learns), or any columns to compare feature sets (e.g. with
        :func:`~clothfold.grasping.pad_cover` added).
    y : (n,) array_like of int or bool
        1 = successful grasp, 0 = failed; each class needs at least ``n_splits`` samples.
    n_splits : int
        Folds (the paper: 10).
    rng : numpy.random.Generator or int or None
        Shuffles the folds; the same seed gives the same report.
    C, gamma : float, float or str
        SVM regularisation and RBF width (scikit-learn's meaning).

    Returns
    -------
    ScorerReport
        ROC curve, AUC, out-of-fold decision values and the operating point (max F-measure).
    """
    from sklearn.metrics import roc_auc_score, roc_curve
    from sklearn.model_selection import StratifiedKFold, cross_val_predict

    Xa, ya = _check_xy(X, y, n_features=None)
    n_splits = as_int(n_splits, "n_splits", min=2)
    _check_classes(ya, n_splits)
    Cv = check_positive(C, "C")
    gm = _check_gamma(gamma)
    seed = int(as_rng(rng).integers(2**31 - 1))
    cv = StratifiedKFold(n_splits=n_splits, shuffle=True, random_state=seed)
    d = cross_val_predict(_make_pipeline(Cv, gm), Xa, ya, cv=cv, method="decision_function")
    d = np.asarray(d, dtype=np.float64)
    fpr, tpr, thr = roc_curve(ya, d, drop_intermediate=False)  # every threshold: exact max-F
    auc = float(roc_auc_score(ya, d))
    t, p, r, f = _f_max_threshold(ya, d)
    pred = d >= t
    n_neg = int((ya == 0).sum())
    op_fpr = float(np.count_nonzero(pred & (ya == 0)) / n_neg)
    return ScorerReport(
        fpr=np.asarray(fpr, dtype=np.float64),
        tpr=np.asarray(tpr, dtype=np.float64),
        roc_thresholds=np.asarray(thr, dtype=np.float64),
        auc=auc,
        decision=d,
        y=ya,
        threshold=t,
        precision=p,
        recall=r,
        f_measure=f,
        operating_fpr=op_fpr,
        n_splits=n_splits,
        seed=seed,
    )


class GraspScorer:
    """The grasp score function: standardised features → RBF SVM decision value (Sec. VI-C).

    Parameters
    ----------
    C, gamma : float, float or str
        SVM regularisation and RBF kernel width.
    threshold : float or None
        Fixed operating point on the decision value; ``None`` chooses it in :meth:`fit` from
        out-of-fold decision values (max F-measure, see :func:`evaluate_scorer`), or 0 when a
        class has fewer than 2 samples.
    n_splits : int
        Folds used to choose the threshold (fewer when a class is smaller).

    Attributes
    ----------
    threshold_ : float
        The operating point after :meth:`fit`.
    report_ : ScorerReport or None
        The cross-validation that chose it (``None`` for a fixed threshold).
    """

    def __init__(
        self,
        *,
        C: float = 1.0,
        gamma: float | str = "scale",
        threshold: float | None = None,
        n_splits: int = 10,
    ) -> None:
        self.C = check_positive(C, "C")
        self.gamma = _check_gamma(gamma)
        if threshold is not None:
            threshold = float(as_array(threshold, "threshold", ()))
        self.threshold = threshold
        self.n_splits = as_int(n_splits, "n_splits", min=2)
        self.pipeline_: Any = None
        self.threshold_: float = float("nan")
        self.report_: ScorerReport | None = None

    def fit(
        self, X: ArrayLike, y: ArrayLike, *, rng: np.random.Generator | int | None = None
    ) -> GraspScorer:
        """Fit on features ``X`` (n, F) and labels ``y`` (n,) (1 = success); returns ``self``.

        Both classes must be present. ``rng`` shuffles the folds that choose the threshold.
        """
        Xa, ya = _check_xy(X, y)
        n_pos = int(ya.sum())
        n_min = min(n_pos, ya.size - n_pos)
        if n_min < 1:
            raise InvalidInputError(
                f"y: expected both classes, got {n_pos} positive and {ya.size - n_pos} negative"
            )
        if self.threshold is not None:
            self.threshold_, self.report_ = self.threshold, None
        elif n_min >= 2:
            self.report_ = evaluate_scorer(
                Xa, ya, n_splits=min(self.n_splits, n_min), rng=rng, C=self.C, gamma=self.gamma
            )
            self.threshold_ = self.report_.threshold
        else:
            self.threshold_, self.report_ = 0.0, None
        self.pipeline_ = _make_pipeline(self.C, self.gamma).fit(Xa, ya)
        return self

    def _check_fitted(self) -> None:
        if self.pipeline_ is None:
            from clothfold.errors import ClothfoldError

            raise ClothfoldError("GraspScorer: call fit() or from_csv() first")

    def decision_function(self, X: ArrayLike) -> NDArray[np.float64]:
        """(n,) SVM decision values of features ``X`` (n, F); larger = more likely to succeed."""
        self._check_fitted()
        Xa = as_points(X, "X", dim=len(FEATURE_NAMES), min_len=0)
        if Xa.shape[0] == 0:
            return np.zeros(0)
        return np.asarray(self.pipeline_.decision_function(Xa), dtype=np.float64)

    def predict(self, X: ArrayLike) -> NDArray[np.bool_]:
        """(n,) predicted success: decision value >= :attr:`threshold_`."""
        return self.decision_function(X) >= self.threshold_

    def score_poses(
        self,
        points: ArrayLike,
        normals: ArrayLike,
        poses: Sequence[PoseLike],
        *,
        gripper: GripperModel | None = None,
        **feature_options: Any,
    ) -> list[GraspPose]:
        """Score poses on a cloud: features → decision values, best first (Sec. VI-C).

        Parameters
        ----------
        points, normals : (N, 3) array_like of float
            The cloud the poses were sampled on.
        poses : sequence of PoseLike
            Candidate poses (e.g. ``sample_grasp_poses(...).poses``).
        gripper : GripperModel, optional
            Box model used for the features.
        **feature_options
            Passed to :func:`~clothfold.grasping.grasp_features` (``margin``, ...).

        Returns
        -------
        list of GraspPose
            Copies with ``score`` = decision value, sorted by decreasing score (stable).
        """
        self._check_fitted()
        X = grasp_features(points, normals, poses, gripper=gripper, **feature_options)
        d = self.decision_function(X)
        out = []
        for p, s in zip(poses, d, strict=True):
            if isinstance(p, GraspPose):
                out.append(p.with_score(s))
            else:
                out.append(GraspPose(p.position, p.rotation, float(p.opening), score=float(s)))
        order = np.argsort(-d, kind="stable")
        return [out[i] for i in order]

    @classmethod
    def from_csv(
        cls,
        path: str | os.PathLike[str],
        *,
        rng: np.random.Generator | int | None = None,
        versions: Sequence[int] | None = None,
        **kw: Any,
    ) -> GraspScorer:
        """Refit a scorer from a training CSV (see :func:`save_training_csv`).

        ``versions``: keep only the rows of these collection protocol versions (the CSV's
        ``version`` column, ``clothfold.sim.collect.COLLECTION_VERSION``); ``None`` keeps all.
        Other keywords go to the constructor.
        """
        data = load_training_csv(path)
        if versions is not None:
            data = data.with_versions(versions)
        return cls(**kw).fit(data.X, data.y, rng=rng)


@dataclass(frozen=True, eq=False)
class TrainingData:
    """Labelled grasp features loaded from CSV."""

    X: NDArray[np.float64]
    """(n, F) features, :data:`~clothfold.grasping.FEATURE_NAMES` order."""
    y: NDArray[np.int64]
    """(n,) labels."""
    extra: dict[str, NDArray[Any]] = field(default_factory=dict)
    """Metadata columns: float64 where every value parses as a number, else str."""

    def subset(self, mask: ArrayLike) -> TrainingData:
        """The rows where the (n,) boolean ``mask`` is true, metadata included."""
        m = as_mask(mask, "mask", (self.y.size,))
        return TrainingData(self.X[m], self.y[m], {k: v[m] for k, v in self.extra.items()})

    def with_versions(self, versions: Sequence[int]) -> TrainingData:
        """The rows collected with one of the protocol ``versions`` (the ``version`` column).

        Raises
        ------
        InvalidInputError
            If there is no numeric ``version`` column, or no row has one of ``versions``.
        """
        v = self.extra.get("version")
        if v is None or v.dtype.kind != "f":
            raise InvalidInputError(
                f"versions: the data has no numeric 'version' column (columns {sorted(self.extra)})"
            )
        want = as_array(versions, "versions", (None,), min_len=1)
        m = np.isin(v, want)
        if not np.any(m):
            raise InvalidInputError(
                f"versions: expected some of {sorted(set(v.tolist()))}, got {want.tolist()}"
            )
        return self.subset(m)


def save_training_csv(
    path: str | os.PathLike[str],
    X: ArrayLike,
    y: ArrayLike,
    extra_columns: Mapping[str, ArrayLike] | None = None,
) -> None:
    """Write labelled features as CSV: :data:`FEATURE_NAMES`, ``label``, then extra columns.

    Parameters
    ----------
    path : str or path-like
        Output file.
    X : (n, F) array_like of float
        Features.
    y : (n,) array_like of int or bool
        Labels 0 / 1.
    extra_columns : mapping of str to (n,) array_like, optional
        Metadata per row (e.g. ``seed``, ``version``); a scalar is repeated.
    """
    Xa, ya = _check_xy(X, y)
    n = Xa.shape[0]
    extras: dict[str, list[str]] = {}
    for key, col in (extra_columns or {}).items():
        k = str(key)
        if k in FEATURE_NAMES or k == "label" or not k or "," in k:
            raise InvalidInputError(f"extra_columns: invalid or reserved column name {k!r}")
        arr = np.asarray(col)
        if arr.ndim == 0:
            arr = np.repeat(arr, n)
        if arr.shape != (n,):
            raise InvalidInputError(
                f"extra_columns[{k!r}]: expected shape ({n},) or a scalar, got {arr.shape}"
            )
        extras[k] = [repr(float(v)) if arr.dtype.kind == "f" else str(v) for v in arr.tolist()]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*FEATURE_NAMES, "label", *extras])
        for i in range(n):
            row = [repr(float(v)) for v in Xa[i]] + [str(int(ya[i]))]
            w.writerow(row + [extras[k][i] for k in extras])


def load_training_csv(path: str | os.PathLike[str]) -> TrainingData:
    """Read a CSV written by :func:`save_training_csv` (any column order; extras kept).

    The file is UTF-8 text; a leading byte-order mark (as spreadsheet programs write) is
    skipped. Binary or otherwise undecodable content raises
    :class:`~clothfold.errors.InvalidInputError` naming the file.
    """
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            text = fh.read()
        if "\x00" in text:
            raise ValueError("it contains NUL bytes")
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except OSError as exc:
        raise InvalidInputError(f"path: cannot read {os.fspath(path)!r} ({exc})") from None
    except (ValueError, csv.Error) as exc:  # UnicodeDecodeError is a ValueError
        raise InvalidInputError(
            f"path: {os.fspath(path)!r} is not a UTF-8 text CSV ({exc})"
        ) from None
    if not rows:
        raise InvalidInputError(f"path: {os.fspath(path)!r} is empty, expected a header row")
    header = rows[0]
    missing = [c for c in (*FEATURE_NAMES, "label") if c not in header]
    if missing:
        raise InvalidInputError(f"path: missing column(s) {missing}, got header {header}")
    body = rows[1:]
    if not body:
        raise InvalidInputError(f"path: {os.fspath(path)!r} has no data rows")
    for i, r in enumerate(body):
        if len(r) != len(header):
            raise InvalidInputError(
                f"path: row {i + 2} has {len(r)} fields, expected {len(header)}"
            )
    cols = {name: [r[j] for r in body] for j, name in enumerate(header)}
    try:
        X = np.ascontiguousarray(np.array([[float(v) for v in cols[c]] for c in FEATURE_NAMES]).T)
        y_f = np.array([float(v) for v in cols["label"]])
    except ValueError as exc:
        raise InvalidInputError(f"path: non-numeric feature or label ({exc})") from None
    Xa, ya = _check_xy(X, y_f)
    extra: dict[str, NDArray[Any]] = {}
    for name in header:
        if name in FEATURE_NAMES or name == "label":
            continue
        try:
            extra[name] = np.array([float(v) for v in cols[name]])
        except ValueError:
            extra[name] = np.array(cols[name], dtype=str)
    return TrainingData(X=Xa, y=ya, extra=extra)


def plot_roc(
    report: ScorerReport,
    path: str | os.PathLike[str] | None = None,
    ax: Any = None,
    paper_point: bool = True,
) -> Any:
    """Draw the ROC curve as the paper's Fig. 4, with the operating point(s).

    matplotlib is an optional dependency, imported here.

    Parameters
    ----------
    report : ScorerReport
        From :func:`evaluate_scorer`.
    path : str or path-like, optional
        Save the figure there (PNG, PDF, ... by extension).
    ax : matplotlib Axes, optional
        Draw into it; default a new figure (no pyplot, so no GUI backend is needed).
    paper_point : bool
        Also mark the paper's operating point (FPR ≈ 0.31 derived, TPR 0.78).

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn into.
    """
    if not isinstance(report, ScorerReport):
        raise InvalidInputError(f"report: expected a ScorerReport, got {type(report).__name__}")
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise ImportError("plot_roc needs matplotlib (pip install clothfold[viz])") from exc
    if ax is None:
        fig = Figure(figsize=(4.5, 4.5))
        ax = fig.add_subplot()
    ax.plot(
        report.fpr,
        report.tpr,
        color="C0",
        label=f"SVM, {report.n_splits}-fold CV (AUC {report.auc:.2f})",
    )
    ax.plot([0, 1], [0, 1], color="0.7", lw=0.8, ls="--", label="chance")
    ax.plot(
        [report.operating_fpr],
        [report.recall],
        "o",
        color="C3",
        label=f"operating point (P {report.precision:.2f}, R {report.recall:.2f})",
    )
    if paper_point:
        pp = PAPER_OPERATING_POINT
        ax.plot(
            [pp["fpr"]],
            [pp["tpr"]],
            "s",
            mfc="none",
            color="k",
            label=f"paper (P {pp['precision']:.2f}, R {pp['recall']:.2f})",
        )
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("false positive rate")
    ax.set_ylabel("true positive rate")
    ax.set_title(f"Grasp evaluation ROC (n = {report.n_samples})")
    ax.legend(loc="lower right", fontsize=7)
    if path is not None:
        ax.figure.savefig(os.fspath(path), dpi=120)
    return ax


# ---------------------------------------------------------------------- the default scorer


def grasp_data_path() -> Path:
    """The shipped grasp-attempt CSV (:data:`GRASP_DATA_FILENAME`) the default scorer is fitted on.

    Looks for the wheel's package data ``clothfold/data/`` first, then for the repository's
    ``data/`` (editable install or source checkout).

    Raises
    ------
    ClothfoldError
        If neither exists.
    """
    candidates = data_dirs()
    for c in candidates:
        if (c / GRASP_DATA_FILENAME).is_file():
            return c / GRASP_DATA_FILENAME
    raise ClothfoldError(
        f"shipped grasp data {GRASP_DATA_FILENAME} not found (looked in "
        + ", ".join(str(c) for c in candidates)
        + "); collect it with `clothfold collect-grasps --n 500 --out data/grasp_attempts.csv`"
    )


@functools.lru_cache(maxsize=1)
def default_scorer() -> GraspScorer:
    """The grasp scorer clothfold uses by default, fitted once per process on first use.

    :meth:`GraspScorer.from_csv` on :func:`grasp_data_path` with ``rng=0`` (the threshold's
    cross-validation folds), so every process gets the same model. The returned object is shared:
    do not refit it.

    Raises
    ------
    ClothfoldError
        If the shipped data is missing.
    """
    return GraspScorer.from_csv(grasp_data_path(), rng=0)
