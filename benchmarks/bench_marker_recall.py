"""Marker recall of the scan against the simulator's truth, for render and camera variants.

Paper Sec. IV-A/B: the markers printed on the shirt are what the held-vertex estimate (Sec. V)
and the verification rest on. For each seed: reset the crumpled shirt, pick it up at its highest
point and scan it (the default robot, ``--views`` stops). At every marker view the scan captures
(head views without shadows and forearm views), every variant re-renders the same instant from the
same camera — its own scene (render surface, resolution, field of view) with the cloth, grippers
and cameras copied from the scanning robot, so all variants see identical cloth — and the default
detector (:func:`clothfold.perception.default_perceiver`) runs on its image. Against the truth of
that render (:meth:`clothfold.sim.truth.GroundTruth.visible_markers`):

* *decodable*: the marker centre is in the image, on cloth pixels, not occluded (depth test) and
  the printed side faces the camera within ``--facing`` degrees;
* *recall*: decodable markers decoded with the right id within ``--false-px`` pixels of the true
  centre (scaled with the image width from 640 px), per view (pooled over views) and per scan
  (unique ids over the scan); *whole recall* counts only markers whose whole printed square is in
  view (its corners and edge midpoints pass the same test);
* *wrong ids*: detections with no true marker of that id within ``--false-px``;
* *position error*: the detection's 3D point (depth at its centre pixel, back-projected) against
  the true marker centre [mm], median;
* *cost*: wall time of one render (RGB, depth, mask) and of one detection, medians.

Prints one JSON object (per seed and pooled per variant and camera) and writes it to ``--out``.

Run (about 1 min per seed plus the variants' renders, on 2 cores):

    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_marker_recall.py \\
        --seeds 20 21 22 23 24 25 26 27 28 29 --variants flat smooth --out runs/recall.json
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from clothfold.interface import View
from clothfold.perception import default_perceiver
from clothfold.sim import SimConfig, SimRobot

# the detector parameters main had before this benchmark (CLOTH_MARKER_PARAMETERS then)
LEGACY_MARKER_PARAMETERS = {
    "minMarkerDistanceRate": 0.01,
    "errorCorrectionRate": 1.0,
    "perspectiveRemovePixelPerCell": 8,
    "perspectiveRemoveIgnoredMarginPerCell": 0.2,
}

# a variant: SimConfig fields, and optionally "marker_parameters" and "bent_markers" for the
# perceiver (default_perceiver options)
VARIANTS: dict[str, dict[str, Any]] = {
    "before": {"render_subdivision": 0, "marker_parameters": LEGACY_MARKER_PARAMETERS},
    "smooth_legacy": {"render_subdivision": 2, "marker_parameters": LEGACY_MARKER_PARAMETERS},
    "flat": {"render_subdivision": 0},  # the physics triangles
    "smooth1": {"render_subdivision": 1},
    "smooth": {"render_subdivision": 2},  # the default
    "smooth_bent": {"render_subdivision": 2, "bent_markers": True},  # + the bent-marker pass
    "smooth3": {"render_subdivision": 3},
    "flat_1280": {"render_subdivision": 0, "image_width": 1280, "image_height": 960},
    "smooth_1280": {"render_subdivision": 2, "image_width": 1280, "image_height": 960},
    "smooth_320": {"render_subdivision": 2, "image_width": 320, "image_height": 240},
    "smooth_fov50": {"render_subdivision": 2, "head_fovy": 50.0},
    "smooth_1280_fov50": {
        "render_subdivision": 2,
        "image_width": 1280,
        "image_height": 960,
        "head_fovy": 50.0,
    },
}


_COUNTS = ("views", "decodable", "decoded", "whole", "whole_decoded", "wrong")


def _mirror(src: SimRobot, dst: SimRobot) -> None:
    """Copy the configuration (cloth, grippers, cameras) of ``src`` into ``dst`` for rendering."""
    dst.data.qpos[:] = src.data.qpos
    dst.data.qvel[:] = src.data.qvel
    dst.data.mocap_pos[:] = src.data.mocap_pos
    dst.data.mocap_quat[:] = src.data.mocap_quat
    mujoco.mj_forward(dst.model, dst.data)


def add_counts(c: dict[str, int], s: dict[str, Any]) -> None:
    """Add one view's :func:`_score` to the per-camera counts ``c`` (the keys of ``_COUNTS``)."""
    c["views"] += 1
    c["decodable"] += len(s["decodable"])
    c["decoded"] += len(s["decoded"])
    c["whole"] += s["whole"]
    c["whole_decoded"] += s["whole_decoded"]
    c["wrong"] += s["wrong"]


def _score(
    view: View, truth: dict[str, Any], det: Any, facing_cos: float, false_px: float
) -> dict[str, Any]:
    ids = truth["marker_ids"]
    px = truth["marker_pixels"]
    facing = truth["marker_facing"] >= facing_cos
    decodable = truth["marker_visible"] & facing
    whole = truth["marker_whole_visible"] & facing
    where = {int(i): k for k, i in enumerate(ids)}
    right: set[int] = set()
    wrong = 0
    errors = []
    K = view.intrinsics
    H, W = view.depth.shape
    for i, c in zip(det.ids, det.centres, strict=True):
        k = where.get(int(i))
        if k is None or not np.all(np.isfinite(px[k])) or np.linalg.norm(px[k] - c) > false_px:
            wrong += 1
            continue
        right.add(int(i))
        u, v = round(c[0]), round(c[1])
        if 0 <= v < H and 0 <= u < W and np.isfinite(view.depth[v, u]) and view.depth[v, u] > 0:
            z = float(view.depth[v, u])
            p_cam = np.array([(c[0] - K[0, 2]) * z / K[0, 0], -(c[1] - K[1, 2]) * z / K[1, 1], -z])
            p = view.camera_pose[:3, :3] @ p_cam + view.camera_pose[:3, 3]
            errors.append(float(np.linalg.norm(p - truth["marker_positions"][k])))
    dec_ids = {int(i) for i in ids[decodable]}
    whole_ids = {int(i) for i in ids[whole]}
    return {
        "decodable": sorted(dec_ids),
        "decoded": sorted(right & dec_ids),
        "whole": len(whole_ids),
        "whole_decoded": len(right & whole_ids),
        "decoded_other": len(right - dec_ids),  # right id, but not counted decodable (e.g. > 60°)
        "wrong": wrong,
        "errors": errors,
    }


_TRUTH_KEYS = (
    "marker_ids",
    "marker_positions",
    "marker_pixels",
    "marker_visible",
    "marker_facing",
    "marker_whole_visible",
    "marker_square_pixels",
)


def _save_view(root: Path, seed: int, k: int, cam: str, view: View, truth: dict[str, Any]) -> None:
    """One rendered view and its marker truth, for ``bench_marker_detector.py``."""
    root.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        root / f"seed{seed:03d}_view{k:03d}.npz",
        seed=seed,
        camera=cam,
        rgb=view.rgb,
        depth=view.depth,
        intrinsics=view.intrinsics,
        camera_pose=view.camera_pose,
        **{key: np.asarray(truth[key]) for key in _TRUTH_KEYS},
    )


def run_seed(seed: int, variants: list[str], args: argparse.Namespace) -> dict[str, Any]:
    base = SimRobot(SimConfig())
    mesh = base.scene.mesh
    perceivers = {}
    robots = {}
    for name in variants:
        fields = dict(VARIANTS[name])
        params = fields.pop("marker_parameters", None)
        options: dict[str, Any] = {}
        if params is not None:
            options["marker_parameters"] = params
        if "bent_markers" in fields:
            options["bent_markers"] = fields.pop("bent_markers")
        perceivers[name] = default_perceiver(mesh, **options)
        robots[name] = SimRobot(SimConfig(**fields))
    truths: dict[str, list[dict[str, Any]]] = {name: [] for name in variants}
    for name, r in robots.items():
        r.add_truth_observer(lambda view, truth, name=name: truths[name].append(truth))
    facing_cos = float(np.cos(np.deg2rad(args.facing)))
    per_view: dict[str, list[dict[str, Any]]] = {name: [] for name in variants}
    cost: dict[str, dict[str, list[float]]] = {
        name: {"render": [], "detect": []} for name in variants
    }

    def observe(view: View, truth: dict[str, Any]) -> None:
        if view.shadows:
            return
        cam = "head" if view.camera == "head" else "forearm"
        for name, r in robots.items():
            _mirror(base, r)
            t0 = time.perf_counter()
            v = r.render_view(view.camera)
            t1 = time.perf_counter()
            det = perceivers[name].detect(v)
            t2 = time.perf_counter()
            cost[name]["render"].append(t1 - t0)
            cost[name]["detect"].append(t2 - t1)
            scale = v.rgb.shape[1] / 640.0
            s = _score(v, truths[name][-1], det, facing_cos, args.false_px * scale)
            s["camera"] = cam
            per_view[name].append(s)
            if args.save_views is not None and name == variants[0]:
                _save_view(args.save_views, seed, len(per_view[name]) - 1, cam, v, truths[name][-1])

    t = time.perf_counter()
    base.reset(seed)
    arm = base.pick_up_highest_point()
    out: dict[str, Any] = {"seed": seed, "picked_up": arm is not None}
    if arm is None:
        return out
    base.add_truth_observer(observe)
    base.scan(arm, args.views)
    out["wall"] = round(time.perf_counter() - t, 1)
    out["variants"] = {}
    for name in variants:
        views = per_view[name]
        scan_dec: set[int] = set()
        scan_ok: set[int] = set()
        by_cam: dict[str, dict[str, int]] = {}
        for s in views:
            scan_dec |= set(s["decodable"])
            scan_ok |= set(s["decoded"])
            add_counts(by_cam.setdefault(s["camera"], dict.fromkeys(_COUNTS, 0)), s)
        out["variants"][name] = {
            "per_camera": by_cam,
            "scan_decodable": len(scan_dec),
            "scan_decoded": len(scan_ok & scan_dec),
            "errors_mm": [round(1000 * e, 2) for s in views for e in s["errors"]],
            "render_s": cost[name]["render"],
            "detect_s": cost[name]["detect"],
        }
    return out


def summarise(results: list[dict[str, Any]], variants: list[str]) -> dict[str, Any]:
    summary: dict[str, Any] = {}
    done = [r for r in results if r.get("variants")]
    for name in variants:
        rows = [r["variants"][name] for r in done]
        cams: dict[str, dict[str, int]] = {}
        for row in rows:
            for cam, c in row["per_camera"].items():
                acc = cams.setdefault(cam, dict.fromkeys(_COUNTS, 0))
                for k in acc:
                    acc[k] += c[k]
        per_scan = [
            row["scan_decoded"] / row["scan_decodable"] for row in rows if row["scan_decodable"]
        ]
        errs = [e for row in rows for e in row["errors_mm"]]
        render = [x for row in rows for x in row["render_s"]]
        detect = [x for row in rows for x in row["detect_s"]]
        summary[name] = {
            "config": VARIANTS[name],
            "recall_per_view": {
                cam: round(c["decoded"] / c["decodable"], 3) if c["decodable"] else None
                for cam, c in cams.items()
            },
            "recall_whole_per_view": {
                cam: round(c["whole_decoded"] / c["whole"], 3) if c["whole"] else None
                for cam, c in cams.items()
            },
            "counts_per_camera": cams,
            "recall_per_scan_mean": round(float(np.mean(per_scan)), 3) if per_scan else None,
            "recall_per_scan_min": round(float(np.min(per_scan)), 3) if per_scan else None,
            "wrong_ids": sum(c["wrong"] for c in cams.values()),
            "position_error_mm_median": round(float(np.median(errs)), 2) if errs else None,
            "position_error_mm_p90": round(float(np.percentile(errs, 90)), 2) if errs else None,
            "render_s_median": round(float(np.median(render)), 4) if render else None,
            "detect_s_median": round(float(np.median(detect)), 4) if detect else None,
        }
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(20, 30)))
    ap.add_argument("--variants", nargs="+", default=["flat", "smooth"], choices=sorted(VARIANTS))
    ap.add_argument("--views", type=int, default=8, help="scan stops (default 8)")
    ap.add_argument("--facing", type=float, default=60.0, help="decodable within [deg] (60)")
    ap.add_argument(
        "--false-px", type=float, default=8.0, help="centre tolerance at 640 px width (8)"
    )
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    ap.add_argument(
        "--save-views",
        type=Path,
        default=None,
        help="save every marker view of the first variant with its truth here (one .npz each), "
        "for bench_marker_detector.py",
    )
    args = ap.parse_args()
    results = []
    partial = args.out.with_suffix(".partial.jsonl") if args.out else None
    done: dict[int, dict[str, Any]] = {}
    if partial is not None and partial.exists():  # resume: seeds already measured
        for line in partial.read_text().splitlines():
            row = json.loads(line)
            if set(row.get("variants", {})) >= set(args.variants) or not row.get("picked_up"):
                done[int(row["seed"])] = row
    for seed in args.seeds:
        row = done.get(seed)
        if row is None:
            row = run_seed(seed, args.variants, args)
            if partial is not None:
                partial.parent.mkdir(parents=True, exist_ok=True)
                with partial.open("a") as f:
                    f.write(json.dumps(row) + "\n")
        results.append(row)
        print(f"seed {seed}: " + json.dumps(summarise([row], args.variants)), flush=True)
    report = {
        "seeds": args.seeds,
        "views": args.views,
        "facing_deg": args.facing,
        "false_px_at_640": args.false_px,
        "picked_up": sum(bool(r.get("picked_up")) for r in results),
        "summary": summarise(results, args.variants),
    }
    text = json.dumps(report, indent=1)
    print(text)
    if args.out is not None:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
