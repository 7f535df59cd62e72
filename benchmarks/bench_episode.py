"""Wall time of whole folding episodes in the simulator and where it goes (issue 7).

Prints one JSON object: per seed the outcome, robot (simulated) time and wall time, and the wall
and robot time summed by step kind — ``scan`` (simulation + rendering of the 360° turn),
``estimate`` (perception of the scan: markers, cloud, normals, fold lines, and the Sec. V
estimate), ``turn`` / ``look`` (turning a grasp point to the camera and looking again,
``ProcedureConfig.reobserve``: simulation, rendering and perception), ``plan`` (segmentation, pose
sampling, scoring, reachability), ``grasp`` / ``release`` / ``pickup`` / ``verify`` / ``fold``
(simulation) — with medians over the seeds. Either runs the episodes or reads them from the
``report.json`` of a ``clothfold fold`` run (e.g. the 20-episode Table I). The machine's speed
varies between days (on the project's 2-core machine by up to a factor of two), so two runs'
wall times compare across days through ``wall_per_robot_second_by_step``: the wall time per
simulated second of each step kind, pooled over the runs; for the step kinds whose code did not
change between the two runs (e.g. grasp, verify, pick-up) the ratio measures the machine:

    OMP_NUM_THREADS=1 python benchmarks/bench_episode.py --seeds 0 1 2 [--edge-length 0.06]
    python benchmarks/bench_episode.py --report runs/table1/report.json
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from typing import Any

import numpy as np


def _run(rec: Any, wall: float | None = None) -> dict:
    rec = rec if isinstance(rec, dict) else rec.to_dict()
    by_kind: dict[str, float] = defaultdict(float)
    robot_by_kind: dict[str, float] = defaultdict(float)
    for s in rec["steps"]:
        by_kind[s["kind"]] += s["wall_time"]
        robot_by_kind[s["kind"]] += s["robot_time"]
    wall = rec["wall_time"] if wall is None else wall
    return {
        "seed": rec.get("seed"),
        "success": rec["success"],
        "reason": rec["reason"],
        "grasps": rec["grasps"],
        "robot_time_s": rec["robot_time"],
        "wall_time_s": wall,
        "wall_by_step_s": dict(by_kind),
        "robot_by_step_s": dict(robot_by_kind),
        "wall_per_robot_second": wall / rec["robot_time"] if rec["robot_time"] else None,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--edge-length", type=float, default=None)
    parser.add_argument("--views", type=int, default=8)
    parser.add_argument("--max-grasps", type=int, default=20)
    parser.add_argument("--report", default=None, help="read the episodes of this report.json")
    args = parser.parse_args(argv)
    runs = []
    if args.report:
        runs = [_run(r) for r in json.loads(open(args.report).read())["episodes"]]
    else:
        from clothfold.procedure import ProcedureConfig
        from clothfold.sim import SimConfig
        from clothfold.sim.episode import run_episode

        sim = SimConfig(edge_length=args.edge_length) if args.edge_length else SimConfig()
        cfg = ProcedureConfig(n_views=args.views, max_grasps=args.max_grasps)
        for seed in args.seeds:
            t0 = time.perf_counter()
            rec = run_episode(seed, sim_config=sim, config=cfg)
            runs.append(_run(rec, time.perf_counter() - t0))
    kinds = sorted({k for r in runs for k in r["wall_by_step_s"]})
    out = {
        "source": args.report or "episodes run here",
        "mesh_edge_length": None if args.report else args.edge_length,
        "views": None if args.report else args.views,
        "median_wall_time_s": float(np.median([r["wall_time_s"] for r in runs])),
        "median_robot_time_s": float(np.median([r["robot_time_s"] for r in runs])),
        "median_wall_by_step_s": {
            k: float(np.median([r["wall_by_step_s"].get(k, 0.0) for r in runs])) for k in kinds
        },
        "share_of_wall_by_step": {
            k: float(
                sum(r["wall_by_step_s"].get(k, 0.0) for r in runs)
                / sum(r["wall_time_s"] for r in runs)
            )
            for k in kinds
        },
        "wall_per_robot_second_by_step": {
            k: float(
                sum(r["wall_by_step_s"].get(k, 0.0) for r in runs)
                / sum(r["robot_by_step_s"].get(k, 0.0) for r in runs)
            )
            for k in kinds
            if sum(r["robot_by_step_s"].get(k, 0.0) for r in runs) > 0
        },
        "runs": runs,
    }
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
