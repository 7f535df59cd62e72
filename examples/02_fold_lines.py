"""Fold lines and point-cloud segmentation on synthetic data (paper Sec. VI-A, Fig. 3(a)-(b)).

A sheet hangs in accordion folds (vertical folds, a zig-zag seen from above, as Fig. 3(c)) with
ArUco markers on its panels; it is ray-cast into an RGB / depth image. The script

1. detects the markers and the fold lines (shadow filter + Hough + marker filter) and draws them
   on the image (``fold_lines.png``, Fig. 3(a)); it does the same on a flat textured cloth with
   two shadow lines (``fold_lines_flat.png``);
2. lifts the lines onto RANSAC tangent planes, segments the cloud at the two folds nearest to a
   grasp point on the middle panel and plots the part to grasp (light) against the rest (red),
   with the 3D fold lines in green (``segmentation.png``, Fig. 3(b)).

Needs only the core dependencies plus matplotlib (Agg backend). Run::

    .venv/bin/python examples/02_fold_lines.py --out out_02
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from clothfold.perception import (
    depth_to_points,
    detect_fold_lines,
    detect_markers,
    lift_fold_lines,
    segment_by_fold_lines,
)
from clothfold.perception.synthetic import (
    accordion_curtain,
    look_at,
    render_accordion,
    synthetic_cloth_image,
)


def draw(rgb, lines, detections):
    """RGB image with the marker quads (blue) and fold lines (green) drawn on it."""
    bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    if len(detections):
        quads = [c.reshape(1, 4, 2).astype(np.float32) for c in detections.corners]
        cv2.aruco.drawDetectedMarkers(bgr, quads, detections.ids.astype(np.int32))
    for ln in lines:
        p0 = tuple(np.round(ln.p0).astype(int).tolist())
        p1 = tuple(np.round(ln.p1).astype(int).tolist())
        cv2.line(bgr, p0, p1, (40, 200, 40), 2, cv2.LINE_AA)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("fold_lines_out"))
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    # -- the hanging accordion sheet (Fig. 3) ----------------------------------------------
    curtain = accordion_curtain(5, marker_ids=[3, 4, 5, 6, 7])
    view = render_accordion(curtain, look_at([0.15, -1.0, 1.05], [0.0, 0.05, 0.95]), rng=args.seed)
    det = detect_markers(view.rgb)
    lines2d = detect_fold_lines(view.rgb, mask=view.mask, marker_corners=det.corners)
    plt.imsave(args.out / "fold_lines.png", draw(view.rgb, lines2d, det))

    points = depth_to_points(
        view.depth, view.intrinsics, mask=view.mask, camera_pose=view.camera_pose
    )
    lines3d = lift_fold_lines(lines2d, points, view, rng=args.seed)
    grasp = curtain.panel_point(2, 0.5, 0.4)
    part = segment_by_fold_lines(points, grasp, lines3d, radius=None)

    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    sub = np.random.default_rng(args.seed).permutation(len(points))[:6000]
    p, k = points[sub], part[sub]
    ax.scatter(*p[~k].T, s=1, c="tab:red", label="other parts")
    ax.scatter(*p[k].T, s=1, c="0.8", edgecolors="0.5", linewidths=0.1, label="part to grasp")
    for ln in lines3d:
        seg = np.stack([ln.a, ln.end])
        ax.plot(*seg.T, c="tab:green", lw=3)
    ax.scatter(*grasp, s=60, c="k", marker="x", label="grasp point")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.view_init(elev=35, azim=-70)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("Sec. VI-A: cloud cut at the two nearest folds")
    fig.savefig(args.out / "segmentation.png", dpi=100)
    plt.close(fig)

    # -- a flat textured cloth with two shadow lines ----------------------------------------
    flat = synthetic_cloth_image(folds=[(30, 20), (110, -60)], rng=args.seed)
    fdet = detect_markers(flat.image)
    flines = detect_fold_lines(flat.image, mask=flat.mask, marker_corners=fdet.corners)
    plt.imsave(args.out / "fold_lines_flat.png", draw(flat.image, flines, fdet))

    summary = {
        "markers": det.ids.tolist(),
        "fold_lines_2d": len(lines2d),
        "fold_lines_3d": len(lines3d),
        "part_points": int(part.sum()),
        "cloud_points": len(points),
        "flat_fold_lines": [round(float(np.degrees(ln.angle)), 2) for ln in flines],
        "files": sorted(p.name for p in args.out.glob("*.png")),
    }
    print(json.dumps(summary))
    return summary


if __name__ == "__main__":
    main()
