"""Perception speed and accuracy on synthetic data (paper Sec. IV, VI-A). Prints one JSON object.

Run: OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_perception.py [--repeats 15]

Timings are medians over ``--repeats`` runs, single-threaded (OpenCV threads set to 1).
Targets (640x480): fold lines <= 15 ms, markers <= 10 ms, normals of 50k points <= 0.3 s,
segmentation of 50k points <= 5 ms.
"""

from __future__ import annotations

import argparse
import json
import time

import cv2
import numpy as np

from clothfold.perception import (
    depth_to_points,
    detect_fold_lines,
    detect_markers,
    estimate_normals,
    fit_plane_ransac,
    lift_fold_lines,
    segment_by_fold_lines,
    voxel_downsample,
)
from clothfold.perception.synthetic import (
    accordion_curtain,
    look_at,
    render_accordion,
    synthetic_cloth_image,
)


def _median_ms(fn, repeats):
    fn()  # warm-up (caches, page faults)
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return round(1000.0 * float(np.median(ts)), 3)


def _line_errors(line, angle_deg, offset, shape):
    h, w = shape
    c = np.array([(w - 1) / 2, (h - 1) / 2])
    a = np.deg2rad(angle_deg)
    n = np.array([-np.sin(a), np.cos(a)])
    da = abs((np.degrees(line.angle) - angle_deg + 90) % 180 - 90)
    do = max(abs(n @ (line.p0 - c) - offset), abs(n @ (line.p1 - c) - offset))
    return da, do


def _accuracy():
    """Fold-line accuracy over a grid of angles and offsets, both marker filters."""
    out = {}
    for mode in ("marker_corners", "marker_gap_filter"):
        errs, missed, false_pos, n = [], 0, 0, 0
        for angle in range(0, 180, 15):
            for offset in (-90, -45, 0, 35, 80):
                for seed in (0, 1):
                    s = synthetic_cloth_image(folds=[(angle, offset)], rng=seed)
                    if mode == "marker_corners":
                        kw = {"marker_corners": detect_markers(s.image).corners}
                    else:
                        kw = {"marker_spacing": s.marker_spacing}
                    lines = detect_fold_lines(s.image, mask=s.mask, **kw)
                    n += 1
                    if not lines:
                        missed += 1
                        continue
                    e = [_line_errors(ln, angle, offset, s.image.shape[:2]) for ln in lines]
                    errs.append(e[0])
                    false_pos += sum(1 for da, do in e[1:] if da > 3 or do > 5)
        errs = np.array(errs)
        nofold = 0
        for seed in range(6):
            s = synthetic_cloth_image(rng=seed, marker_rotation=10.0 * seed)
            kw = (
                {"marker_corners": detect_markers(s.image).corners}
                if mode == "marker_corners"
                else {"marker_spacing": s.marker_spacing}
            )
            nofold += len(detect_fold_lines(s.image, mask=s.mask, **kw))
        out[mode] = {
            "images": n,
            "missed": missed,
            "extra_lines": false_pos,
            "angle_error_deg_median": round(float(np.median(errs[:, 0])), 4),
            "angle_error_deg_max": round(float(errs[:, 0].max()), 4),
            "offset_error_px_median": round(float(np.median(errs[:, 1])), 3),
            "offset_error_px_max": round(float(errs[:, 1].max()), 3),
            "lines_on_6_images_without_fold": nofold,
        }
    return out


def _cloth_cloud(n, rng):
    """A draped cloth-like sheet (sum of bumps) of n points with 1 mm noise, and its viewpoint."""
    xy = rng.uniform(0, 0.6, (n, 2))
    z = 0.05 * np.sin(8 * xy[:, 0]) * np.cos(6 * xy[:, 1]) + rng.normal(0, 0.001, n)
    return np.column_stack([xy, z])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--no-accuracy", action="store_true")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    rng = np.random.default_rng(0)
    r = args.repeats

    s = synthetic_cloth_image(folds=[(30, 20), (110, -40)], rng=0)
    det = detect_markers(s.image)
    res = {"image": list(s.image.shape[:2]), "markers_in_image": len(s.marker_ids)}
    res["marker_detection_ms"] = _median_ms(lambda: detect_markers(s.image), r)
    res["marker_detection_no_subpix_ms"] = _median_ms(
        lambda: detect_markers(s.image, refine_corners=False), r
    )
    res["fold_lines_with_marker_corners_ms"] = _median_ms(
        lambda: detect_fold_lines(s.image, mask=s.mask, marker_corners=det.corners), r
    )
    res["fold_lines_with_gap_filter_ms"] = _median_ms(
        lambda: detect_fold_lines(s.image, mask=s.mask, marker_spacing=s.marker_spacing), r
    )
    res["fold_lines_found"] = len(
        detect_fold_lines(s.image, mask=s.mask, marker_corners=det.corners)
    )

    P = _cloth_cloud(50_000, rng)
    vp = np.array([0.3, 0.3, 1.0])
    res["normals_50k_s"] = round(
        _median_ms(lambda: estimate_normals(P, radius=0.01, viewpoints=vp), max(3, r // 3)) / 1e3, 4
    )
    res["voxel_downsample_50k_5mm_ms"] = _median_ms(lambda: voxel_downsample(P, 0.005), r)

    lines = np.array([[[0.2, 0, 0], [0, 1.0, 0]], [[0.4, 0, 0], [0, 1.0, 0.1]]] * 2)
    lines[2:, 0, 0] += 0.05
    pg = np.array([0.3, 0.3, 0.0])
    res["segmentation_50k_4_lines_ms"] = _median_ms(
        lambda: segment_by_fold_lines(P, pg, lines, radius=0.2), r
    )

    patch = P[np.linalg.norm(P[:, :2] - [0.3, 0.3], axis=1) < 0.05][:2000]
    out_n = int(0.3 * len(patch))
    patch = np.vstack([patch, rng.uniform(0.25, 0.35, (out_n, 3))])
    res["ransac_plane_points"] = len(patch)
    res["ransac_plane_256_hypotheses_ms"] = _median_ms(
        lambda: fit_plane_ransac(patch, threshold=0.003, n_hypotheses=256, rng=0), r
    )

    cur = accordion_curtain(5, marker_ids=[3, 4, 5, 6, 7])
    view = render_accordion(cur, look_at([0.15, -1.0, 1.05], [0.0, 0.05, 0.95]), rng=0)
    vdet = detect_markers(view.rgb)
    l2 = detect_fold_lines(view.rgb, mask=view.mask, marker_corners=vdet.corners)
    pts = depth_to_points(view.depth, view.intrinsics, mask=view.mask, camera_pose=view.camera_pose)
    res["accordion_cloud_points"] = len(pts)
    res["accordion_lines_2d"] = len(l2)
    res["lift_fold_lines_ms_per_line"] = round(
        _median_ms(lambda: lift_fold_lines(l2, pts, view, rng=0), r) / max(len(l2), 1), 3
    )
    l3 = lift_fold_lines(l2, pts, view, rng=0)
    errs = []
    from clothfold.perception import perpendiculars

    for ln in l3:
        d = np.linalg.norm(perpendiculars(np.stack([ln.a, ln.end]), cur.fold_lines), axis=2)
        errs.append(float(d.max(axis=0).min()))
    res["accordion_lifted_line_error_mm_max"] = round(1000 * max(errs), 2) if errs else None

    if not args.no_accuracy:
        res["fold_line_accuracy"] = _accuracy()
    print(json.dumps(res))


if __name__ == "__main__":
    main()
