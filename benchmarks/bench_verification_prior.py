"""Verification with and without the holder's scan estimate as prior, on the loop's own states.

For every ``verify`` step of ``clothfold fold --save-states`` run directories: the holder's last
scan is replayed from the state saved before it (the simulator is deterministic: the replayed
estimate is checked against the record's), then the state saved before the verification is
loaded, the shirt presented (Sec. III-B step 7) and both held vertices estimated jointly from
the same views twice — with a uniform prior (the default) and with the scan estimate's cost as
the prior of the holder's vertex (``ProcedureConfig.verify_prior``). Each decision is scored
against the truth (each gripper within 5 cm, geodesic, of a different shoulder) at several
decision tolerances and two thresholds.

Prints one JSON object (true and false positives per variant, tolerance and threshold; the
rows) and writes it to ``--out``.

    OMP_NUM_THREADS=1 MUJOCO_GL=egl .venv/bin/python benchmarks/bench_verification_prior.py \\
        --runs runs/t1_main --jobs 2 --out runs/verification_prior.json
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import time
from pathlib import Path
from typing import Any

from clothfold._pool import process_pool

TOLERANCES = (0.04, 0.05, 0.06, 0.075, 0.1)
THRESHOLDS = (0.05, 0.5)
_CTX: dict[str, Any] = {}


def verifications(runs: list[str]) -> list[dict[str, Any]]:
    """One job per ``verify`` step: the states before it and before the holder's last scan."""
    jobs = []
    for run in runs:
        for f in sorted(Path(run, "episodes").glob("seed_*.json"), key=lambda p: int(p.stem[5:])):
            d = json.loads(f.read_text())
            steps, seed = d["steps"], int(d["seed"])
            saved = {
                int(p.name[:3]): str(p) for p in Path(run, "states", f"seed_{seed}").glob("*.npz")
            }
            if not saved:
                raise SystemExit(f"--runs: {run} has no states of seed {seed} (--save-states)")
            for kv, step in enumerate(steps):
                if step["kind"] != "verify":
                    continue
                ks = max(k for k in range(kv) if steps[k]["kind"] == "scan")
                holder = steps[ks]["info"]["arm"]
                target = None  # what the holder aimed at when it grasped (None: picked up)
                for st in steps[:ks]:
                    i = st["info"]
                    if st["kind"] == "pickup" or (st["kind"] == "release" and i["arm"] == holder):
                        target = None
                    if st["kind"] == "grasp" and i["arm"] == holder and i["success"]:
                        target = int(i["vertex"])
                jobs.append(
                    {
                        "run": run,
                        "seed": seed,
                        "k_verify": kv,
                        "holder": holder,
                        "target": target,
                        "procedure": d["config"]["procedure"],
                        "before_scan": saved[ks - 1],
                        "before_verify": saved[kv - 1],
                        "recorded_estimate": steps[ks + 1]["info"].get("vertex"),
                        "recorded_ok": step["info"]["ok"],
                    }
                )
    return jobs


def _tools() -> dict[str, Any]:
    if not _CTX:
        from clothfold.geodesic import mesh_geodesics
        from clothfold.sim import SimRobot
        from clothfold.sim.calibration import marker_estimator

        robot = SimRobot()
        mesh = robot.scene.mesh
        D = mesh_geodesics(mesh)
        _CTX.update(robot=robot, mesh=mesh, D=D, estimator=marker_estimator(mesh, D))
    return _CTX


def _run(job: dict[str, Any]) -> dict[str, Any]:
    from clothfold.experiments import held_at_shoulders
    from clothfold.procedure import ProcedureConfig, build_procedure
    from clothfold.sim import SimState

    t0 = time.perf_counter()
    ctx = _tools()
    robot, mesh, D, est = ctx["robot"], ctx["mesh"], ctx["D"], ctx["estimator"]
    shoulders = list(mesh.shoulder_vertices)
    cfg = ProcedureConfig(
        **{k: tuple(v) if isinstance(v, list) else v for k, v in job["procedure"].items()}
    )
    proc = build_procedure(robot, mesh, geodesics=D, config=cfg, scorer=None, estimator=est)
    holder = job["holder"]
    robot.load_state(SimState.load(job["before_scan"]))
    scan = est(proc.perceive(robot.scan(holder, cfg.n_views), holder), job["target"])
    robot.load_state(SimState.load(job["before_verify"]))
    truth = robot.truth(markers=False)["held_vertices"]
    views = robot.present_for_verification()
    obs = {a: proc.perceive(views, a) for a in ("left", "right")}
    row: dict[str, Any] = {
        k: job[k] for k in ("run", "seed", "k_verify", "holder", "recorded_estimate", "recorded_ok")
    }
    row.update(
        scan_estimate=None if scan is None else int(scan.vertex),
        true_held=truth,
        truly_at_shoulders=held_at_shoulders(truth, D, shoulders),
    )
    priors = {
        "uniform": None,
        "scan": None
        if scan is None
        else tuple(scan.cost if a == holder else None for a in ("left", "right")),
    }
    for name, prior in priors.items():
        pair = est.estimate_pair(obs["left"], obs["right"], prior_cost=prior)
        row[name] = (
            None
            if pair is None
            else {
                "held": [int(v) for v in pair.vertices],
                "p_both": {str(t): float(pair.mass_at(shoulders, D, t)) for t in TOLERANCES},
                # the run's own decision rule (its verify_tolerance and verify_threshold)
                "ok": bool(
                    pair.mass_at(shoulders, D, cfg.verify_tolerance) >= cfg.verify_threshold
                ),
            }
        )
    row["wall_s"] = round(time.perf_counter() - t0, 1)
    return row


def _rates(rows: list[dict[str, Any]], name: str) -> dict[str, Any]:
    truly = [r for r in rows if r["truly_at_shoulders"]]
    other = [r for r in rows if not r["truly_at_shoulders"]]

    def passed(r: dict[str, Any], t: float, thr: float) -> bool:
        return r[name] is not None and r[name]["p_both"][str(t)] >= thr

    return {
        f"within {t} m, P >= {thr}": {
            "passed_truly": sum(passed(r, t, thr) for r in truly),
            "truly": len(truly),
            "passed_other": sum(passed(r, t, thr) for r in other),
            "other": len(other),
        }
        for t in TOLERANCES
        for thr in THRESHOLDS
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--runs", nargs="+", required=True, help="clothfold fold --save-states dirs")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default=None, help="also write the JSON here")
    args = ap.parse_args()
    jobs = verifications(args.runs)
    with process_pool(args.jobs) as pool:
        rows = list(pool.map(_run, jobs))
    replayed = sum(r["scan_estimate"] == r["recorded_estimate"] for r in rows)
    out = {
        "runs": args.runs,
        "verifications": len(rows),
        "scan_replayed_as_recorded": replayed,
        "uniform_as_recorded": sum(
            (r["uniform"] is not None and r["uniform"]["ok"]) == bool(r["recorded_ok"])
            for r in rows
        ),
        "rates": {name: _rates(rows, name) for name in ("uniform", "scan")},
        "rows": rows,
    }
    text = json.dumps(out, indent=1)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
