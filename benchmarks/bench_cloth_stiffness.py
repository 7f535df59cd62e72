"""The cloth's stiffness (``SceneConfig.young``): how the shirt hangs and how a heap settles.

MuJoCo compiles a flex's stretch (``flex_stiffness``) and bending (``flex_bending``) stiffness
linearly in Young's modulus, so scaling both arrays of a loaded model by ``k`` is exactly the
scene built with ``young * k``; this benchmark does that on saved states of the default scene and
measures, for every ``--scales`` value:

``--young`` builds the scene with another modulus, so that states saved with it load (a state is
refused by a scene with another fingerprint); the scales are relative to it.

* **hanging**: from each ``hanging`` state of the packaged library (one gripper holding), after
  ``--settle`` seconds: the cloth's edge strain against the rest mesh (mean, 95th percentile,
  largest: the held triangle) and how far the shirt hangs below the gripper;
* **heap** (with ``--from-runs``): from the state saved after every ``fold`` step of
  ``clothfold fold --save-states`` runs (the final cloth on the table), after ``--settle``
  seconds: the fold check's IoU with the ideal outline, the share of the shirt within its 6 cm of
  the table and the median vertex height. A heap that stands because the coarse mesh's stretch
  stiffness locks it settles when that stiffness is lowered; ``--only stretch`` or
  ``--only bending`` scales one of the two.

Prints JSON lines (one per state and scale) and a summary, and writes them to ``--out``.

    OMP_NUM_THREADS=1 MUJOCO_GL=egl .venv/bin/python benchmarks/bench_cloth_stiffness.py \\
        --scales 1 0.5 0.2 --from-runs runs/table1 --out runs/cloth_stiffness.json
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from bench_fold_states import fold_step_states  # the benchmarks' directory is on sys.path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scales", type=float, nargs="+", default=[1.0, 0.5, 0.2])
    ap.add_argument("--only", choices=("both", "stretch", "bending"), default="both")
    ap.add_argument(
        "--young",
        type=float,
        default=None,
        help="build the scene with this Young's modulus (the states' own; default: the default's)",
    )
    ap.add_argument("--settle", type=float, default=3.0, help="simulated seconds per state")
    ap.add_argument("--from-runs", nargs="+", default=None, metavar="RUN")
    ap.add_argument("--no-hanging", action="store_true", help="skip the hanging states")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    if any(k <= 0 for k in args.scales):
        ap.error("--scales: expected positive factors")
    if args.young is not None and not args.no_hanging:
        ap.error("--young: the packaged hanging states are of the default scene; add --no-hanging")
    from clothfold.experiments import fold_quality
    from clothfold.sim import SimConfig, SimRobot, SimState
    from clothfold.sim.episode import ideal_fold_outline
    from clothfold.sim.scenarios import library_states

    robot = SimRobot(SimConfig() if args.young is None else SimConfig(young=args.young))
    m = robot.model
    stiffness, bending = m.flex_stiffness.copy(), m.flex_bending.copy()
    mesh = robot.scene.mesh
    E = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False).edges_unique
    rest = np.linalg.norm(mesh.vertices[E[:, 0]] - mesh.vertices[E[:, 1]], axis=1)
    top = robot.config.table_top
    outline = ideal_fold_outline(getattr(mesh, "size", "M"))
    jobs: list[tuple[str, Path]] = []
    if not args.no_hanging:
        jobs += [("hanging", p) for p in library_states("hanging")]
    if args.from_runs:
        jobs += [("heap", p) for p in fold_step_states(args.from_runs, after=True)]
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    for kind, path in jobs:
        state = SimState.load(path)
        for k in args.scales:
            robot.load_state(state)
            m.flex_stiffness[:] = stiffness * (k if args.only != "bending" else 1.0)
            m.flex_bending[:] = bending * (k if args.only != "stretch" else 1.0)
            robot.physics.settle(args.settle, min_time=args.settle)
            v = robot.truth(markers=False)["cloth_vertices"]
            row: dict[str, Any] = {"kind": kind, "state": str(path), "scale": k}
            if kind == "hanging":
                strain = np.linalg.norm(v[E[:, 0]] - v[E[:, 1]], axis=1) / rest - 1.0
                arm = next(a for a in ("left", "right") if robot.holding(a))
                row.update(
                    strain_mean=round(float(strain.mean()), 4),
                    strain_p95=round(float(np.percentile(strain, 95)), 4),
                    strain_max=round(float(strain.max()), 4),
                    hanging_m=round(float(robot.gripper_pose(arm)[2, 3] - v[:, 2].min()), 3),
                )
            else:
                q = fold_quality(v, mesh.faces, table_height=top, outline_size=outline)
                row.update(
                    iou=round(float(q["iou"]), 4),
                    on_table=round(float(q["on_table"]), 3),
                    off_table=round(float(q["off_table"]), 3),
                    median_height_m=round(float(np.median(v[:, 2] - top)), 4),
                )
            rows.append(row)
            print(json.dumps(row), flush=True)
    m.flex_stiffness[:], m.flex_bending[:] = stiffness, bending
    summary: dict[str, Any] = {}
    for k in args.scales:
        for kind, keys in (
            ("hanging", ("strain_mean", "strain_p95", "strain_max", "hanging_m")),
            ("heap", ("iou", "on_table", "median_height_m")),
        ):
            sel = [r for r in rows if r["kind"] == kind and r["scale"] == k]
            if sel:
                s = {key: round(float(np.median([r[key] for r in sel])), 4) for key in keys}
                if kind == "heap":
                    s["iou_ge_0.6"] = sum(r["iou"] >= 0.6 for r in sel)
                summary[f"{kind} x{k:g}"] = {"n": len(sel), "median": s}
    out = {
        "scales": args.scales,
        "only": args.only,
        "young": robot.config.young,
        "summary": summary,
        "wall_s": round(time.perf_counter() - t0, 1),
        "rows": rows,
    }
    print(json.dumps(summary, indent=1))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
