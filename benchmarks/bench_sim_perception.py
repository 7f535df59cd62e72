"""Perception and held-vertex estimation on the simulator's scans (paper Sec. IV, V, VI-A).

Prints one JSON object. For every seed: reset the crumpled shirt, pick it up at its highest point,
scan it (``--stops`` stops of the 360° turn; head views without and with shadows and a forearm
view per stop), then run the default :class:`clothfold.perception.ScanPerceiver` and
:class:`clothfold.estimation.MarkerEstimator` (those of :func:`clothfold.sim.run_episode`) and
compare with the simulator's ground truth (a :class:`clothfold.sim.TruthRecorder` for each view's
truth, ``SimRobot.truth()``):

* markers visible (ground truth: centre in the image and passing the depth test) and decoded,
  per camera (head / forearm), as unique ids and as detections summed over the views;
* false ids: detections whose centre is more than ``--false-px`` pixels away from the true
  image position of that id (a wrong decode);
* fused-marker position error in the holding gripper's frame against the true marker positions
  (each view's true position mapped into that view's gripper frame, median over the views);
* the held-vertex error of the Sec. V estimate: the least geodesic distance from the estimated
  vertex to the vertices the gripper really holds (``clothfold.geodesic.mesh_geodesics``);
* fold lines detected per shadowed view (Sec. VI-A) and 3D lines kept;
* timings: reset, pick-up, scan (wall and simulated time), one render per camera kind, and the
  perception / estimation time.

``--save-scans DIR`` pickles each scan (views, their truths, mesh); ``--load-scans DIR``
re-evaluates saved scans without simulating (for tuning perception parameters), ``--subsample k``
keeps every k-th stop of a loaded scan, ``--scale s`` resizes loaded images (a proxy for a lower
camera resolution; intrinsics scaled accordingly). ``--perceiver legacy`` evaluates the parameters
the pipeline had before the simulator tuning (for before/after comparisons).

Run (about 2.5 min per seed with the default mesh on 2 cores):

    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_sim_perception.py \\
        --seeds 1 2 3 [--edge-length 0.06] [--width 640] [--stops 8]
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import pickle
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from clothfold.estimation import (
    DEFAULT_SHRINK,
    DEFAULT_SIGMA0,
    DEFAULT_SIGMA_SLOPE,
    MarkerEstimator,
)
from clothfold.geodesic import mesh_geodesics
from clothfold.perception import ScanPerceiver, default_perceiver
from clothfold.sim.calibration import marker_estimator
from clothfold.transforms import invert, transform_points


def _median_ms(fn, repeats: int = 3) -> float:
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return round(1000.0 * float(np.median(ts)), 1)


def simulate(seed: int, args: argparse.Namespace) -> dict[str, Any] | None:
    """Reset, pick up, scan; the scan's views and truth, with timings (None: pick-up failed)."""
    from clothfold.sim import SimConfig, SimRobot, TruthRecorder

    cfg = SimConfig(
        edge_length=args.edge_length,
        image_width=args.width,
        image_height=args.width * 3 // 4,
        scan_rate=args.scan_rate,
    )
    robot = SimRobot(cfg)
    t0 = time.perf_counter()
    robot.reset(seed)
    t1 = time.perf_counter()
    arm = robot.pick_up_highest_point()
    t2 = time.perf_counter()
    out: dict[str, Any] = {
        "seed": seed,
        "t_reset": round(t1 - t0, 2),
        "t_pickup": round(t2 - t1, 2),
        "arm": arm,
        "fault": robot.fault,
    }
    if arm is None:
        return out
    s0 = robot.time
    recorder = TruthRecorder()
    robot.add_truth_observer(recorder)
    views = robot.scan(arm, args.stops)
    robot.remove_truth_observer(recorder)
    t3 = time.perf_counter()
    out.update(
        scan_wall=round(t3 - t2, 2),
        scan_sim=round(robot.time - s0, 2),
        views=views,
        truths=[recorder[v] for v in views],
        held=list(robot.truth()["held_vertices"][arm]),
        mesh=robot.scene.mesh,
        width=args.width,
        stops=args.stops,
    )
    free = "right" if arm == "left" else "left"
    out["render_ms"] = {
        "head": _median_ms(lambda: robot.render_view("head")),
        "head_shadows": _median_ms(lambda: robot.render_view("head", shadows=True)),
        "forearm": _median_ms(lambda: robot.render_view(f"{free}_forearm")),
    }
    return out


def _subsample(views: list, stops: int, k: int) -> list:
    per_stop = len(views) // stops
    return [v for i, v in enumerate(views) if (i // per_stop) % k == 0]


def _rescale(v: Any, truth: dict[str, Any], s: float) -> tuple[Any, dict[str, Any]]:
    K = np.array(v.intrinsics, dtype=float)
    K[:2] *= s
    size = (round(v.rgb.shape[1] * s), round(v.rgb.shape[0] * s))
    view = replace(
        v,
        rgb=cv2.resize(v.rgb, size, interpolation=cv2.INTER_AREA),
        depth=cv2.resize(np.asarray(v.depth, np.float32), size, interpolation=cv2.INTER_NEAREST),
        mask=cv2.resize(v.mask.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST) > 0,
        intrinsics=K,
    )
    return view, dict(truth, marker_pixels=np.asarray(truth["marker_pixels"]) * s)


def evaluate(scan: dict[str, Any], args: argparse.Namespace) -> dict[str, Any]:
    """Perception and estimation of one scan against its ground truth."""
    mesh = scan["mesh"]
    views, truths = scan["views"], scan["truths"]
    if args.subsample > 1:
        views = _subsample(views, scan["stops"], args.subsample)
        truths = _subsample(truths, scan["stops"], args.subsample)
    if args.scale != 1.0:
        pairs = [_rescale(v, t, args.scale) for v, t in zip(views, truths, strict=True)]
        views, truths = [v for v, _ in pairs], [t for _, t in pairs]
    arm = scan["arm"]
    held = np.asarray(scan["held"], dtype=np.int64)
    D = mesh_geodesics(mesh)
    if args.perceiver == "legacy":
        perceiver = ScanPerceiver(
            mesh.marker_ids,
            dictionary=mesh.marker_dictionary,
            marker_parameters=None,
            fold_options=None,
        )
        estimator = MarkerEstimator(
            mesh,
            D,
            min_markers=3,
            max_residual=None,
            stretch_tolerance=None,
            sigma0=DEFAULT_SIGMA0,
            sigma_slope=DEFAULT_SIGMA_SLOPE,
            shrink=DEFAULT_SHRINK,
        )
    else:
        perceiver = default_perceiver(mesh)
        estimator = marker_estimator(mesh, D)
    t0 = time.perf_counter()
    obs = perceiver(views, arm)
    t1 = time.perf_counter()
    est = estimator(obs)
    t2 = time.perf_counter()

    # markers: visible vs decoded per camera kind, false ids
    kinds = {"head": [], "forearm": []}
    for i, v in enumerate(views):
        if perceiver.marker_cameras is None or v.camera in perceiver.marker_cameras:
            kinds["head" if v.camera == "head" else "forearm"].append(i)
    markers: dict[str, Any] = {}
    false_ids = 0
    n_detections = 0
    for kind, idx in kinds.items():
        vis, dec, n_det, n_vis = set(), set(), 0, 0
        for i in idx:
            v, truth = views[i], truths[i]
            det = perceiver.detect(v)
            tid = np.asarray(truth["marker_ids"])
            px = np.asarray(truth["marker_pixels"])
            row = {int(m): j for j, m in enumerate(tid)}
            good = []
            for m, c in zip(det.ids.tolist(), det.centres, strict=True):
                j = row.get(int(m))
                if j is None or not np.isfinite(px[j]).all():
                    false_ids += 1
                elif np.linalg.norm(px[j] - c) > args.false_px * args.scale:
                    false_ids += 1
                else:
                    good.append(int(m))
            vis |= set(np.asarray(truth["visible_marker_ids"]).tolist())
            dec |= set(good)
            n_det += len(det)
            n_vis += len(truth["visible_marker_ids"])
        n_detections += n_det
        markers[kind] = {
            "views": len(idx),
            "visible_ids": len(vis),
            "decoded_ids": len(dec),
            "visible_per_view": n_vis,
            "detections": n_det,
            "recall_per_view": round(n_det / n_vis, 3) if n_vis else None,
        }

    # fused-marker position error, gripper frame
    ref: dict[int, list] = {}
    for v, truth in zip(views, truths, strict=True):
        T_gripper_world = invert(v.gripper_pose)
        P = transform_points(T_gripper_world, truth["marker_positions"])
        for m, p in zip(np.asarray(truth["marker_ids"]).tolist(), P, strict=True):
            ref.setdefault(int(m), []).append(p)
    errs = np.array(
        [
            np.linalg.norm(p - np.median(np.array(ref[int(m)]), axis=0))
            for m, p in zip(obs.marker_ids.tolist(), obs.marker_positions, strict=True)
        ]
    )
    fold_counts = [n for n in obs.info["fold_lines_per_view"] if n >= 0]
    out = {
        "seed": scan["seed"],
        "n_views": len(views),
        "markers": markers,
        "false_ids": false_ids,
        "detections": n_detections,
        "fused_markers": len(obs.marker_ids),
        "fused_error_median_mm": round(1000 * float(np.median(errs)), 1) if errs.size else None,
        "fused_error_max_mm": round(1000 * float(errs.max()), 1) if errs.size else None,
        "fused_over_5cm": int((errs > 0.05).sum()),
        "estimate": None if est is None else int(est.vertex),
        "estimate_markers_used": None if est is None else int(est.n_markers),
        "held_vertices": held.tolist(),
        "geodesic_error_cm": (
            None
            if est is None or held.size == 0
            else round(100 * float(D[est.vertex, held].min()), 1)
        ),
        "fold_lines_per_view": fold_counts,
        "fold_lines_3d": int(obs.info["n_fold_lines"]),
        "t_perception_s": round(t1 - t0, 3),
        "t_markers_s": round(obs.info["t_markers"], 3),
        "t_cloud_s": round(obs.info["t_cloud"], 3),
        "t_folds_s": round(obs.info["t_folds"], 3),
        "t_estimate_s": round(t2 - t1, 4),
    }
    for key in ("t_reset", "t_pickup", "scan_wall", "scan_sim", "render_ms"):
        if key in scan:
            out[key] = scan[key]
    return out


def _median(rows: list[dict], key: str) -> float | None:
    vals = [r[key] for r in rows if r.get(key) is not None]
    return round(float(np.median(vals)), 3) if vals else None


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--edge-length", type=float, default=None, help="mesh edge [m] (default mesh)")
    ap.add_argument("--width", type=int, default=640, help="image width [px], height 3/4 of it")
    ap.add_argument("--stops", type=int, default=8, help="stops of the 360° scan")
    ap.add_argument("--scan-rate", type=float, default=1.0, help="SimConfig.scan_rate [rad/s]")
    ap.add_argument("--false-px", type=float, default=20.0, help="wrong-decode distance [px]")
    ap.add_argument("--perceiver", choices=("default", "legacy"), default="default")
    ap.add_argument("--save-scans", type=Path, default=None)
    ap.add_argument("--load-scans", type=Path, default=None)
    ap.add_argument("--subsample", type=int, default=1, help="keep every k-th stop (loaded)")
    ap.add_argument("--scale", type=float, default=1.0, help="resize loaded images by this")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)

    rows, failed = [], []
    for seed in args.seeds:
        name = f"scan_seed{seed}_w{args.width}_s{args.stops}_e{args.edge_length}"
        name += ".pkl" if args.scan_rate == 1.0 else f"_r{args.scan_rate}.pkl"
        if args.load_scans is not None:
            with open(args.load_scans / name, "rb") as fh:
                scan = pickle.load(fh)
        else:
            scan = simulate(seed, args)
            if args.save_scans is not None and scan.get("views"):
                args.save_scans.mkdir(parents=True, exist_ok=True)
                with open(args.save_scans / name, "wb") as fh:
                    pickle.dump(scan, fh)
        if not scan.get("views"):
            failed.append({k: scan[k] for k in ("seed", "arm", "fault", "t_reset", "t_pickup")})
            continue
        rows.append(evaluate(scan, args))
    gerr = [r["geodesic_error_cm"] for r in rows]
    folds = [n for r in rows for n in r["fold_lines_per_view"]]
    summary = {
        "scans": len(rows),
        "no_estimate": sum(e is None for e in gerr),
        "geodesic_error_cm": gerr,
        "geodesic_error_median_cm": (
            round(float(np.median([e for e in gerr if e is not None])), 1)
            if any(e is not None for e in gerr)
            else None
        ),
        "within_5cm": sum(e is not None and e <= 5.0 for e in gerr),
        "fused_markers_median": _median(rows, "fused_markers"),
        "fused_error_median_mm": _median(rows, "fused_error_median_mm"),
        "fused_over_5cm_total": sum(r["fused_over_5cm"] for r in rows),
        "false_ids_total": sum(r["false_ids"] for r in rows),
        "detections_total": sum(r["detections"] for r in rows),
        "fold_lines_per_view_median": float(np.median(folds)) if folds else None,
        "views_with_fold_lines": f"{sum(n > 0 for n in folds)}/{len(folds)}",
        "scan_wall_median_s": _median(rows, "scan_wall"),
        "scan_sim_median_s": _median(rows, "scan_sim"),
        "perception_median_s": _median(rows, "t_perception_s"),
    }
    result = {
        "benchmark": "sim_perception",
        "params": {
            "edge_length": args.edge_length,
            "width": args.width,
            "height": args.width * 3 // 4,
            "stops": args.stops,
            "scan_rate": args.scan_rate,
            "subsample": args.subsample,
            "scale": args.scale,
            "perceiver": args.perceiver,
            "loaded": args.load_scans is not None,
        },
        "summary": summary,
        "scans": rows,
        "failed": failed,
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
