"""Verification (paper Sec. III-B step 7) on labelled two-gripper states: TPR and FPR.

From every state of a labelled set whose index says what each gripper truly holds — by default
the packaged verification set (``data/verification_states``: 42 states from
:func:`clothfold.sim.scenarios.build_verification_set`, rebuilt with
``benchmarks/build_state_library.py --verification``), or the library (``--states states``) or
any set's directory, the robot presents the shirt held by
both grippers (``SimRobot.present_for_verification``) and two verifications decide on the same
views, as the procedure's verification (:meth:`clothfold.procedure.FoldingProcedure.verify`):
each gripper's markers (those nearer to it), the one-gripper estimate of Sec. V, passed when both
estimates are within the procedure's shoulder tolerance of different shoulders (``single``); and
the two-gripper model (``pair``, :func:`clothfold.estimation.estimate_held_pair` on every
marker), passed when the posterior probability that the grippers hold different shoulders
(:meth:`~clothfold.estimation.PairEstimate.mass_at` within ``--decision-tolerance``) is at least
``--threshold``; its probabilities per kind are reported for choosing the threshold.
``--verify-hold-width`` sets the grippers' spacing for the presentation
(``SimConfig.verify_hold_width``).

Against the truth at the start:

* true-positive rate: verifications passed among the states where each gripper truly holds a
  different shoulder (within ``--tolerance``, geodesic);
* false-positive rate: passed among the others (near misses, two layers in one gripper);

with Wilson 95 % intervals, per kind, and each gripper's estimate error (geodesic distance from
the estimated vertex to the nearest vertex it truly holds). Prints one JSON object and writes it
to ``--out``; ``--jobs`` runs states in parallel processes.

``--runs DIR ...`` takes instead the configurations the loop itself verified: in runs of
``clothfold fold --save-states``, the state before every ``verify`` step (the end of the step
before it, ``OUT/states/seed_<s>/<k-1>_*.npz``), labelled by the truth in it (kind ``loop``).

    OMP_NUM_THREADS=1 MUJOCO_GL=egl .venv/bin/python benchmarks/bench_verification_states.py \\
        --jobs 2 --out runs/verify_states.json
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from clothfold._pool import process_pool
from clothfold.experiments import wilson_interval

_CTX: dict[str, Any] = {}


def _context(hold_width: float | None, angles: tuple[float, ...] | None) -> dict[str, Any]:
    """One simulator and procedure per process."""
    if not _CTX:
        from clothfold.geodesic import mesh_geodesics
        from clothfold.procedure import build_procedure
        from clothfold.sim import SimConfig, SimRobot
        from clothfold.sim.calibration import marker_estimator

        extra = {} if angles is None else {"verify_angles": angles}
        robot = SimRobot(SimConfig(verify_hold_width=hold_width, **extra))
        mesh = robot.scene.mesh
        D = mesh_geodesics(mesh)
        proc = build_procedure(
            robot, mesh, geodesics=D, scorer=None, estimator=marker_estimator(mesh, D)
        )
        _CTX.update(robot=robot, mesh=mesh, D=D, proc=proc)
    return _CTX


def _verify(
    path: str,
    tolerance: float,
    hold_width: float | None,
    decision_tolerance: float,
    threshold: float,
    angles: tuple[float, ...] | None = None,
    sweep: tuple[float, ...] = (),
) -> dict[str, Any]:
    """Present the shirt from the state and verify."""
    from clothfold.estimation import estimate_held_pair
    from clothfold.experiments import held_at_shoulders
    from clothfold.sim import SimState
    from clothfold.transforms import transform_points

    ctx = _context(hold_width, angles)
    robot, mesh, D, proc = ctx["robot"], ctx["mesh"], ctx["D"], ctx["proc"]
    shoulders = [int(v) for v in mesh.shoulder_vertices]
    t0 = time.perf_counter()
    state = SimState.load(path)
    robot.load_state(state)
    held = robot.truth(markers=False)["held_vertices"]
    row: dict[str, Any] = {
        "state": state.name,
        "true_held": held,
        "truly_at_shoulders": held_at_shoulders(held, D, shoulders, tolerance),
    }
    views = robot.present_for_verification()
    row["n_views"] = len(views)

    def err(arm: str, v: int | None) -> float | None:
        true = held.get(arm) or []
        return None if v is None or not true else round(float(min(D[int(v), u] for u in true)), 4)

    # the procedure's verification: each gripper's markers, the one-gripper estimate (Sec. V)
    est = {}
    for arm in ("left", "right"):
        e = proc.estimate(proc.perceive(views, arm)) if views else None
        est[arm] = None if e is None else int(e.vertex)
    near = {
        a: None if v is None else proc._at_shoulder(v, decision_tolerance) for a, v in est.items()
    }
    row["single"] = {
        "held": est,
        "ok": near["left"] is not None
        and near["right"] is not None
        and near["left"] != near["right"],
        "error_m": {a: err(a, v) for a, v in est.items()},
    }
    # the two-gripper model on the same views: every marker, both grippers (world frame)
    pair: dict[str, Any] = {"ok": False, "p_both": 0.0, "held": None, "error_m": None}
    if views:
        obs = replace(proc.perceive, split_markers=False)(views, "left")
        ids = np.asarray(obs.marker_ids)
        known = np.isin(ids, np.asarray(mesh.marker_ids))
        X = transform_points(obs.gripper_pose, np.asarray(obs.marker_positions)[known])
        ids = ids[known]
        pair["n_markers"] = len(ids)
        if len(ids) >= 3:
            grippers = np.stack([views[-1].gripper_poses[a][:3, 3] for a in ("left", "right")])
            t1 = time.perf_counter()
            pe = estimate_held_pair(X, mesh.marker_vertex_array(ids), grippers, D)
            va, vb = pe.vertices
            p_both = pe.mass_at(shoulders, D, decision_tolerance)
            pair["p_both_at"] = {str(t): round(pe.mass_at(shoulders, D, t), 6) for t in sweep}
            pair.update(
                held={"left": va, "right": vb},
                p_both=round(p_both, 4),
                ok=p_both >= threshold,
                error_m={"left": err("left", va), "right": err("right", vb)},
                t_estimate_s=round(time.perf_counter() - t1, 2),
            )
    row["pair"] = pair
    row["wall_s"] = round(time.perf_counter() - t0, 1)
    return row


def _loop_entries(runs: list[str]) -> list[dict[str, Any]]:
    """The state before each ``verify`` step of ``clothfold fold --save-states`` runs."""
    entries = []
    for run in runs:
        for seed_dir in sorted(Path(run, "states").glob("seed_*")):
            files = sorted(seed_dir.glob("*.npz"))
            for k, f in enumerate(files):
                if f.stem.split("_", 1)[1] == "verify" and k > 0:
                    entries.append({"file": str(files[k - 1].resolve()), "kind": "loop"})
    if not entries:
        raise SystemExit(f"--runs: no verify step with saved states in {runs}")
    return entries


def _rate(k: int, n: int) -> dict[str, Any]:
    lo, hi = wilson_interval(k, n) if n else (float("nan"), float("nan"))
    return {"k": k, "n": n, "rate": round(k / n, 3) if n else None, "wilson95": [lo, hi]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument(
        "--states",
        default="verification_states",
        help="a state set's directory, or 'verification_states' (the packaged labelled set, "
        "default) or 'states' (the packaged library)",
    )
    ap.add_argument("--tolerance", type=float, default=0.05, help="truth: shoulder within [m]")
    ap.add_argument(
        "--verify-hold-width",
        default="0.24",
        help="SimConfig.verify_hold_width: the grippers' spacing for the presentation [m], or "
        "'none' (the fold's spacing, as they hold the shirt); default 0.24",
    )
    ap.add_argument(
        "--decision-tolerance",
        type=float,
        default=None,
        help="a gripper is at a shoulder within [m] (default: the procedure's verify_tolerance)",
    )
    ap.add_argument(
        "--threshold", type=float, default=0.5, help="pair: pass when P(both) >= this (0.5)"
    )
    ap.add_argument(
        "--verify-angles",
        type=float,
        nargs="+",
        default=None,
        help="SimConfig.verify_angles: the pair's turns for the views [rad] (default: config's)",
    )
    ap.add_argument(
        "--sweep-tolerances",
        type=float,
        nargs="+",
        default=(),
        help="pair: also report TPR/FPR for these decision tolerances [m] at the thresholds "
        "0.01, 0.05, 0.1, 0.5 (the operating points, from the same views)",
    )
    ap.add_argument(
        "--runs",
        nargs="+",
        default=None,
        metavar="DIR",
        help="instead of --states: the pre-verification states of these 'clothfold fold "
        "--save-states' runs (kind 'loop')",
    )
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    if args.decision_tolerance is None:
        from clothfold.procedure import ProcedureConfig

        args.decision_tolerance = ProcedureConfig().verify_tolerance
    vhw = args.verify_hold_width
    args.hold_width = None if str(vhw).lower() == "none" else float(vhw)
    if args.verify_angles is not None:
        args.verify_angles = tuple(args.verify_angles)
    from clothfold.sim.scenarios import library_index

    if args.runs:
        d, entries = Path("."), _loop_entries(args.runs)
    else:
        index = library_index(None if args.states == "states" else args.states)
        d = Path(index["directory"])
        entries = [e for e in index["states"] if sum(bool(h) for h in e["held"].values()) == 2]
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    with process_pool(max(1, args.jobs)) as pool:
        futures = [
            pool.submit(
                _verify,
                str(d / e["file"]),
                args.tolerance,
                args.hold_width,
                args.decision_tolerance,
                args.threshold,
                args.verify_angles,
                tuple(args.sweep_tolerances),
            )
            for e in entries
        ]
        for e, f in zip(entries, futures, strict=True):
            row = f.result()
            row["kind"] = e["kind"]
            rows.append(row)
            print(
                json.dumps(
                    {k: row.get(k) for k in ("state", "kind", "truly_at_shoulders")}
                    | {
                        "single": (row["single"]["ok"], row["single"]["error_m"]),
                        "pair": (row["pair"]["ok"], row["pair"]["p_both"], row["pair"]["error_m"]),
                        "wall_s": row["wall_s"],
                    }
                ),
                flush=True,
            )
    truly = [r for r in rows if r["truly_at_shoulders"]]
    other = [r for r in rows if not r["truly_at_shoulders"]]
    kinds = sorted({r["kind"] for r in rows})
    report: dict[str, Any] = {
        "states": str(d),
        "n": len(rows),
        "verify_hold_width": args.hold_width,
        "verify_angles": args.verify_angles,
    }
    for method in ("single", "pair"):
        errs = [e for r in rows for e in (r[method]["error_m"] or {}).values() if e is not None]
        arms = 2 * len(rows)
        report[method] = {
            "tpr": _rate(sum(bool(r[method]["ok"]) for r in truly), len(truly)),
            "fpr": _rate(sum(bool(r[method]["ok"]) for r in other), len(other)),
            "passed_per_kind": {
                k: f"{sum(r['kind'] == k and bool(r[method]['ok']) for r in rows)} of "
                f"{sum(r['kind'] == k for r in rows)}"
                for k in kinds
            },
            "estimate_error_m_median": round(float(np.median(errs)), 4) if errs else None,
            "estimates_within_tolerance": f"{sum(e <= args.tolerance for e in errs)} of {arms}",
        }
    report["pair"]["p_both_per_kind"] = {
        k: sorted(r["pair"]["p_both"] for r in rows if r["kind"] == k) for k in kinds
    }
    if args.sweep_tolerances:
        sweep = {}
        for t in args.sweep_tolerances:
            for thr in (0.01, 0.05, 0.1, 0.5):

                def ok(r: dict[str, Any], t: float = t, thr: float = thr) -> bool:
                    return float((r["pair"].get("p_both_at") or {}).get(str(t), 0.0)) >= thr

                sweep[f"tolerance {t} m, P >= {thr}"] = {
                    "tpr": _rate(sum(ok(r) for r in truly), len(truly)),
                    "fpr": _rate(sum(ok(r) for r in other), len(other)),
                }
        report["pair"]["sweep"] = sweep
    report["pair"]["p_both_truly"] = sorted(r["pair"]["p_both"] for r in truly)
    report["pair"]["p_both_not"] = sorted(r["pair"]["p_both"] for r in other)
    report["wall_s"] = round(time.perf_counter() - t0, 1)
    report["rows"] = rows
    text = json.dumps(report, indent=1, default=str)
    print(json.dumps({k: v for k, v in report.items() if k != "rows"}, indent=1))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)


if __name__ == "__main__":
    main()
