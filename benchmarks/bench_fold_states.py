"""The fold (paper Sec. III-B step 8) from saved two-gripper states: IoU with the ideal outline.

From every state of a labelled set in which both grippers hold cloth — by default the
``both_held`` states of the packaged verification set (``data/verification_states``: each gripper
truly at a different shoulder) — the robot folds (``SimRobot.fold``) and the final cloth is scored
against the ideal folded outline (:func:`clothfold.experiments.fold_quality`). Variants of the
fold's settings run on the same states in one run (``--variant NAME key=value ...``, any
:class:`~clothfold.sim.SimConfig` field; ``default`` is the shipped configuration), so their
distributions compare side by side. The pseudo-field ``stiffness_scale=k`` scales the cloth's
stretch and bending stiffness on the loaded model by ``k`` (exactly what ``young`` times ``k``
compiles to: MuJoCo's flex stiffness is linear in it), so that a saved state of the default scene
can be folded with another cloth stiffness; the state's shape is the default cloth's, and the
shirt settles into the new cloth's shape while it is carried (a state saved with another
``young`` loads in a variant that sets it). ``--figures DIR`` writes a top view of every result
(:func:`clothfold.experiments.fold_top_view`) beside the ideal outline.

``--from-runs RUN [RUN ...]`` folds from the loop's own pre-fold states instead: in each
``clothfold fold --save-states`` run directory, the state saved just before every ``fold`` step
(after the verification that passed), the shirt as the loop hands it to the fold. The labelled
set holds the shirt as the state library put it; the two sets need not agree, so a fold variant
is to be judged on both. Each variant's summary counts the states where it beat ``default``.

Prints one JSON object (per variant: IoU median/quartiles, share with IoU >= 0.6 and >= 0.7,
coverage, share of the shirt on the table, robot time; per state rows) and writes it to ``--out``.

    OMP_NUM_THREADS=1 MUJOCO_GL=egl .venv/bin/python benchmarks/bench_fold_states.py \\
        --jobs 2 --figures runs/fold_figs --out runs/fold_states.json
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import ast
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from clothfold._pool import process_pool

_CTX: dict[str, Any] = {}


def _robot(overrides: tuple[tuple[str, Any], ...]) -> Any:
    """One simulator per process and variant (``stiffness_scale`` is applied in :func:`_fold`)."""
    from clothfold.sim import SimConfig, SimRobot

    if overrides not in _CTX:
        _CTX.clear()  # one variant at a time per process keeps memory flat
        fields = {k: v for k, v in overrides if k != "stiffness_scale"}
        robot = SimRobot(SimConfig(**fields))
        m = robot.model
        _CTX[overrides] = (robot, m.flex_stiffness.copy(), m.flex_bending.copy())
    return _CTX[overrides]


def _fold(
    path: str, variant: str, overrides: tuple[tuple[str, Any], ...], figures: str | None
) -> dict[str, Any]:
    from clothfold.experiments import fold_quality
    from clothfold.sim import SimState
    from clothfold.sim.episode import ideal_fold_outline

    robot, stiffness, bending = _robot(overrides)
    scale = float(dict(overrides).get("stiffness_scale", 1.0))
    mesh = robot.scene.mesh
    t0 = time.perf_counter()
    state = SimState.load(path)
    robot.load_state(state)
    robot.model.flex_stiffness[:] = stiffness * scale
    robot.model.flex_bending[:] = bending * scale
    t_robot = robot.time
    ran = bool(robot.fold())
    row: dict[str, Any] = {
        "state": state.name,
        "file": path,
        "variant": variant,
        "ran": ran,
        "robot_time_s": round(robot.time - t_robot, 2),
    }
    if ran:
        verts = robot.truth(markers=False)["cloth_vertices"]
        size = ideal_fold_outline(getattr(mesh, "size", "M"))
        q = fold_quality(verts, mesh.faces, table_height=robot.config.table_top, outline_size=size)
        row.update({k: round(float(v), 4) for k, v in q.items()})
        if figures:
            from clothfold.experiments import fold_top_view

            # the state's directory and file: unique for a labelled set and for loop runs,
            # whose states all share a name ("after verify")
            label = f"{Path(path).parent.name}_{Path(path).stem}"
            out = Path(figures) / f"{variant}__{label}.png"
            out.parent.mkdir(parents=True, exist_ok=True)
            fold_top_view(
                verts,
                mesh.faces,
                table_height=robot.config.table_top,
                outline_size=size,
                path=out,
                title=f"{variant} {label}: IoU {q['iou']:.2f}",
            )
    row["wall_s"] = round(time.perf_counter() - t0, 1)
    return row


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    iou = np.array([r.get("iou", 0.0) for r in rows])
    q = np.percentile(iou, [25, 50, 75]) if len(iou) else [np.nan] * 3
    return {
        "n": len(rows),
        "ran": sum(r["ran"] for r in rows),
        "iou_quartiles": [round(float(x), 3) for x in q],
        "iou_ge_0.6": int((iou >= 0.6).sum()),
        "iou_ge_0.7": int((iou >= 0.7).sum()),
        "coverage_median": round(float(np.median([r.get("coverage", 0.0) for r in rows])), 3),
        "on_table_median": round(float(np.median([r.get("on_table", 0.0) for r in rows])), 3),
        "robot_time_median_s": round(float(np.median([r["robot_time_s"] for r in rows])), 2),
        "iou": [round(float(x), 3) for x in iou],
    }


def fold_step_states(runs: list[str], *, after: bool = False) -> list[Path]:
    """The state saved just before (``after``: at the end of) each ``fold`` step of these run
    directories (``clothfold fold --save-states``), by seed."""
    files = []
    for run in runs:
        states = Path(run, "states")
        if not states.is_dir():
            raise SystemExit(f"--from-runs: {run} has no states/ (run it with --save-states)")
        for sd in sorted(states.glob("seed_*"), key=lambda p: int(p.name[5:])):
            saved = sorted(sd.glob("*.npz"))
            for i, f in enumerate(saved):
                if f.stem.endswith("_fold") and (after or i):
                    files.append(f if after else saved[i - 1])
    return files


def _value(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return None if text.lower() == "none" else text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument(
        "--states",
        default="verification_states",
        help="a state set's directory, or 'verification_states' (default) or 'states'",
    )
    ap.add_argument("--kind", default="both_held", help="states of this kind (default both_held)")
    ap.add_argument(
        "--variant",
        nargs="+",
        action="append",
        metavar="NAME [key=value ...]",
        help="a named variant with SimConfig overrides (repeatable); default: 'default' only",
    )
    ap.add_argument(
        "--from-runs",
        nargs="+",
        default=None,
        metavar="RUN",
        help="fold from the pre-fold states of these fold --save-states run directories",
    )
    ap.add_argument("--limit", type=int, default=None, help="at most this many states")
    ap.add_argument("--figures", default=None, help="write a top view per result here")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    from clothfold.sim.scenarios import library_index

    variants: dict[str, tuple[tuple[str, Any], ...]] = {}
    for spec in args.variant or [["default"]]:
        name, *pairs = spec
        kv = []
        for p in pairs:
            k, _, v = p.partition("=")
            kv.append((k, _value(v)))
        variants[name] = tuple(sorted(kv))
    if args.from_runs:
        files = fold_step_states(args.from_runs)
        source = ", ".join(args.from_runs)
    else:
        index = library_index(None if args.states == "states" else args.states)
        d = Path(index["directory"])
        files = [d / e["file"] for e in index["states"] if e.get("kind") == args.kind]
        source = str(d)
    if args.limit is not None:
        files = files[: args.limit]
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    with process_pool(max(1, args.jobs)) as pool:
        futures = [
            pool.submit(_fold, str(f), name, ov, args.figures)
            for name, ov in variants.items()
            for f in files
        ]
        for f in futures:
            r = f.result()
            rows.append(r)
            print(json.dumps(r), flush=True)
    summary = {n: _summary([r for r in rows if r["variant"] == n]) for n in variants}
    base = {r["file"]: r.get("iou", 0.0) for r in rows if r["variant"] == "default"}
    for n in variants:
        if n != "default" and base:
            paired = [(r.get("iou", 0.0), base[r["file"]]) for r in rows if r["variant"] == n]
            summary[n]["better_than_default"] = f"{sum(a > b for a, b in paired)} of {len(paired)}"
    out = {
        "states": source,
        "kind": None if args.from_runs else args.kind,
        "variants": {n: dict(ov) for n, ov in variants.items()},
        "summary": summary,
        "wall_s": round(time.perf_counter() - t0, 1),
        "rows": rows,
    }
    print(json.dumps(out["summary"], indent=1))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
