"""The loop's regrasps (paper Sec. III-B steps 4–6) replayed from saved states, planner variants
side by side.

In runs of ``clothfold fold --save-states`` every regrasp cycle starts with a ``scan`` of the shirt
held by one gripper. The state saved at the end of the step before that scan is loaded and the scan
repeated once (the simulator is deterministic); then, for every variant, the simulator is put back
to the end of that scan and the rest of the cycle runs as the loop runs it
(:meth:`clothfold.procedure.FoldingProcedure.regrasp`: estimate, rank the seen points, locate,
plan, turn for reach, grasp with the other gripper), the scan's views given to it, not rendered
again. Each variant sees the same views and draws the same random numbers.

Every ``--variant NAME key=value ...`` is the procedure's planner
(:class:`~clothfold.grasping.CloudGraspPlanner` with the default scorer) with those settings:
fields of :class:`~clothfold.grasping.SamplerOptions` (``min_depth=0.02``, ``opening_margin=0.005``
...), of the planner (``radius=0.1``, ``only_predicted_successes=False``), ``scorer=None``, of
:class:`~clothfold.procedure.ProcedureConfig` (``relocate_tolerance=None`` ...), or the
simulator's skill settings (:class:`~clothfold.sim.config.SkillConfig`: ``approach_speed=0.1``
...);
``default`` is always included. Per variant, from the simulator's truth: grasps that hold
(Wilson 95 %), why the others failed (``grazed``: cloth under half the pad area; ``empty``),
the pad area covered at closing, the geodesic distance from the aimed vertex to the nearest
vertex held and, for points within 10 cm of a shoulder, from that shoulder (``shoulder_targets``,
``..._held_within_5cm_of_it``), cycles without a grasp (no reachable pose), and cycles where both
shoulders are held afterwards. ``--aimed V ...`` keeps the cycles whose grasp in the run aimed at
one of these vertices (e.g. the shoulder markers' ``520 301 304 514``), ``--located cloud``
those whose grasp point was located so (``ProcedureConfig.locate_by_cloud``). Prints one JSON object
and writes it to ``--out``; ``--cache`` keeps finished cycles (JSON lines) and is resumed.

    OMP_NUM_THREADS=1 MUJOCO_GL=egl .venv/bin/python benchmarks/bench_grasp_states.py \\
        --runs runs/table1_0 --jobs 2 --variant deep min_depth=0.025 --out runs/grasps.json
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import ast
import json
import time
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from clothfold._pool import process_pool
from clothfold.experiments import wilson_interval

_CTX: dict[str, Any] = {}


class _ScannedRobot:
    """The simulator, whose next scan of ``stops`` stops returns the given views (not re-run)."""

    def __init__(self, robot: Any) -> None:
        self._robot = robot
        self.cached: tuple[int, list[Any]] | None = None
        self.planned: dict[str, Any] = {}

    def grasp(self, arm: Any, pose: Any) -> Any:
        """Grasp; first record what the pose would hold of the cloth as it hangs before the
        approach (the truth, static: no pushing, no swinging)."""
        from clothfold.sim.grasp import cloth_in_closing_region

        ph = self._robot.physics
        g = ph.config.gripper
        c = cloth_in_closing_region(
            ph.vertices(),
            ph.faces,
            np.asarray(pose.position),
            np.asarray(pose.rotation),
            float(pose.opening),
            finger_length=g.finger_length,
            finger_height=g.finger_height,
        )
        self.planned = {
            "pad_cover": round(float(c.pad_cover), 3),
            "n_layers": int(c.n_layers),
            "vertices": [int(v) for v in c.pad_vertices],
            "opening": round(float(pose.opening), 4),
        }
        return self._robot.grasp(arm, pose)

    def scan(self, arm: Any, n_views: int = 8) -> list[Any]:
        if self.cached is not None and self.cached[0] == n_views:
            views, self.cached = self.cached[1], None
            return views
        return self._robot.scan(arm, n_views)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._robot, name)


class _PlanRecorder:
    """The planner, recording each grasp point (world) and the cloth as it hangs then."""

    def __init__(self, plan: Any, robot: Any) -> None:
        self.plan, self.robot = plan, robot
        self.calls: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []

    def __call__(self, obs: Any, point: Any, rng: Any) -> Any:
        T = np.asarray(obs.gripper_pose)
        self.calls.append(
            (T[:3, :3] @ np.asarray(point) + T[:3, 3], self.robot.physics.vertices().copy())
        )
        return self.plan(obs, point, rng)


def _value(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return None if text.lower() == "none" else text


def _skill_keys() -> set[str]:
    """The simulator's skill settings a variant may change (``SkillConfig`` fields)."""
    from clothfold.sim.config import SkillConfig

    return {f.name for f in fields(SkillConfig)}


def _variants(specs: list[list[str]]) -> dict[str, dict[str, Any]]:
    from clothfold.grasping import SamplerOptions
    from clothfold.procedure import ProcedureConfig

    sampler_keys = {f.name for f in fields(SamplerOptions)}
    allowed = sampler_keys | {"radius", "only_predicted_successes", "scorer"}
    allowed |= {f.name for f in fields(ProcedureConfig)}
    allowed |= _skill_keys()
    out: dict[str, dict[str, Any]] = {"default": {}}
    for name, *pairs in specs:
        kw: dict[str, Any] = {}
        for kv in pairs:
            key, sep, text = kv.partition("=")
            if not sep or key not in allowed:
                raise SystemExit(f"--variant {name}: expected key=value with key in {allowed}")
            kw[key] = _value(text)
        out[name] = kw
    return out


def _planner(kw: dict[str, Any], scorer: Any) -> Any:
    from clothfold.grasping import CloudGraspPlanner, SamplerOptions
    from clothfold.grasping.planner import PLANNER_OPENING_MARGIN

    sampler_keys = {f.name for f in fields(SamplerOptions)}
    opts = SamplerOptions(
        **{"opening_margin": PLANNER_OPENING_MARGIN}
        | {k: v for k, v in kw.items() if k in sampler_keys}
    )
    extra = {k: v for k, v in kw.items() if k in ("radius", "only_predicted_successes")}
    return CloudGraspPlanner(
        scorer=None if kw.get("scorer", "default") is None else scorer,
        sampler_options=opts,
        **extra,
    )


def _context(variants: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """One simulator and one procedure per variant, per process."""
    if not _CTX:
        import functools

        from clothfold.geodesic import mesh_geodesics
        from clothfold.grasping import default_scorer
        from clothfold.procedure import build_procedure
        from clothfold.sim import SimConfig, SimRobot
        from clothfold.sim.calibration import marker_estimator

        robot = SimRobot(SimConfig())
        mesh = robot.scene.mesh
        D = mesh_geodesics(mesh)
        driven = _ScannedRobot(robot)
        scorer = default_scorer()
        from clothfold.procedure import ProcedureConfig

        config_keys = {f.name for f in fields(ProcedureConfig)}
        procs = {
            name: build_procedure(
                driven,
                mesh,
                geodesics=D,
                config=ProcedureConfig(**{k: v for k, v in kw.items() if k in config_keys}),
                planner=_planner(kw, scorer),
                truth=functools.partial(robot.truth, markers=False),
                estimator=marker_estimator(mesh, D),
            )
            for name, kw in variants.items()
        }
        for proc in procs.values():
            proc.plan = _PlanRecorder(proc.plan, robot)
        _CTX.update(robot=robot, driven=driven, mesh=mesh, D=D, procs=procs)
    return _CTX


def entries(runs: list[str]) -> list[dict[str, Any]]:
    """Every regrasp cycle of the runs: the state before its scan, the holding arm, the loop's
    outcome."""
    from clothfold.procedure import ProcedureConfig

    out = []
    for run in runs:
        if not Path(run, "states").is_dir():
            raise SystemExit(f"--runs: {run} has no states/ (run it with --save-states)")
        import tomllib

        cfg = Path(run, "config.toml")
        table = tomllib.loads(cfg.read_text()).get("procedure", {}) if cfg.exists() else {}
        stops = int(table.get("n_views", ProcedureConfig().n_views))
        for ep in sorted(Path(run, "episodes").glob("seed_*.json"), key=lambda p: int(p.stem[5:])):
            rec = json.loads(ep.read_text())
            files = sorted(Path(run, "states", ep.stem).glob("*.npz"))
            if len(files) != len(rec["steps"]):
                continue
            scan = None
            located = None
            for k, step in enumerate(rec["steps"]):
                if step["kind"] == "scan":
                    scan, located = k, None
                elif step["kind"] == "plan":
                    located = step.get("info", {}).get("located", located)
                elif step["kind"] == "grasp" and scan is not None and scan > 0:
                    info = step.get("info", {})
                    out.append(
                        {
                            "key": f"{Path(run).resolve()}:{ep.stem}:{k}",
                            "file": str(files[scan - 1].resolve()),
                            "arm": rec["steps"][scan]["info"].get("arm"),
                            "stops": stops,
                            "loop": {
                                "success": info.get("success"),
                                "cause": (info.get("truth") or {}).get("cause"),
                                "vertex": info.get("vertex"),
                                "located": located,
                            },
                        }
                    )
                    scan = None
    return out


def _nearest(D: np.ndarray, shoulders: list[int], vertex: int) -> int:
    """Index of the shoulder nearest to ``vertex`` (geodesic)."""
    return int(np.argmin(D[shoulders, int(vertex)]))


def replay(entry: dict[str, Any], variants: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The cycle from the state before its scan, once per variant on the same scan."""
    from clothfold.experiments import held_at_shoulders
    from clothfold.sim import SimState

    ctx = _context(variants)
    robot, driven, D = ctx["robot"], ctx["driven"], ctx["D"]
    shoulders = [int(v) for v in ctx["mesh"].shoulder_vertices]
    t0 = time.perf_counter()
    robot.load_state(SimState.load(entry["file"]))
    arm = entry["arm"]
    views = list(robot.scan(arm, entry["stops"]))
    scanned = robot.save_state()
    seed = int.from_bytes(entry["key"].encode()[-8:], "little") % (2**32)
    out: dict[str, Any] = {"key": entry["key"], "loop": entry["loop"], "variants": {}}
    from dataclasses import replace

    base_config = robot.config
    skills = _skill_keys()
    for name, proc in ctx["procs"].items():
        t1 = time.perf_counter()
        changes = {k: v for k, v in variants[name].items() if k in skills}
        robot.config = replace(base_config, **changes) if changes else base_config
        robot.load_state(scanned)
        driven.cached = (entry["stops"], views)
        driven.planned = {}
        proc.plan.calls = []
        steps = proc.regrasp(arm, rng=seed)
        g = next((s.info for s in steps if s.kind == "grasp"), None)
        truth = (g or {}).get("truth") or {}
        after = robot.truth(markers=False)["held_vertices"]
        free = "right" if arm == "left" else "left"
        grasped = [int(v) for v in after.get(free) or []]
        target = None if g is None else g.get("vertex")
        point_error = None
        if target is not None and proc.plan.calls:
            point, X = proc.plan.calls[-1]
            point_error = round(float(np.linalg.norm(point - X[int(target)])), 4)
        out["variants"][name] = {
            "point_error_m": point_error,
            "grasped": g is not None,
            "success": bool(g and g.get("success")),
            "cause": truth.get("cause"),
            "pad_cover": truth.get("pad_cover"),
            "n_layers": truth.get("n_layers"),
            "target": target,
            "target_error_m": None
            if target is None or not grasped
            else round(float(D[int(target), grasped].min()), 4),
            "planned": driven.planned,
            "planned_target_error_m": None
            if target is None or not driven.planned.get("vertices")
            else round(float(D[int(target), driven.planned["vertices"]].min()), 4),
            "shoulder_error_m": None
            if target is None or not grasped
            else round(
                float(D[np.ix_(shoulders, grasped)].min(axis=1)[_nearest(D, shoulders, target)]), 4
            ),
            "target_shoulder_m": None
            if target is None
            else round(float(D[shoulders, int(target)].min()), 4),
            "both_at_shoulders": bool(held_at_shoulders(after, D, shoulders, 0.05)),
            "robot_time": round(sum(s.robot_time for s in steps), 2),
            "wall_s": round(time.perf_counter() - t1, 1),
        }
    robot.config = base_config
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    return out


def _rate(k: int, n: int) -> dict[str, Any]:
    lo, hi = wilson_interval(k, n) if n else (float("nan"), float("nan"))
    return {"k": k, "n": n, "rate": round(k / n, 3) if n else None, "wilson95": [lo, hi]}


def summarise(rows: list[dict[str, Any]], variants: dict[str, dict[str, Any]]) -> dict[str, Any]:
    rep: dict[str, Any] = {"n_cycles": len(rows)}
    loop_ok = sum(bool(r["loop"]["success"]) for r in rows)
    rep["loop"] = {"held": _rate(loop_ok, len(rows))}
    for name, kw in variants.items():
        v = [r["variants"][name] for r in rows]
        tried = [x for x in v if x["grasped"]]
        held = [x for x in tried if x["success"]]
        causes: dict[str, int] = {}
        for x in tried:
            if not x["success"]:
                causes[str(x["cause"])] = causes.get(str(x["cause"]), 0) + 1
        errs = [x["target_error_m"] for x in held if x["target_error_m"] is not None]
        covers = [x["pad_cover"] for x in tried if x["pad_cover"] is not None]
        planned = [x["planned"].get("pad_cover", 0.0) for x in tried]
        p_err = [x["planned_target_error_m"] for x in tried]
        pt_err = [x["point_error_m"] for x in tried if x["point_error_m"] is not None]
        rep[name] = {
            "settings": kw,
            "held_of_grasped": _rate(len(held), len(tried)),
            "no_grasp": len(v) - len(tried),
            "failures": causes,
            "pad_cover_median": round(float(np.median(covers)), 3) if covers else None,
            "planned_pad_cover_median": round(float(np.median(planned)), 3) if planned else None,
            "planned_cover_at_least_half": sum(c >= 0.5 for c in planned),
            "planned_within_5cm_of_target": sum(e is not None and e <= 0.05 for e in p_err),
            "grasp_point_error_cm_median": round(100 * float(np.median(pt_err)), 1)
            if pt_err
            else None,
            "grasp_point_over_5cm_off": sum(e > 0.05 for e in pt_err),
            "target_error_cm_median": round(100 * float(np.median(errs)), 1) if errs else None,
            "held_within_5cm_of_target": sum(e <= 0.05 for e in errs),
            "shoulder_targets": sum(
                x["target_shoulder_m"] is not None and x["target_shoulder_m"] <= 0.1 for x in v
            ),
            "shoulder_targets_held_within_5cm_of_it": sum(
                x.get("target_shoulder_m") is not None
                and x["target_shoulder_m"] <= 0.1
                and x.get("shoulder_error_m") is not None
                and x["shoulder_error_m"] <= 0.05
                for x in v
            ),
            "both_at_shoulders_after": sum(x["both_at_shoulders"] for x in v),
            "robot_time_median": round(float(np.median([x["robot_time"] for x in v])), 2),
        }
    return rep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--runs", nargs="+", required=True, metavar="DIR")
    ap.add_argument("--variant", nargs="+", action="append", default=[], metavar="NAME KEY=VALUE")
    ap.add_argument("--limit", type=int, default=None, help="the first N cycles only")
    ap.add_argument(
        "--aimed",
        type=int,
        nargs="+",
        default=None,
        metavar="VERTEX",
        help="only the cycles whose grasp in the run aimed at one of these vertices",
    )
    ap.add_argument(
        "--located",
        nargs="+",
        default=None,
        choices=("seen", "cloud", "lost"),
        help="only the cycles whose grasp in the run was planned on a point located so",
    )
    ap.add_argument("--cache", type=Path, default=None, help="finished cycles (JSON lines)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    variants = _variants(args.variant)
    todo = entries(args.runs)
    if args.aimed is not None:
        todo = [e for e in todo if e["loop"]["vertex"] in set(args.aimed)]
    if args.located is not None:
        todo = [e for e in todo if e["loop"]["located"] in set(args.located)]
    todo = todo[: args.limit]
    done: dict[str, dict[str, Any]] = {}
    if args.cache is not None and args.cache.exists():
        for line in args.cache.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                if set(r["variants"]) >= set(variants):
                    done[r["key"]] = r
    t0 = time.perf_counter()
    rest = [e for e in todo if e["key"] not in done]
    print(f"{len(todo)} cycles, {len(todo) - len(rest)} cached", flush=True)
    with process_pool(max(1, args.jobs)) as pool:
        futures = [pool.submit(replay, e, variants) for e in rest]
        for f in futures:
            r = f.result()
            done[r["key"]] = r
            if args.cache is not None:
                args.cache.parent.mkdir(parents=True, exist_ok=True)
                with args.cache.open("a") as fh:
                    fh.write(json.dumps(r) + "\n")
            brief = {
                n: (x["success"], x["cause"], x["pad_cover"]) for n, x in r["variants"].items()
            }
            print(json.dumps({"key": r["key"].rsplit("/", 1)[-1], **brief}), flush=True)
    rows = [done[e["key"]] for e in todo]
    report = summarise(rows, variants) | {"wall_s": round(time.perf_counter() - t0, 1)}
    print(json.dumps(report, indent=1))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report | {"rows": rows}, indent=1))


if __name__ == "__main__":
    main()
