"""Example 04 — pick the crumpled shirt up and scan it in the simulator (Sec. III-B, IV-B).

Drops the T-shirt onto the table in a random crumpled configuration (``--seed``), picks it up at
its highest point with one arm, turns it 360° in ``--views`` stops in front of the head camera
while the free arm's forearm camera moves up and down, and saves every view as PNGs: the RGB
image with the detected ArUco markers drawn, the depth image (colour-mapped) and the cloth mask.
Prints one line per view (camera, shadows, markers detected / visible in ground truth) and a JSON
summary at the end.

Needs the simulator (MuJoCo with EGL rendering).

    python examples/04_sim_scan.py --out out_04 --views 8
    python examples/04_sim_scan.py --out out_04 --views 2 --edge-length 0.06 --width 320  # fast
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from clothfold import detect_markers
from clothfold.sim import SimConfig, SimRobot, TruthRecorder


def depth_to_png(depth: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Colour-map the cloth depth (near = warm); non-cloth pixels black. (H, W, 3) BGR."""
    out = np.zeros((*depth.shape, 3), np.uint8)
    valid = mask & np.isfinite(depth)
    if valid.any():
        d = depth[valid]
        lo, hi = float(d.min()), float(d.max())
        scaled = np.zeros(depth.shape, np.uint8)
        scaled[valid] = np.clip(255 * (1 - (d - lo) / max(hi - lo, 1e-6)), 0, 255).astype(np.uint8)
        out = cv2.applyColorMap(scaled, cv2.COLORMAP_JET)
        out[~valid] = 0
    return out


def main(argv: Sequence[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out_04"), help="output directory")
    ap.add_argument("--views", type=int, default=8, help="stops of the 360° turn")
    ap.add_argument("--seed", type=int, default=0, help="seed of the crumpled configuration")
    ap.add_argument("--edge-length", type=float, default=None, help="shirt mesh edge [m]")
    ap.add_argument("--width", type=int, default=640, help="image width [px] (height 3/4)")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    cfg = SimConfig(
        edge_length=args.edge_length, image_width=args.width, image_height=args.width * 3 // 4
    )
    robot = SimRobot(cfg)
    robot.reset(args.seed)
    arm = robot.pick_up_highest_point()
    summary: dict = {"seed": args.seed, "arm": arm, "fault": robot.fault, "views": []}
    if arm is None:
        print("pick-up failed:", robot.fault or "no grasp")
        return summary
    truths = TruthRecorder()  # the ground truth of every view, for the "visible" column
    robot.add_truth_observer(truths)
    views = robot.scan(arm, args.views)
    known = np.asarray(robot.scene.mesh.marker_ids)
    args.out.mkdir(parents=True, exist_ok=True)
    for i, v in enumerate(views):
        det = detect_markers(v.rgb, known_ids=known)
        bgr = np.ascontiguousarray(v.rgb[..., ::-1])
        if len(det):
            cv2.aruco.drawDetectedMarkers(
                bgr, list(det.corners.astype(np.float32)[:, None]), det.ids.astype(np.int32)
            )
        tag = f"{i:02d}_{v.camera}{'_shadows' if v.shadows else ''}"
        cv2.imwrite(str(args.out / f"{tag}_rgb.png"), bgr)
        cv2.imwrite(str(args.out / f"{tag}_depth.png"), depth_to_png(v.depth, v.mask))
        cv2.imwrite(str(args.out / f"{tag}_mask.png"), v.mask.astype(np.uint8) * 255)
        n_vis = int(np.count_nonzero(truths[v]["marker_visible"]))
        print(f"{tag:28s} markers detected {len(det):2d}, visible (truth) {n_vis:2d}")
        summary["views"].append(
            {
                "camera": v.camera,
                "shadows": v.shadows,
                "detected": det.ids.tolist(),
                "visible": truths[v]["visible_marker_ids"].tolist(),
            }
        )
    summary.update(
        held_vertices=robot.truth()["held_vertices"][arm],
        robot_time=round(robot.time, 3),
        wall_time=round(time.perf_counter() - t0, 2),
        fault=robot.fault,
    )
    print(json.dumps({k: summary[k] for k in ("arm", "held_vertices", "robot_time", "wall_time")}))
    return summary


if __name__ == "__main__":
    main()
