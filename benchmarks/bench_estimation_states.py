"""The held-vertex estimate (paper Sec. V) on the loop's own scans, replayed from saved states.

In runs of ``clothfold fold --save-states`` every ``estimate`` step follows a ``scan``; the state
saved at the end of the step before that scan (``OUT/states/seed_<s>/<k-2>_*.npz``) is loaded, the
scan is repeated (the simulator is deterministic) and the default perceiver of the procedure turns
the views into the holding gripper's observation. Each observation is stored in ``--cache`` (JSON
lines: the markers in the gripper's frame, the aimed vertex the loop passed as the prior's centre,
the truly held vertices), so that estimator variants are compared on the same observations without
simulating again; a cache is resumed where it stopped.

Every ``--variant NAME key=value ...`` is the simulator-calibrated estimator
(:func:`clothfold.sim.calibration.marker_estimator`) with those fields replaced (``shrink=0.1``,
``shrink=(-0.05,0.15)``, ``target_sigma=None``, ``sigma_slope=0.05`` ...); ``default`` is always
included. Per variant: estimates within 2.5 / 5 cm (geodesic, to the nearest truly held vertex),
after a pick-up and after a regrasp (where the aimed vertex is the prior), the median error, and
the aimed vertex's own error beside it. Also the calibration data of the likelihood: the relative
shortening ``1 − ‖x_i − x_g‖ / d_geod`` of every marker to the nearest truly held vertex, binned by
``d_geod``. Prints one JSON object and writes it to ``--out``; ``--export`` writes the
observations as the tests' fixture (``tests/data/loop_scans.json.gz``, with the scene's
fingerprint: rebuild it when the cloth changes).

    OMP_NUM_THREADS=1 MUJOCO_GL=egl .venv/bin/python benchmarks/bench_estimation_states.py \\
        --runs runs/table1_0 --cache runs/est_cache.jsonl --jobs 2 \\
        --variant shrink10 shrink=0.1 --variant stretch "shrink=(-0.05,0.15)" --out runs/est.json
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

_CTX: dict[str, Any] = {}


def _context() -> dict[str, Any]:
    """One simulator and procedure per process."""
    if not _CTX:
        from clothfold.geodesic import mesh_geodesics
        from clothfold.procedure import build_procedure
        from clothfold.sim import SimConfig, SimRobot
        from clothfold.sim.calibration import marker_estimator

        robot = SimRobot(SimConfig())
        mesh = robot.scene.mesh
        D = mesh_geodesics(mesh)
        proc = build_procedure(
            robot, mesh, geodesics=D, scorer=None, estimator=marker_estimator(mesh, D)
        )
        _CTX.update(robot=robot, mesh=mesh, D=D, proc=proc)
    return _CTX


def _scan_stops(run: str) -> int:
    """The run's ``ProcedureConfig.n_views`` (the scan's stops), from its ``config.toml``."""
    import tomllib

    from clothfold.procedure import ProcedureConfig

    cfg = Path(run, "config.toml")
    table = tomllib.loads(cfg.read_text()).get("procedure", {}) if cfg.exists() else {}
    return int(table.get("n_views", ProcedureConfig().n_views))


def entries(runs: list[str]) -> list[dict[str, Any]]:
    """Every ``estimate`` step of the runs: the state to load, the arm, the scan's stops and the
    vertex the holding arm aimed at (None after a pick-up)."""
    out = []
    for run in runs:
        eps = Path(run, "episodes")
        if not Path(run, "states").is_dir():
            raise SystemExit(f"--runs: {run} has no states/ (run it with --save-states)")
        stops = _scan_stops(run)
        for ep in sorted(eps.glob("seed_*.json"), key=lambda p: int(p.stem[5:])):
            rec = json.loads(ep.read_text())
            files = sorted(Path(run, "states", ep.stem).glob("*.npz"))
            if len(files) != len(rec["steps"]):
                continue  # an episode whose states were not all saved
            aimed: dict[str, int | None] = {}
            for k, step in enumerate(rec["steps"]):
                info = step.get("info", {})
                if step["kind"] == "pickup":
                    aimed = {}
                elif step["kind"] == "grasp" and info.get("success"):
                    aimed[info["arm"]] = int(info["vertex"])
                elif step["kind"] == "release":
                    aimed[info["arm"]] = None
                elif (
                    step["kind"] == "estimate" and k >= 2 and rec["steps"][k - 1]["kind"] == "scan"
                ):
                    arm = info["arm"]
                    out.append(
                        {
                            "key": f"{Path(run).resolve()}:{ep.stem}:{k}",
                            "file": str(files[k - 2].resolve()),
                            "arm": arm,
                            "stops": stops,
                            "aimed": aimed.get(arm),
                            "loop_vertex": info.get("vertex"),
                        }
                    )
    return out


def observe(entry: dict[str, Any]) -> dict[str, Any]:
    """Load the state, repeat the scan, perceive: the observation and the truth."""
    from clothfold.sim import SimState

    ctx = _context()
    robot, proc = ctx["robot"], ctx["proc"]
    t0 = time.perf_counter()
    robot.load_state(SimState.load(entry["file"]))
    views = robot.scan(entry["arm"], entry["stops"])
    held = robot.truth(markers=False)["held_vertices"].get(entry["arm"]) or []
    obs = proc.perceive(views, entry["arm"])
    est = proc.estimate(obs, target_vertex=entry["aimed"])
    return {
        **entry,
        "marker_ids": [int(i) for i in obs.marker_ids],
        "marker_positions": np.asarray(obs.marker_positions).round(5).tolist(),
        "true_held": [int(v) for v in held],
        "replayed_vertex": None if est is None else int(est.vertex),
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def export(rows: list[dict[str, Any]], path: Path) -> None:
    """The observations without paths, with the scene's fingerprint: a test fixture."""
    import gzip

    from clothfold.sim import SimConfig, SimRobot

    fingerprint = SimRobot(SimConfig()).scene.fingerprint
    obs = [
        {
            "episode": r["key"].split(":", 1)[1],
            "marker_ids": r["marker_ids"],
            "marker_positions_mm": np.round(1000 * np.asarray(r["marker_positions"]), 1).tolist(),
            "aimed": r["aimed"],
            "true_held": r["true_held"],
        }
        for r in rows
        if r["true_held"]
    ]
    data = {"scene_fingerprint": fingerprint, "n": len(obs), "observations": obs}
    path.parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(path, "wt") as fh:
        json.dump(data, fh, separators=(",", ":"))


def _value(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return None if text.lower() == "none" else text


def _err(D: np.ndarray, v: int | None, true: list[int]) -> float:
    return float("nan") if v is None or not true else float(D[int(v), true].min())


def _rates(errs: np.ndarray) -> dict[str, Any]:
    n = int(errs.size)
    ok = errs[np.isfinite(errs)]
    return {
        "n": n,
        "none": int(n - ok.size),
        "within_2.5cm": round(float(np.mean(np.nan_to_num(errs, nan=1.0) <= 0.025)), 3)
        if n
        else None,
        "within_5cm": round(float(np.mean(np.nan_to_num(errs, nan=1.0) <= 0.05)), 3) if n else None,
        "median_cm": round(100 * float(np.median(ok)), 1) if ok.size else None,
    }


def evaluate(rows: list[dict[str, Any]], variants: dict[str, dict[str, Any]]) -> dict[str, Any]:
    from clothfold.geodesic import mesh_geodesics
    from clothfold.perception.scan import Observation
    from clothfold.sim import SimConfig
    from clothfold.sim.calibration import marker_estimator
    from clothfold.sim.scene import resolve_mesh

    mesh = resolve_mesh(SimConfig())
    D = mesh_geodesics(mesh)
    rows = [r for r in rows if r["true_held"]]
    after_grasp = np.array([r["aimed"] is not None for r in rows])
    out: dict[str, Any] = {"n_observations": len(rows), "after_regrasp": int(after_grasp.sum())}
    aimed_err = np.array([_err(D, r["aimed"], r["true_held"]) for r in rows])
    out["aimed_vertex_after_regrasp"] = _rates(aimed_err[after_grasp])
    base = marker_estimator(mesh, D)
    for name, fields in variants.items():
        est_fn = replace(base, **fields)
        errs = []
        t0 = time.perf_counter()
        for r in rows:
            obs = Observation(
                marker_ids=np.asarray(r["marker_ids"], dtype=np.int64),
                marker_positions=np.asarray(r["marker_positions"], dtype=float).reshape(-1, 3),
                gripper_pose=np.eye(4),
            )
            e = est_fn(obs, target_vertex=r["aimed"])
            errs.append(_err(D, None if e is None else e.vertex, r["true_held"]))
        e_arr = np.array(errs)
        out[name] = {
            "fields": {k: repr(v) for k, v in fields.items()},
            "all": _rates(e_arr),
            "after_pickup": _rates(e_arr[~after_grasp]),
            "after_regrasp": _rates(e_arr[after_grasp]),
            "ms_per_estimate": round(1000 * (time.perf_counter() - t0) / max(1, len(rows)), 2),
        }
    # calibration: the relative shortening of each marker's distance to the held vertex
    known = set(int(i) for i in mesh.marker_ids)
    d_all, s_all = [], []
    for r in rows:
        ids = [i for i in r["marker_ids"] if i in known]
        if not ids:
            continue
        X = np.asarray(r["marker_positions"], dtype=float).reshape(-1, 3)
        X = X[[i in known for i in r["marker_ids"]]]
        mv = mesh.marker_vertex_array(np.asarray(ids))
        dg = D[np.ix_(mv, r["true_held"])].min(axis=1)
        d_all.append(dg)
        s_all.append(1.0 - np.linalg.norm(X, axis=1) / np.maximum(dg, 1e-6))
    dg, sh = np.concatenate(d_all), np.concatenate(s_all)
    bins = [0.05, 0.15, 0.3, 0.5, 1.0]
    calib = []
    lo = 0.0
    for hi in bins:
        m = (dg > lo) & (dg <= hi)
        if m.any():
            res = dg[m] * sh[m]  # d_geod − ‖x‖ [m]
            calib.append(
                {
                    "d_geod_m": [lo, hi],
                    "n": int(m.sum()),
                    "shortening_median": round(float(np.median(sh[m])), 3),
                    "shortening_mean": round(float(np.mean(sh[m])), 3),
                    "residual_sd_m": round(float(np.std(res - np.median(sh[m]) * dg[m])), 4),
                }
            )
        lo = hi
    out["shortening_by_distance"] = calib
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--runs", nargs="+", required=True, help="clothfold fold --save-states outputs")
    ap.add_argument("--cache", type=Path, required=True, help="JSON lines of observations")
    ap.add_argument("--max", type=int, default=None, help="at most this many new observations")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument(
        "--variant",
        nargs="+",
        action="append",
        default=[],
        metavar="NAME [key=value ...]",
        help="a named estimator variant (marker_estimator fields replaced); repeatable",
    )
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument(
        "--export",
        type=Path,
        default=None,
        help="also write the observations as a gzipped JSON fixture (the tests' loop scans)",
    )
    args = ap.parse_args()

    variants: dict[str, dict[str, Any]] = {"default": {}}
    for v in args.variant:
        fields = {}
        for kv in v[1:]:
            k, _, val = kv.partition("=")
            fields[k] = _value(val)
        variants[v[0]] = fields

    todo = entries(args.runs)
    done = {}
    if args.cache.exists():
        for line in args.cache.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                done[r["key"]] = r
    new = [e for e in todo if e["key"] not in done]
    if args.max is not None:
        new = new[: args.max]
    t0 = time.perf_counter()
    args.cache.parent.mkdir(parents=True, exist_ok=True)
    if new:
        try:
            from tqdm import tqdm
        except ImportError:  # pragma: no cover
            tqdm = None
        with process_pool(args.jobs) as pool, args.cache.open("a") as fh:
            it = pool.map(observe, new)
            bar = tqdm(it, total=len(new), desc="scans") if tqdm else it
            for r in bar:
                fh.write(json.dumps(r) + "\n")
                fh.flush()
                done[r["key"]] = r
    keys = {e["key"] for e in todo}
    rows = [r for k, r in done.items() if k in keys]
    replay_same = [r["replayed_vertex"] == r["loop_vertex"] for r in rows]
    result = {
        "runs": args.runs,
        "observations": len(rows),
        "replay_matches_loop": round(float(np.mean(replay_same)), 3) if rows else None,
        "wall_s_new": round(time.perf_counter() - t0, 1),
        **evaluate(rows, variants),
    }
    if args.export is not None:
        export(rows, args.export)
    text = json.dumps(result, indent=1)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
