"""Marker detector settings compared offline on saved scan views, against the simulator's truth.

Paper Sec. IV-A: the scan decodes the ArUco markers printed on the shirt. How many it decodes of
those it could see is a property of the rendered cloth *and* of the detector; this benchmark holds
the cloth fixed and varies the detector. ``bench_marker_recall.py --save-views DIR`` saves every
marker view of a scan (RGB, depth, camera, and the truth of each marker: pixel, visible, facing,
whole square in view); here every ``--variant NAME key=value ...`` runs
the scan's detection (:meth:`clothfold.perception.ScanPerceiver.detect`: ArUco, one detection
per id) with those :class:`cv2.aruco.DetectorParameters` overrides on top of
:data:`clothfold.perception.CLOTH_MARKER_PARAMETERS` (``key=value`` pairs; ``passes=a,b`` runs the
named variants one after the other and keeps, per id, the first one's detection: a multi-pass
detector; ``bent=1`` adds the bent-marker pass, ``detect_markers(bent=True)``, which the scan
runs by default: a variant without it is ArUco alone). The scores are
``bench_marker_recall.py``'s: recall per view and camera, whole-square
recall, recall per scan (unique ids decoded / decodable over the scan), wrong ids per view, and
the median detection time per view; and per scan the recall of the ids whose whole square is in
some view, and their share of the decodable ids — what a detector that needs the whole square
can reach at most.

Run:

    .venv/bin/python benchmarks/bench_marker_detector.py --views runs/views \\
        --variant default --variant bent bent=1 --out runs/det.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_marker_recall import _score, add_counts

from clothfold.garment import MARKER_DICTIONARY
from clothfold.perception import CLOTH_MARKER_PARAMETERS, MarkerDetections, ScanPerceiver


def _value(text: str) -> Any:
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def parse_variants(specs: list[list[str]]) -> dict[str, dict[str, Any]]:
    """``[[name, key=value, ...], ...]`` -> ``{name: {key: value}}``."""
    out: dict[str, dict[str, Any]] = {}
    for spec in specs:
        name, *pairs = spec
        fields: dict[str, Any] = {}
        for pair in pairs:
            key, sep, value = pair.partition("=")
            if not sep:
                raise SystemExit(f"--variant {name}: expected key=value, got {pair!r}")
            fields[key] = value.split(",") if key == "passes" else _value(value)
        out[name] = fields
    return out


def _detect_once(rgb: np.ndarray, fields: dict[str, Any], known: np.ndarray) -> MarkerDetections:
    """The scan's detection (:meth:`ScanPerceiver.detect`) with these settings."""
    params = {**CLOTH_MARKER_PARAMETERS, **fields}
    bent = bool(params.pop("bent", 0))
    perceiver = ScanPerceiver(
        known, dictionary=MARKER_DICTIONARY, marker_parameters=params, bent_markers=bent
    )
    return perceiver.detect(SimpleNamespace(rgb=rgb))  # type: ignore[arg-type]


def detect(
    rgb: np.ndarray, name: str, variants: dict[str, dict[str, Any]], known: np.ndarray
) -> MarkerDetections:
    fields = variants[name]
    if "passes" not in fields:
        return _detect_once(rgb, fields, known)
    ids: list[int] = []
    corners: list[np.ndarray] = []
    centres: list[np.ndarray] = []
    for sub in fields["passes"]:
        d = _detect_once(rgb, variants[sub], known)
        for i, c, m in zip(d.ids, d.corners, d.centres, strict=True):
            if int(i) not in ids:
                ids.append(int(i))
                corners.append(c)
                centres.append(m)
    order = np.argsort(ids, kind="stable")
    return MarkerDetections(
        ids=np.asarray(ids, dtype=np.int64)[order],
        corners=np.asarray(corners, dtype=float).reshape(-1, 4, 2)[order],
        centres=np.asarray(centres, dtype=float).reshape(-1, 2)[order],
        rejected_ids=np.zeros(0, dtype=np.int64),
        rejected_corners=np.zeros((0, 4, 2)),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--views", type=Path, required=True, help="bench_marker_recall --save-views")
    ap.add_argument(
        "--variant",
        nargs="+",
        action="append",
        metavar="NAME [key=value ...]",
        default=None,
        help="a detector variant (repeatable); default: 'default' only",
    )
    ap.add_argument("--facing", type=float, default=60.0, help="decodable within [deg] (60)")
    ap.add_argument("--false-px", type=float, default=8.0, help="centre tolerance at 640 px (8)")
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    args = ap.parse_args()
    variants = parse_variants(args.variant or [["default"]])
    for name, fields in variants.items():
        for sub in fields.get("passes", []):
            if sub not in variants or "passes" in variants[sub]:
                raise SystemExit(f"--variant {name}: pass {sub!r} is not a single variant")
    files = sorted(args.views.glob("*.npz"))
    if not files:
        raise SystemExit(f"--views {args.views}: no .npz views")
    facing_cos = float(np.cos(np.deg2rad(args.facing)))
    counts = {n: defaultdict(lambda: defaultdict(int)) for n in variants}
    scans = {n: defaultdict(lambda: [set(), set(), set()]) for n in variants}
    cost: dict[str, list[float]] = {n: [] for n in variants}
    for f in files:
        z = np.load(f)
        truth = {k: z[k] for k in z.files}
        view = SimpleNamespace(
            intrinsics=z["intrinsics"], depth=z["depth"], camera_pose=z["camera_pose"]
        )
        known = np.asarray(z["marker_ids"], dtype=np.int64)  # the printed ids
        cam = str(z["camera"])
        scale = z["rgb"].shape[1] / 640.0
        for name in variants:
            t0 = time.perf_counter()
            det = detect(z["rgb"], name, variants, known)
            cost[name].append(time.perf_counter() - t0)
            s = _score(view, truth, det, facing_cos, args.false_px * scale)  # type: ignore[arg-type]
            add_counts(counts[name][cam], s)
            sc = scans[name][int(z["seed"])]
            sc[0] |= set(s["decodable"])
            sc[1] |= set(s["decoded"])
            facing = truth["marker_facing"] >= facing_cos
            sc[2] |= {int(i) for i in truth["marker_ids"][truth["marker_whole_visible"] & facing]}
    summary: dict[str, Any] = {}
    for name, fields in variants.items():
        per_scan = [len(ok & dec) / len(dec) for dec, ok, _ in scans[name].values() if dec]
        whole_scan = [len(ok & wh) / len(wh) for _, ok, wh in scans[name].values() if wh]
        ceiling = [len(wh & dec) / len(dec) for dec, _, wh in scans[name].values() if dec]
        cams = {cam: dict(c) for cam, c in counts[name].items()}
        views = sum(c["views"] for c in cams.values())
        summary[name] = {
            "fields": fields,
            "recall_per_view": {
                cam: round(c["decoded"] / c["decodable"], 3) for cam, c in cams.items()
            },
            "recall_whole_per_view": {
                cam: round(c["whole_decoded"] / c["whole"], 3) for cam, c in cams.items()
            },
            "recall_per_scan_mean": round(float(np.mean(per_scan)), 3),
            "recall_per_scan_min": round(float(np.min(per_scan)), 3),
            "recall_whole_per_scan_mean": round(float(np.mean(whole_scan)), 3),
            "whole_share_per_scan_mean": round(float(np.mean(ceiling)), 3),
            "wrong_ids_per_view": round(sum(c["wrong"] for c in cams.values()) / views, 3),
            "detect_s_median": round(float(np.median(cost[name])), 4),
            "counts_per_camera": cams,
        }
        row = summary[name]
        print(
            f"{name:>14}: per view {row['recall_per_view']}, whole {row['recall_whole_per_view']}, "
            f"per scan {row['recall_per_scan_mean']} (min {row['recall_per_scan_min']}), wrong "
            f"{row['wrong_ids_per_view']}/view, {1000 * row['detect_s_median']:.1f} ms; of the "
            f"ids whole in some view {row['recall_whole_per_scan_mean']}, which are "
            f"{row['whole_share_per_scan_mean']} of the decodable ones",
            flush=True,
        )
    report = {
        "views": str(args.views),
        "files": len(files),
        "scans": len(next(iter(scans.values()))),
        "facing_deg": args.facing,
        "false_px_at_640": args.false_px,
        "summary": summary,
    }
    if args.out is not None:
        args.out.write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
