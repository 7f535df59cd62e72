"""Example 03 — grasp poses on a cloth fold, scored by an SVM (paper Sec. VI-B, VI-C, Fig. 3(b)).

1. Builds a labelled training set on synthetic folds: random "hairpin" folds (two sheets joined by
   a rounded ridge; random ridge radius, sheet angle, 1–2 mm noise, holes, random pose), random
   grasp points near the ridge, poses from the random-tree sampler, the paper's features. The
   labels come from a **geometric rule on the noise-free surface, not from a physical grasp**: a
   grasp succeeds when the true cloth surface reaches at least 1 cm deep between the finger pads
   over at least ~0.5 cm² (so the pads would close on cloth). This stands in for the robot's
   automatically recorded successes (Sec. VII-A) until the simulator provides them.
2. Evaluates the SVM as the paper does (stratified 10-fold cross-validation, ROC, operating point
   at the best F-measure) and saves the ROC curve (``roc.png``, as Fig. 4).
3. Samples poses on a new fold, scores them with the SVM (or, when the training set lacks one
   class, ranks them by the sampler's heuristic — the summary says which) and draws the three best
   poses over the cloud, the boxes as wireframes as in the paper's Fig. 3(b) (``grasp_poses.png``).
4. Writes ``summary.json`` and the training set as CSV (``training.csv``, the canonical artifact).

Needs only the core install plus matplotlib (the ``viz`` or ``test`` extra); no simulator.

    python examples/03_grasp_poses.py --out out_03 --seed 0
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import clothfold
from clothfold.grasping import (
    FEATURE_NAMES,
    GraspScorer,
    GripperModel,
    evaluate_scorer,
    grasp_features,
    hairpin_fold_cloud,
    plot_roc,
    sample_grasp_poses,
    save_training_csv,
)


def _random_transform(rng):
    q = rng.standard_normal(4)
    w, x, y, z = q / np.linalg.norm(q)
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = rng.uniform(-0.2, 0.2, 3)
    return T


def _random_fold(rng):
    """(observed cloud with noise and holes, dense noise-free surface) of one random fold."""
    params = dict(
        ridge_radius=rng.uniform(0.003, 0.012),
        opening_angle=rng.uniform(0.0, np.deg2rad(20)),
        depth=0.1,
        height=0.14,
        transform=_random_transform(rng),
    )
    obs = hairpin_fold_cloud(spacing=0.004, noise=rng.uniform(0.001, 0.002), rng=rng, **params)
    truth = hairpin_fold_cloud(spacing=0.0015, **params)
    # holes: drop the points within 1.5 cm of a few random points (missing stereo data)
    keep = np.ones(len(obs.points), dtype=bool)
    for c in obs.points[rng.choice(len(obs.points), 3, replace=False)]:
        keep &= np.linalg.norm(obs.points - c, axis=1) > 0.015
    return obs, keep, truth


def _label(pose, truth_points, gripper, depth=0.015, min_points=44, max_collisions=4):
    """Synthetic ground truth from the noise-free surface (not a physical simulation).

    Success: the true surface reaches at least ``depth`` behind the fingertips between the pads
    over >= ``min_points`` samples (44 at 1.5 mm spacing ≈ 1 cm²) and the fingers and palm hit at
    most ``max_collisions`` true surface samples (the observed cloud may hide a collision).
    """
    local = (truth_points - pose.position) @ pose.rotation
    x, y, z = local.T
    L, t, h = gripper.finger_length, gripper.finger_thickness, gripper.finger_height
    ho = pose.opening / 2
    band = (x >= -L) & (np.abs(z) <= h / 2)
    deep = band & (x <= -depth) & (np.abs(y) <= ho)
    fingers = band & (x <= 0) & (np.abs(y) >= ho) & (np.abs(y) <= ho + t)
    palm = (
        (x >= -L - gripper.palm_depth)
        & (x <= -L)
        & (np.abs(y) <= gripper.palm_width_m / 2)
        & (np.abs(z) <= gripper.palm_height / 2)
    )
    hits = np.count_nonzero(fingers) + np.count_nonzero(palm)
    return int(np.count_nonzero(deep) >= min_points and hits <= max_collisions)


def build_training_set(rng, n_clouds, points_per_cloud=4, poses_per_point=8):
    g = GripperModel()
    rows, labels, cloud_ids = [], [], []
    for k in range(n_clouds):
        obs, keep, truth = _random_fold(rng)
        pts, nrm = obs.points[keep], obs.normals[keep]
        R = obs.transform[:3, :3]
        for _ in range(points_per_cloud):
            offset = R @ np.array([rng.uniform(-0.03, 0.0), 0.0, rng.uniform(-0.04, 0.04)])
            target = obs.truth["apex"] + offset
            s = sample_grasp_poses(pts, nrm, target, rng=rng, max_samples=96)
            if not s.poses:
                continue
            pick = rng.choice(len(s.poses), min(poses_per_point, len(s.poses)), replace=False)
            poses = [s.poses[i] for i in pick]
            rows.append(grasp_features(pts, nrm, poses))
            labels += [_label(p, truth.points, g) for p in poses]
            cloud_ids += [k] * len(poses)
    X = np.concatenate(rows) if rows else np.zeros((0, len(FEATURE_NAMES)))
    return X, np.array(labels, dtype=np.int64), np.array(cloud_ids, dtype=np.int64)


def _box_edges(centre, half, position, rotation):
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners = position + (centre + signs * half) @ rotation.T
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if np.count_nonzero(signs[i] != signs[j]) == 1:
                edges.append((corners[i], corners[j]))
    return edges


def draw_poses(path, points, poses, gripper, title):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    centre = poses[0].position if poses else points.mean(axis=0)
    near = np.linalg.norm(points - centre, axis=1) < 0.12
    ax.scatter(*points[near].T, s=0.6, c="0.55", alpha=0.5, depthshade=False)
    colours = ["tab:blue", "tab:orange", "tab:green"]
    for k, pose in enumerate(poses):
        for name, (c, h) in gripper.boxes(pose.opening).items():
            style = dict(color=colours[k % 3], lw=0.6 if name == "space" else 1.2)
            if name == "space":
                style["ls"] = "--"
            for a, b in _box_edges(c, h, pose.position, pose.rotation):
                ax.plot(*np.stack([a, b]).T, **style)
        ax.quiver(*pose.position, *(0.03 * pose.approach), color=colours[k % 3], lw=1.5)
        ax.plot([], [], color=colours[k % 3], label=f"#{k + 1}: score {pose.score:.2f}")
    r = 0.07
    for setlim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        setlim(c - r, c + r)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(title, fontsize=9)
    if poses:
        ax.legend(loc="upper left", fontsize=8)
    fig.savefig(path, dpi=120)


def main(argv: Sequence[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, required=True, help="output directory")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n-train", type=int, default=30, help="synthetic folds for training")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    g = GripperModel()

    X, y, cloud_ids = build_training_set(rng, args.n_train)
    save_training_csv(
        args.out / "training.csv",
        X,
        y,
        {"cloud": cloud_ids, "seed": args.seed, "version": clothfold.__version__},
    )
    n_pos = int(y.sum())
    n_min = min(n_pos, len(y) - n_pos)
    summary: dict = {"n_train": len(y), "n_positive": n_pos}
    scorer = None
    if n_min >= 2:
        report = evaluate_scorer(X, y, n_splits=min(10, n_min), rng=rng)
        plot_roc(report, args.out / "roc.png")
        summary["cross_validation"] = report.summary()
        scorer = GraspScorer(n_splits=min(10, n_min)).fit(X, y, rng=rng)

    obs, keep, _ = _random_fold(rng)
    pts, nrm = obs.points[keep], obs.normals[keep]
    search = sample_grasp_poses(pts, nrm, obs.truth["apex"], rng=rng)
    if scorer is not None:
        ranked = scorer.score_poses(pts, nrm, search.poses)
        summary["ranking"] = "SVM decision value (trained on the synthetic labelled set)"
    else:
        ranked = [p.with_score(p.heuristic) for p in search.poses]
        summary["ranking"] = "sampler heuristic (training set lacked a class)"
    best = ranked[:3]
    summary["search"] = {
        "n_samples": search.n_samples,
        "n_valid": search.n_valid,
        "n_collisions": search.n_collisions,
        "n_empty": search.n_empty,
        "near_border": search.near_border,
        "time_ms": round(1e3 * search.time_s, 1),
    }
    summary["best_poses"] = [
        {
            "position": p.position.round(5).tolist(),
            "approach": p.approach.round(4).tolist(),
            "closing": p.closing.round(4).tolist(),
            "opening": round(p.opening, 5),
            "score": p.score,
            "counts": dict(p.counts),
            "closing_dot_fold_closing": round(float(abs(p.closing @ obs.truth["closing"])), 3),
        }
        for p in best
    ]
    draw_poses(
        args.out / "grasp_poses.png",
        pts,
        best,
        g,
        f"{len(ranked)} valid poses on a synthetic fold; best 3 by "
        + ("SVM score" if scorer is not None else "sampler heuristic"),
    )
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps({k: summary[k] for k in ("n_train", "n_positive", "ranking", "search")}))
    return summary


if __name__ == "__main__":
    main()
