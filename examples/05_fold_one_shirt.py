"""Fold one T-shirt in the simulator: the paper's whole procedure (Fig. 1), one episode.

Drops the shirt on the table in a random crumpled configuration (``--seed``), picks it up at its
highest point, then scans, estimates the held point (Sec. V), regrasps greedily towards the
shoulders (Sec. III-B, VI) until both are held, verifies and folds; prints every step and writes
the episode record and a Table I style report (JSON + Markdown) into ``--out``.

Needs only the core install (MuJoCo renders headless through EGL). A coarse mesh
(``--edge-length 0.06``) and small images run several times faster than the default shirt.

    python examples/05_fold_one_shirt.py --seed 0 --out runs/one_shirt
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from clothfold.experiments import summarise_episodes, write_report
from clothfold.geodesic import mesh_geodesics
from clothfold.procedure import ProcedureConfig
from clothfold.sim import SimConfig
from clothfold.sim.episode import run_episode
from clothfold.sim.scene import resolve_mesh


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="runs/one_shirt")
    parser.add_argument("--edge-length", type=float, default=None, help="shirt mesh edge [m]")
    parser.add_argument("--image-size", type=int, nargs=2, default=None, metavar=("W", "H"))
    parser.add_argument("--views", type=int, default=8, help="stops per 360° scan")
    parser.add_argument("--max-grasps", type=int, default=20)
    args = parser.parse_args(argv)

    kw = {}
    if args.edge_length:
        kw["edge_length"] = args.edge_length
    if args.image_size:
        kw["image_width"], kw["image_height"] = args.image_size
    sim_config = SimConfig(**kw)
    t0 = time.perf_counter()
    record = run_episode(
        args.seed,
        sim_config=sim_config,
        config=ProcedureConfig(n_views=args.views, max_grasps=args.max_grasps),
    )
    for step in record.steps:
        extra = {k: v for k, v in step.info.items() if k in ("arm", "vertex", "success", "reason")}
        print(
            f"{step.kind:8s} robot {step.robot_time:6.1f} s  wall {step.wall_time:6.1f} s  {extra}"
        )
    summary = summarise_episodes([record], geodesics=mesh_geodesics(resolve_mesh(sim_config)))
    paths = write_report(summary, [record], args.out, title=f"clothfold, seed {args.seed}")
    result = {
        "success": record.success,
        "reason": record.reason,
        "grasps": record.grasps,
        "failed_grasps": record.failed_grasps,
        "robot_time_s": record.robot_time,
        "wall_time_s": time.perf_counter() - t0,
        "fold_quality": record.fold_quality,
        "report": str(Path(paths["markdown"])),
    }
    print(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
