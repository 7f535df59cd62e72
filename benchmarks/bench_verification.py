"""Verification (paper Sec. III-B step 7) against the simulator's truth, per scene variant.

Runs folding episodes up to their first verification and prints one JSON object: per seed the
verification's estimates, whether they passed, the vertices each gripper truly held and their
geodesic distance to the nearest shoulder; a passed verification goes on to the fold and reports
its quality. ``--hold-width`` sets ``SimConfig.hold_width`` (the grippers' spacing for the fold;
"none" keeps their spacing after the last grasp; the presentation for verification spreads them
to ``SimConfig.verify_hold_width``), so variants can be
compared on the same seeds (the simulator is deterministic: up to the first verification both
variants run the same episode):

    OMP_NUM_THREADS=1 python benchmarks/bench_verification.py --seeds 11 16 --hold-width none
    OMP_NUM_THREADS=1 python benchmarks/bench_verification.py --seeds 11 16 --hold-width 0.24

"Truly at the shoulders": each gripper holds a vertex within ``--true-tolerance`` (geodesic) of a
different shoulder.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np


class _Stop(Exception):
    pass


def _episode(seed: int, hold_width: float | None, max_grasps: int, tol: float) -> dict[str, Any]:
    from clothfold.geodesic import geodesic_distances
    from clothfold.procedure import ProcedureConfig
    from clothfold.sim import SimConfig, run_episode

    steps: list[Any] = []

    def on_step(step: Any) -> None:
        steps.append(step)
        if step.kind == "verify" and not step.info.get("ok"):
            raise _Stop

    cfg = SimConfig(hold_width=hold_width)
    t0 = time.perf_counter()
    record = None
    try:
        record = run_episode(
            seed, sim_config=cfg, config=ProcedureConfig(max_grasps=max_grasps), on_step=on_step
        )
    except _Stop:
        pass
    wall = time.perf_counter() - t0
    from clothfold.garment import load_tshirt_mesh

    mesh = load_tshirt_mesh()
    shoulders = list(mesh.shoulder_vertices)
    D = np.asarray(geodesic_distances(mesh.vertices, mesh.faces, shoulders)).reshape(
        len(shoulders), -1
    )
    out: dict[str, Any] = {"seed": seed, "hold_width": hold_width, "wall_s": wall}
    ver = [s for s in steps if s.kind == "verify"]
    if not ver:
        out["verify"] = None
    else:
        info = ver[0].info
        true_held = info.get("true_held") or {}
        dist = {
            a: (None if not v else [float(D[k, v].min()) for k in range(len(shoulders))])
            for a, v in true_held.items()
        }
        truly = all(dist.get(a) for a in ("left", "right")) and (
            (dist["left"][0] <= tol and dist["right"][1] <= tol)
            or (dist["left"][1] <= tol and dist["right"][0] <= tol)
        )
        out["verify"] = {
            "ok": bool(info.get("ok")),
            "held": info.get("held"),
            "at_shoulder": info.get("at_shoulder"),
            "n_views": info.get("n_views"),
            "true_distance_to_shoulders_m": dist,
            "truly_at_shoulders": bool(truly),
            "grasps_before": sum(1 for s in steps[: steps.index(ver[0])] if s.kind == "grasp"),
        }
    if record is not None:
        out["reason"] = record.reason
        out["fold_quality"] = record.fold_quality
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, nargs="+", default=[11, 16])
    parser.add_argument("--hold-width", default="none", help="metres, or 'none'")
    parser.add_argument("--max-grasps", type=int, default=15)
    parser.add_argument("--true-tolerance", type=float, default=0.05)
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args(argv)
    hw = None if args.hold_width.lower() == "none" else float(args.hold_width)
    jobs = [(s, hw, args.max_grasps, args.true_tolerance) for s in args.seeds]
    if args.jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(args.jobs) as pool:
            runs = list(pool.map(_episode, *zip(*jobs, strict=True)))
    else:
        runs = [_episode(*j) for j in jobs]
    checked = [r["verify"] for r in runs if r["verify"] is not None]
    summary = {
        "hold_width": hw,
        "runs": runs,
        "verifications": len(checked),
        "truly_at_shoulders": sum(v["truly_at_shoulders"] for v in checked),
        "passed": sum(v["ok"] for v in checked),
        "passed_when_truly": sum(v["ok"] and v["truly_at_shoulders"] for v in checked),
        "passed_when_not": sum(v["ok"] and not v["truly_at_shoulders"] for v in checked),
    }
    print(json.dumps(summary, indent=1, default=float))
    return summary


if __name__ == "__main__":
    main()
