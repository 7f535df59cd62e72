"""Wall time of whole folding episodes in the simulator and where it goes (issue 7).

Prints one JSON object: per seed the outcome, robot (simulated) time and wall time, and the wall
time summed by step kind — ``scan`` (simulation + rendering of the 360° turn), ``estimate``
(perception: markers, cloud, normals, fold lines, Sec. V estimate), ``plan`` (segmentation,
pose sampling, scoring, reachability), ``grasp`` / ``release`` / ``pickup`` / ``verify`` / ``fold``
(simulation) — with medians over the seeds.

    OMP_NUM_THREADS=1 python benchmarks/bench_episode.py --seeds 0 1 2 [--edge-length 0.06]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict

import numpy as np

from clothfold.procedure import ProcedureConfig
from clothfold.sim import SimConfig
from clothfold.sim.episode import run_episode


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--edge-length", type=float, default=None)
    parser.add_argument("--views", type=int, default=8)
    parser.add_argument("--max-grasps", type=int, default=20)
    args = parser.parse_args(argv)
    sim = SimConfig(edge_length=args.edge_length) if args.edge_length else SimConfig()
    cfg = ProcedureConfig(n_views=args.views, max_grasps=args.max_grasps)
    runs = []
    for seed in args.seeds:
        t0 = time.perf_counter()
        rec = run_episode(seed, sim_config=sim, config=cfg)
        wall = time.perf_counter() - t0
        by_kind: dict[str, float] = defaultdict(float)
        for s in rec.steps:
            by_kind[s.kind] += s.wall_time
        runs.append(
            {
                "seed": seed,
                "success": rec.success,
                "reason": rec.reason,
                "grasps": rec.grasps,
                "robot_time_s": rec.robot_time,
                "wall_time_s": wall,
                "wall_by_step_s": dict(by_kind),
                "real_time_factor": rec.robot_time / wall if wall else None,
            }
        )
    kinds = sorted({k for r in runs for k in r["wall_by_step_s"]})
    out = {
        "mesh_edge_length": args.edge_length,
        "views": args.views,
        "median_wall_time_s": float(np.median([r["wall_time_s"] for r in runs])),
        "median_robot_time_s": float(np.median([r["robot_time_s"] for r in runs])),
        "median_wall_by_step_s": {
            k: float(np.median([r["wall_by_step_s"].get(k, 0.0) for r in runs])) for k in kinds
        },
        "runs": runs,
    }
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
