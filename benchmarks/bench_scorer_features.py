"""The grasp data and the scorer (paper Sec. VI-C, VII-A): success share, failure causes, CV.

From a collection CSV (``clothfold collect-grasps``, protocol 4 by default: the pinch grasp model,
``SimConfig.grasp_model="pads"``), in one run:

* the success share of the executed random valid poses (the paper: 271 of 487, 56 %) with its
  Wilson interval, and the failure causes from the truth columns (``true_cause``: ``empty`` — no
  cloth between the fingers when they closed —, ``grazed`` — cloth, but under ``min_pad_cover``
  of the pad area); for the grazed ones, how much pad cover the cloud showed at planning
  (``pad_cover``): high there and low at closing means the fingers pushed the cloth away;
* stratified 10-fold cross-validation of the RBF SVM (:func:`clothfold.grasping.evaluate_scorer`)
  on the paper's seven features and on the seven plus the extra ``pad_cover`` feature, the same
  folds for both, over ``--fold-seeds``: AUC, precision / recall / F at the max-F operating
  point, precision minus the base rate, and the best F at the paper's 56 % success share
  (:meth:`~clothfold.grasping.ScorerReport.at_positive_share`).

With ``--clouds DIR`` (a collection run with ``--save-clouds DIR``), candidate features computed
from the saved clouds are compared the same way on the attempts that have one: ``sweep_fingers``
and ``sweep_palm``, the cloud points the fingers and the palm pass through on the approach from
the pre-grasp pose (``--pregrasp``, 0.10 m back along the approach axis) to the grasp — cloth
there is pushed before the pads close.

Prints one JSON object and writes it to ``--out``; ``--roc`` writes the ROC figure of the first
fold seed with both feature sets.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_scorer_features.py \\
        --csv data/grasp_attempts.csv --out runs/scorer_features.json --roc docs/figures/roc_sim.png
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

import numpy as np

from clothfold.experiments import wilson_interval
from clothfold.grasping import (
    PAPER_OPERATING_POINT,
    GripperModel,
    evaluate_scorer,
    load_training_csv,
    plot_roc,
)


def sweep_counts(points, pose, pregrasp: float, g: GripperModel) -> tuple[int, int]:
    """Cloud points the fingers / the palm pass through from the pre-grasp pose to ``pose``."""
    local = (np.asarray(points) - pose.position) @ np.asarray(pose.rotation)
    x, y, z = local[:, 0], local[:, 1], local[:, 2]
    ho = pose.opening / 2
    L, t, h, D = g.finger_length, g.finger_thickness, g.finger_height, g.palm_depth
    fingers = (x >= -L - pregrasp) & (x <= 0) & (np.abs(z) <= h / 2)
    fingers &= (np.abs(y) >= ho) & (np.abs(y) <= ho + t)
    palm = (x >= -L - D - pregrasp) & (x <= -L) & (np.abs(z) <= g.palm_height / 2)
    palm &= np.abs(y) <= g.palm_width_m / 2
    return int(fingers.sum()), int(palm.sum())


def _figures(report, share: float) -> dict[str, float]:
    s = report.summary()
    at = report.at_positive_share(share)
    return {
        "auc": s["auc"],
        "precision": s["precision"],
        "recall": s["recall"],
        "f_measure": s["f_measure"],
        "precision_above_base": s["precision"] - report.positive_share,
        "f_all_positive": 2 * report.positive_share / (1 + report.positive_share),
        "f_at_paper_share": at["f_measure"],
        "f_all_positive_at_paper_share": at["f_all_positive"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--csv", default="data/grasp_attempts.csv", help="collection CSV")
    ap.add_argument("--versions", type=int, nargs="+", default=[4], help="protocol versions")
    ap.add_argument("--fold-seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--out", type=Path, default=None, help="write the JSON here too")
    ap.add_argument("--roc", type=Path, default=None, help="ROC figure (PNG), first fold seed")
    ap.add_argument("--clouds", type=Path, default=None, help="saved clouds (--save-clouds)")
    ap.add_argument("--pregrasp", type=float, default=0.10, help="pre-grasp distance [m]")
    args = ap.parse_args()

    data = load_training_csv(args.csv).with_versions(args.versions)
    ex = data.extra
    n = len(data.y)
    k = int(data.y.sum())
    causes = collections.Counter(str(c) for c in ex.get("true_cause", np.array([], dtype=str)))
    out: dict = {
        "csv": str(args.csv),
        "versions": args.versions,
        "attempts": n,
        "seeds": sorted({int(s) for s in ex["seed"]}),
        "successes": k,
        "success_share": k / n,
        "success_wilson95": wilson_interval(k, n),
        "paper_success_share": PAPER_OPERATING_POINT["n_positive"]
        / PAPER_OPERATING_POINT["n_samples"],
        "causes": dict(causes),
        "sensed_equals_truth": int(np.sum(data.y == ex["true_success"].astype(int))),
    }
    if "true_vertices" in ex:
        held = ex["true_vertices"][data.y == 1]
        out["held_vertices_median"] = float(np.median(held)) if held.size else None
        out["held_vertices_range"] = [float(held.min()), float(held.max())] if held.size else None
    if "pad_cover" in ex and "true_pad_cover" in ex:
        grazed = ex["true_cause"] == "grazed"
        out["grazed_planned_cover_median"] = (
            float(np.median(ex["pad_cover"][grazed])) if grazed.any() else None
        )
        out["grazed_pushed"] = int(np.sum(grazed & (ex["pad_cover"] >= 0.5)))
        out["cover_observed_vs_true_corr"] = float(
            np.corrcoef(ex["pad_cover"], ex["true_pad_cover"])[0, 1]
        )
    share = out["paper_success_share"]
    sets = {"paper7": data.X}
    if "pad_cover" in ex:
        sets["paper7+pad_cover"] = np.column_stack([data.X, ex["pad_cover"]])
    if args.clouds is not None:
        from clothfold.sim.collect import load_attempt_cloud

        g = GripperModel()
        rows, sweeps = [], []
        for i, (sd, at) in enumerate(zip(ex["seed"], ex["attempt"], strict=True)):
            f = args.clouds / f"seed_{int(sd)}_{int(at)}.npz"
            if f.exists():
                a = load_attempt_cloud(f)
                rows.append(i)
                sweeps.append(sweep_counts(a["points"], a["pose"], args.pregrasp, g))
        idx = np.array(rows, dtype=np.int64)
        S = np.array(sweeps, dtype=np.float64).reshape(-1, 2)
        out["with_clouds"] = len(idx)
        if len(idx) >= 40:
            sub = {
                "clouds:paper7": data.X[idx],
                "clouds:paper7+pad_cover": np.column_stack([data.X[idx], ex["pad_cover"][idx]]),
                "clouds:paper7+sweep": np.column_stack([data.X[idx], S]),
                "clouds:paper7+pad_cover+sweep": np.column_stack(
                    [data.X[idx], ex["pad_cover"][idx], S]
                ),
            }
            y_sub = data.y[idx]
            held = y_sub == 1
            out["sweep_fingers_median"] = {
                "held": float(np.median(S[held, 0])),
                "failed": float(np.median(S[~held, 0])),
            }
            out["sweep_palm_median"] = {
                "held": float(np.median(S[held, 1])),
                "failed": float(np.median(S[~held, 1])),
            }
        else:
            sub, y_sub = {}, None
    else:
        sub, y_sub = {}, None
    cv: dict = {name: [] for name in (*sets, *sub)}
    reports = {}
    for fs in args.fold_seeds:
        for name, X in sets.items():
            r = evaluate_scorer(X, data.y, rng=fs)
            cv[name].append(_figures(r, share))
            if fs == args.fold_seeds[0]:
                reports[name] = r
        for name, X in sub.items():
            cv[name].append(_figures(evaluate_scorer(X, y_sub, rng=fs), share))
    out["cv"] = {
        name: {
            key: {
                "median": float(np.median([row[key] for row in rows])),
                "min": float(np.min([row[key] for row in rows])),
                "max": float(np.max([row[key] for row in rows])),
            }
            for key in rows[0]
        }
        for name, rows in cv.items()
    }
    if args.roc is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(4.8, 4.4))
        plot_roc(reports["paper7"], ax=ax)  # the paper's features, operating point, Fig. 4's
        for i, (name, r) in enumerate(reports.items()):
            if name != "paper7":
                ax.plot(r.fpr, r.tpr, color=f"C{i + 1}", label=f"{name} (AUC {r.auc:.2f})")
        ax.legend(loc="lower right", fontsize=7)
        ax.set_title(f"Grasp ROC, 10-fold CV, {n} simulated grasps", fontsize=9)
        args.roc.parent.mkdir(parents=True, exist_ok=True)
        fig.tight_layout()
        fig.savefig(args.roc, dpi=120)
        out["roc"] = str(args.roc)
    text = json.dumps(out, indent=1)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
