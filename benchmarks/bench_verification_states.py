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
the two-gripper model (``pair``: :meth:`clothfold.estimation.MarkerEstimator.estimate_pair` on
both grippers' observations, every marker, as the loop does), passed when the posterior
probability that the grippers hold different shoulders
(:meth:`~clothfold.estimation.PairEstimate.mass_at` within ``--decision-tolerance``) is at least
``--threshold`` (default: the procedure's ``verify_threshold``); its probabilities per kind are
reported for choosing the threshold.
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

``--cache FILE.jsonl`` stores each presentation's two observations (each gripper's markers in its
frame, its pose, the truth) so that models are compared on the same observations without
simulating again; a cache is resumed where it stopped. Every ``--variant NAME key=value ...`` is
the procedure's estimator with those :func:`~clothfold.estimation.estimate_held_pair` settings in
its ``pair_model`` (``shrink=0``, ``"shrink=(-0.05,0.15)"``, ``sigma0=0.01``,
``stretch_sigma=0.03``, ``outlier_cost=6`` ...; ``pair_model=None``: the function's defaults);
``default`` (the simulator's calibration) is always included, and the pair results of each
variant are reported side by side.

    OMP_NUM_THREADS=1 MUJOCO_GL=egl .venv/bin/python benchmarks/bench_verification_states.py \\
        --jobs 2 --cache runs/verify_cache.jsonl --variant generic pair_model=None \\
        --out runs/verify_states.json
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import ast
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


def _observe(
    path: str, hold_width: float | None, angles: tuple[float, ...] | None
) -> dict[str, Any]:
    """Load the state, present the shirt, perceive: each gripper's observation and the truth."""
    from clothfold.sim import SimState

    ctx = _context(hold_width, angles)
    robot, proc = ctx["robot"], ctx["proc"]
    t0 = time.perf_counter()
    state = SimState.load(path)
    robot.load_state(state)
    held = robot.truth(markers=False)["held_vertices"]
    views = robot.present_for_verification()
    obs = {}
    for arm in ("left", "right"):
        if not views:
            break
        o = proc.perceive(views, arm)
        obs[arm] = {
            "marker_ids": [int(i) for i in o.marker_ids],
            "marker_positions": np.asarray(o.marker_positions).round(5).tolist(),
            "gripper_pose": np.asarray(o.gripper_pose).round(6).tolist(),
        }
    return {
        "state": state.name,
        "file": path,
        "true_held": {a: [int(v) for v in vs] for a, vs in held.items()},
        "n_views": len(views),
        "obs": obs,
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def _observation(o: dict[str, Any]) -> Any:
    from clothfold.perception.scan import Observation

    return Observation(
        marker_ids=np.asarray(o["marker_ids"], dtype=np.int64),
        marker_positions=np.asarray(o["marker_positions"], dtype=float).reshape(-1, 3),
        gripper_pose=np.asarray(o["gripper_pose"], dtype=float),
    )


def _decide(
    row: dict[str, Any],
    estimators: dict[str, Any],
    D: np.ndarray,
    shoulders: list[int],
    decision_tolerance: float,
    threshold: float,
    sweep: tuple[float, ...],
) -> dict[str, Any]:
    """Both verifications of one cached presentation: ``single`` (default estimator only) and
    ``pair`` per estimator."""
    held = row["true_held"]

    def err(arm: str, v: int | None) -> float | None:
        true = held.get(arm) or []
        return None if v is None or not true else round(float(min(D[int(v), u] for u in true)), 4)

    def near(v: int | None) -> int | None:
        if v is None:
            return None
        d = D[shoulders, int(v)]
        return int(np.argmin(d)) if d.min() <= decision_tolerance else None

    obs = {a: _observation(o) for a, o in row["obs"].items()}
    out: dict[str, Any] = {}
    default = estimators["default"]
    est = {}
    for arm in ("left", "right"):
        e = default(obs[arm]) if arm in obs else None
        est[arm] = None if e is None else int(e.vertex)
    sh = {a: near(v) for a, v in est.items()}
    out["single"] = {
        "held": est,
        "ok": sh["left"] is not None and sh["right"] is not None and sh["left"] != sh["right"],
        "error_m": {a: err(a, v) for a, v in est.items()},
    }
    for name, estimator in estimators.items():
        pair: dict[str, Any] = {"ok": False, "p_both": 0.0, "held": None, "error_m": None}
        if len(obs) == 2:
            t1 = time.perf_counter()
            pe = estimator.estimate_pair(obs["left"], obs["right"])
            if pe is not None:
                va, vb = pe.vertices
                p_both = pe.mass_at(shoulders, D, decision_tolerance)
                pair.update(
                    held={"left": va, "right": vb},
                    p_both=round(p_both, 4),
                    ok=p_both >= threshold,
                    error_m={"left": err("left", va), "right": err("right", vb)},
                    n_markers=pe.n_markers,
                    p_both_at={str(t): round(pe.mass_at(shoulders, D, t), 6) for t in sweep},
                    t_estimate_s=round(time.perf_counter() - t1, 2),
                )
        out[name] = pair
    return out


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


def _value(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return None if text.lower() == "none" else text


def _variants(specs: list[list[str]]) -> dict[str, dict[str, Any] | None]:
    """``--variant NAME key=value ...`` → name: the ``pair_model`` settings (None: defaults)."""
    from clothfold.sim.calibration import SIM_PAIR_MODEL

    out: dict[str, dict[str, Any] | None] = {"default": dict(SIM_PAIR_MODEL)}
    for spec in specs:
        name, *pairs = spec
        model: dict[str, Any] | None = dict(SIM_PAIR_MODEL)
        for kv in pairs:
            key, sep, text = kv.partition("=")
            if not sep:
                raise SystemExit(f"--variant {name}: expected key=value, got {kv!r}")
            if key == "pair_model":
                model = _value(text)
            else:
                model = {**(model or {}), key: _value(text)}
        out[name] = model
    return out


def _summary(
    rows: list[dict[str, Any]], method: str, tolerance: float, kinds: list[str]
) -> dict[str, Any]:
    truly = [r for r in rows if r["truly_at_shoulders"]]
    other = [r for r in rows if not r["truly_at_shoulders"]]
    errs = [e for r in rows for e in (r[method]["error_m"] or {}).values() if e is not None]
    return {
        "tpr": _rate(sum(bool(r[method]["ok"]) for r in truly), len(truly)),
        "fpr": _rate(sum(bool(r[method]["ok"]) for r in other), len(other)),
        "passed_per_kind": {
            k: f"{sum(r['kind'] == k and bool(r[method]['ok']) for r in rows)} of "
            f"{sum(r['kind'] == k for r in rows)}"
            for k in kinds
        },
        "estimate_error_m_median": round(float(np.median(errs)), 4) if errs else None,
        "estimates_within_tolerance": f"{sum(e <= tolerance for e in errs)} of {2 * len(rows)}",
    }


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
        "--threshold",
        type=float,
        default=None,
        help="pair: pass when P(both) >= this (default: the procedure's verify_threshold)",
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
    ap.add_argument(
        "--cache", type=Path, default=None, help="JSON lines of the observations (resumed)"
    )
    ap.add_argument(
        "--variant",
        nargs="+",
        action="append",
        default=[],
        metavar="NAME KEY=VALUE",
        help="a pair model to compare: the estimator's pair_model with these settings",
    )
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    from clothfold.procedure import ProcedureConfig

    if args.decision_tolerance is None:
        args.decision_tolerance = ProcedureConfig().verify_tolerance
    if args.threshold is None:
        args.threshold = ProcedureConfig().verify_threshold
    vhw = args.verify_hold_width
    args.hold_width = None if str(vhw).lower() == "none" else float(vhw)
    if args.verify_angles is not None:
        args.verify_angles = tuple(args.verify_angles)
    variants = _variants(args.variant)
    from clothfold.sim.scenarios import library_index

    if args.runs:
        d, entries = Path("."), _loop_entries(args.runs)
    else:
        index = library_index(None if args.states == "states" else args.states)
        d = Path(index["directory"])
        entries = [e for e in index["states"] if sum(bool(h) for h in e["held"].values()) == 2]
    setting = f"{args.hold_width}|{args.verify_angles}"
    keys = [f"{(d / e['file']).resolve()}|{setting}" for e in entries]
    cached: dict[str, dict[str, Any]] = {}
    if args.cache is not None and args.cache.exists():
        for line in args.cache.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                cached[r["key"]] = r
    t0 = time.perf_counter()
    todo = [(k, e) for k, e in zip(keys, entries, strict=True) if k not in cached]
    print(f"{len(entries)} states, {len(entries) - len(todo)} cached", flush=True)
    if todo:
        if args.cache is not None:
            args.cache.parent.mkdir(parents=True, exist_ok=True)
        with process_pool(max(1, args.jobs)) as pool:
            futures = [
                pool.submit(_observe, str(d / e["file"]), args.hold_width, args.verify_angles)
                for _, e in todo
            ]
            for (key, _), f in zip(todo, futures, strict=True):
                row = f.result() | {"key": key}
                cached[key] = row
                if args.cache is not None:
                    with args.cache.open("a") as fh:
                        fh.write(json.dumps(row) + "\n")
                print(json.dumps({"state": row["state"], "wall_s": row["wall_s"]}), flush=True)
    t_observe = time.perf_counter() - t0

    from clothfold.experiments import held_at_shoulders
    from clothfold.geodesic import mesh_geodesics
    from clothfold.sim import SimConfig
    from clothfold.sim.calibration import marker_estimator
    from clothfold.sim.scene import resolve_mesh

    mesh = resolve_mesh(SimConfig())
    D = mesh_geodesics(mesh)
    shoulders = [int(v) for v in mesh.shoulder_vertices]
    base = marker_estimator(mesh, D)
    estimators = {name: replace(base, pair_model=model) for name, model in variants.items()}
    rows: list[dict[str, Any]] = []
    for key, e in zip(keys, entries, strict=True):
        c = cached[key]
        row = {
            "state": c["state"],
            "kind": e["kind"],
            "true_held": c["true_held"],
            "truly_at_shoulders": held_at_shoulders(c["true_held"], D, shoulders, args.tolerance),
            "n_views": c["n_views"],
        }
        row |= _decide(
            c,
            estimators,
            D,
            shoulders,
            args.decision_tolerance,
            args.threshold,
            tuple(args.sweep_tolerances),
        )
        rows.append(row)
        print(
            json.dumps(
                {k: row.get(k) for k in ("state", "kind", "truly_at_shoulders")}
                | {"single": (row["single"]["ok"], row["single"]["error_m"])}
                | {n: (row[n]["ok"], row[n]["p_both"], row[n]["error_m"]) for n in variants}
            ),
            flush=True,
        )
    kinds = sorted({r["kind"] for r in rows})
    truly = [r for r in rows if r["truly_at_shoulders"]]
    other = [r for r in rows if not r["truly_at_shoulders"]]
    report: dict[str, Any] = {
        "states": str(d),
        "n": len(rows),
        "verify_hold_width": args.hold_width,
        "verify_angles": args.verify_angles,
        "threshold": args.threshold,
        "decision_tolerance": args.decision_tolerance,
        "single": _summary(rows, "single", args.tolerance, kinds),
        "variants": {},
    }
    for name, model in variants.items():
        summ = _summary(rows, name, args.tolerance, kinds) | {"pair_model": model}
        summ["p_both_per_kind"] = {
            k: sorted(r[name]["p_both"] for r in rows if r["kind"] == k) for k in kinds
        }
        summ["operating_points"] = {
            f"P >= {thr}": {
                "tpr": _rate(sum(r[name]["p_both"] >= thr for r in truly), len(truly)),
                "fpr": _rate(sum(r[name]["p_both"] >= thr for r in other), len(other)),
            }
            for thr in (0.05, 0.2, 0.5, 0.7, 0.9)
        }
        if args.sweep_tolerances:
            sweep = {}
            for t in args.sweep_tolerances:
                for thr in (0.01, 0.05, 0.1, 0.5):

                    def ok(
                        r: dict[str, Any], t: float = t, thr: float = thr, name: str = name
                    ) -> bool:
                        at = r[name].get("p_both_at") or {}
                        return float(at.get(str(t), 0.0)) >= thr

                    sweep[f"tolerance {t} m, P >= {thr}"] = {
                        "tpr": _rate(sum(ok(r) for r in truly), len(truly)),
                        "fpr": _rate(sum(ok(r) for r in other), len(other)),
                    }
            summ["sweep"] = sweep
        summ["p_both_truly"] = sorted(r[name]["p_both"] for r in truly)
        summ["p_both_not"] = sorted(r[name]["p_both"] for r in other)
        report["variants"][name] = summ
    report["pair"] = report["variants"]["default"]
    report["observe_wall_s"] = round(t_observe, 1)
    report["wall_s"] = round(time.perf_counter() - t0, 1)
    report["rows"] = rows
    text = json.dumps(report, indent=1, default=str)
    print(json.dumps({k: v for k, v in report.items() if k not in ("rows", "pair")}, indent=1))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)


if __name__ == "__main__":
    main()
