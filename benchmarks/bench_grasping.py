"""Speed of grasp generation and scoring (paper Sec. VI-B / VI-C); prints one JSON object.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_grasping.py``

* ``box_counts``: all four box counts for 5 000 random candidate poses (centred within 3 cm of a
  point on the ridge, random orientation and opening) against a 20 000-point synthetic folded
  cloth (:func:`clothfold.grasping.hairpin_fold_cloud`, 2 mm noise, randomly subsampled).
* ``planning``: one complete grasp-point planning — random trees + adjustment
  (:func:`sample_grasp_poses`, default budget), features of every valid pose and SVM scoring —
  for 15 grasp points on that cloud; with the cKDTree built once per cloud (passed in) and with the
  tree built inside each call.
* ``scoring``: SVM decision values of 1 000 candidates (model trained on 487 synthetic samples,
  the paper's training-set size), and features + decision values of 1 000 poses.

All figures are medians over repeats.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
from scipy.spatial import cKDTree

from clothfold.grasping import (
    GraspPose,
    GraspScorer,
    GripperModel,
    count_points_in_boxes,
    grasp_features,
    hairpin_fold_cloud,
    sample_grasp_poses,
    synthetic_feature_table,
)


def _rotations(rng, n):
    q = rng.standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def _median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)

    full = hairpin_fold_cloud(depth=0.35, height=0.5, spacing=0.004, noise=0.002, rng=rng)
    sel = np.sort(rng.choice(full.points.shape[0], 20000, replace=False))
    pts, nrm = full.points[sel], full.normals[sel]
    g = GripperModel()
    tree = cKDTree(pts)

    # 1. box counts
    P = 5000
    centre = full.truth["apex"]
    pos = centre + rng.uniform(-0.03, 0.03, (P, 3))
    rot = _rotations(rng, P)
    C, H = g.box_arrays(rng.uniform(0.0, g.max_opening, P))
    count_points_in_boxes(pts, pos[:64], rot[:64], C[:64], H[:64], tree=tree)  # warm-up
    t_counts = _median_time(
        lambda: count_points_in_boxes(pts, pos, rot, C, H, tree=tree), args.repeats
    )
    crop = len(tree.query_ball_point(centre, 0.03 * np.sqrt(3) + g.bounding_radius()))

    # scorer trained on a synthetic table of the paper's size
    Xtr, ytr = synthetic_feature_table(487, separation=2.0, rng=rng)
    scorer = GraspScorer().fit(Xtr, ytr, rng=rng)
    n_sv = int(scorer.pipeline_[-1].support_vectors_.shape[0])

    # 2. planning for 15 grasp points: the ridge and random cloud points near it
    ridge = np.flatnonzero(np.abs(pts[:, 0]) < 0.003)
    targets = pts[rng.choice(ridge, 15, replace=False)]
    plan_times, plan_times_tree, n_valid, n_poses_best = [], [], [], 0

    def plan(target, kd):
        s = sample_grasp_poses(pts, nrm, target, rng=1, tree=kd)
        X = grasp_features(pts, nrm, s.poses, tree=kd if kd is not None else None)
        d = scorer.decision_function(X)
        return s, d

    plan(targets[0], tree)  # warm-up
    for tgt in targets:
        t0 = time.perf_counter()
        s, d = plan(tgt, tree)
        plan_times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        plan(tgt, None)
        plan_times_tree.append(time.perf_counter() - t0)
        n_valid.append(s.n_valid)
        n_poses_best += int(d.size > 0)

    # 3. scoring 1000 candidates
    Xc, _ = synthetic_feature_table(1000, separation=2.0, rng=rng)
    scorer.decision_function(Xc[:10])
    t_score = _median_time(lambda: scorer.decision_function(Xc), args.repeats)
    poses = [GraspPose(position=pos[i], rotation=rot[i], opening=0.05) for i in range(1000)]
    t_feat_score = _median_time(
        lambda: scorer.decision_function(grasp_features(pts, nrm, poses, tree=tree)), args.repeats
    )

    out = {
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        },
        "cloud_points": int(pts.shape[0]),
        "box_counts": {
            "poses": P,
            "boxes": 4,
            "points_within_reach_of_any_pose": crop,
            "seconds_median": round(t_counts, 4),
            "poses_per_second": round(P / t_counts),
            "target_poses_per_second": 5000,
        },
        "planning": {
            "grasp_points": len(targets),
            "max_samples": 256,
            "n_roll": 8,
            "median_valid_poses": float(np.median(n_valid)),
            "points_with_a_pose": n_poses_best,
            "ms_median_tree_prebuilt": round(1e3 * float(np.median(plan_times)), 1),
            "ms_median_tree_built_per_call": round(1e3 * float(np.median(plan_times_tree)), 1),
            "ms_max_tree_prebuilt": round(1e3 * float(np.max(plan_times)), 1),
            "target_ms": 200,
        },
        "scoring": {
            "support_vectors": n_sv,
            "decision_1000_ms_median": round(1e3 * t_score, 2),
            "features_and_decision_1000_ms_median": round(1e3 * t_feat_score, 1),
            "target_ms": 30,
        },
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
