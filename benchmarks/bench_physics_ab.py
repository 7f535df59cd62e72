"""Physics settings A/B at the episode level: the same seeds through the procedure per variant.

Prints one JSON object (and writes it to ``OUT/ab.json``): for every variant (timestep, CG
tolerance) the outcomes that matter for folding, side by side on the same seeds — markers decoded
per scan, grasp success, held-vertex error against the truth, verification against the truth, the
folds and their quality — and the cost: robot time, wall time, wall per robot second. Episodes are
saved as ``OUT/<variant>/seed_<s>.json`` as they end, so a rerun resumes. Variants and seeds run
interleaved over ``--jobs`` processes so that both see the same machine load.

    OMP_NUM_THREADS=1 python benchmarks/bench_physics_ab.py --seeds 0 1 2 3 4 5 6 7 \
        --max-grasps 6 --jobs 2 --out runs/physics_ab
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import functools
import json
import statistics
from pathlib import Path
from typing import Any

from clothfold.experiments import run_episodes, summarise_episodes
from clothfold.geodesic import mesh_geodesics
from clothfold.procedure import EpisodeRecord, ProcedureConfig
from clothfold.sim import SimConfig
from clothfold.sim.episode import run_episode
from clothfold.sim.scene import resolve_mesh

VARIANTS: dict[str, dict[str, float]] = {
    "2ms_tol1e-6": {"timestep": 0.002, "solver_tolerance": 1e-6},  # main's default
    "4ms_tol1e-5": {"timestep": 0.004, "solver_tolerance": 1e-5},
    "5ms_tol1e-5": {"timestep": 0.005, "solver_tolerance": 1e-5},
    "5ms_tol1e-5_air1": {"timestep": 0.005, "solver_tolerance": 1e-5, "air_damping": 1.0},
}
_STRIDE = 100_000


def _episode(job: int, *, names: list[str], max_grasps: int) -> EpisodeRecord:
    name, seed = names[job // _STRIDE], job % _STRIDE
    config = ProcedureConfig(max_grasps=max_grasps)
    return run_episode(seed, sim_config=SimConfig(**VARIANTS[name]), config=config)


def _median(values: list[float]) -> float | None:
    return round(statistics.median(values), 3) if values else None


def _variant_summary(records: list[dict[str, Any]], shoulders: Any, geodesics: Any) -> dict:
    summary = summarise_episodes(records, geodesics=geodesics, shoulders=shoulders)
    markers = [
        s["info"]["n_markers"]
        for r in records
        for s in r["steps"]
        if s["kind"] == "estimate" and "n_markers" in s["info"]
    ]
    grasps = [s for r in records for s in r["steps"] if s["kind"] == "grasp"]
    robot = [r["robot_time"] for r in records]
    wall = [r["wall_time"] for r in records]
    ious = [r["fold_quality"]["iou"] for r in records if r.get("fold_quality")]
    return {
        "episodes": len(records),
        "outcomes": [r["reason"] for r in records],
        "markers_per_scan_median": _median([float(m) for m in markers]),
        "markers_per_scan_mean": round(statistics.fmean(markers), 2) if markers else None,
        "grasps": len(grasps),
        "grasp_success_share": round(
            sum(bool(s["info"]["success"]) for s in grasps) / len(grasps), 3
        )
        if grasps
        else None,
        "estimation": summary.get("estimation"),
        "verification": summary.get("verification"),
        "folded": sum(bool(r["success"]) for r in records),
        "fold_iou_median": _median(ious),
        "robot_time_s_median": _median(robot),
        "wall_time_s_median": _median(wall),
        "wall_per_robot_s": round(sum(wall) / sum(robot), 2) if sum(robot) > 0 else None,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(8)))
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--max-grasps", type=int, default=6, help="grasp budget per episode")
    ap.add_argument("--jobs", type=int, default=2, help="parallel processes")
    ap.add_argument("--out", default="runs/physics_ab", help="episodes and ab.json (resumable)")
    args = ap.parse_args()

    out = Path(args.out)
    names = list(args.variants)
    todo, done = [], {}
    for i, name in enumerate(names):
        (out / name).mkdir(parents=True, exist_ok=True)
        for s in args.seeds:
            f = out / name / f"seed_{s}.json"
            if f.is_file():
                done[(name, s)] = json.loads(f.read_text())
            else:
                todo.append(i * _STRIDE + s)
    # interleave the variants so that each sees the same load
    todo.sort(key=lambda j: (j % _STRIDE, j // _STRIDE))

    def save(job: int, record: EpisodeRecord) -> None:
        name, seed = names[job // _STRIDE], job % _STRIDE
        d = record.to_dict()
        tmp = out / name / f".seed_{seed}.json.tmp"
        tmp.write_text(json.dumps(d))
        tmp.replace(out / name / f"seed_{seed}.json")
        done[(name, seed)] = d

    episode = functools.partial(_episode, names=names, max_grasps=args.max_grasps)
    run_episodes(episode, todo, jobs=args.jobs, progress=True, on_result=save)

    mesh = resolve_mesh(SimConfig())
    D = mesh_geodesics(mesh)
    result = {
        "seeds": args.seeds,
        "max_grasps": args.max_grasps,
        "variants": {n: VARIANTS[n] for n in names},
        "results": {
            n: _variant_summary([done[(n, s)] for s in args.seeds], mesh.shoulder_vertices, D)
            for n in names
        },
    }
    (out / "ab.json").write_text(json.dumps(result, indent=1, default=str))
    print(json.dumps(result, default=str))


if __name__ == "__main__":
    main()
