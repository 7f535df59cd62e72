"""The fold (paper Sec. III-B step 8) from saved two-gripper states: IoU with the ideal outline.

From every state of a labelled set in which both grippers hold cloth — by default the
``both_held`` states of the packaged verification set (``data/verification_states``: each gripper
truly at a different shoulder) — the robot folds (``SimRobot.fold``) and the final cloth is scored
against the ideal folded outline (:func:`clothfold.experiments.fold_quality`). Variants of the
fold's settings run on the same states in one run (``--variant NAME key=value ...``, any
:class:`~clothfold.sim.SimConfig` field; ``default`` is the shipped configuration), so their
distributions compare side by side. ``--figures DIR`` writes a top view of every result
(:func:`clothfold.experiments.fold_top_view`) beside the ideal outline.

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
    """One simulator per process and variant."""
    from clothfold.sim import SimConfig, SimRobot

    if overrides not in _CTX:
        _CTX.clear()  # one variant at a time per process keeps memory flat
        _CTX[overrides] = SimRobot(SimConfig(**dict(overrides)))
    return _CTX[overrides]


def _fold(
    path: str, variant: str, overrides: tuple[tuple[str, Any], ...], figures: str | None
) -> dict[str, Any]:
    from clothfold.experiments import fold_quality
    from clothfold.sim import SimState
    from clothfold.sim.episode import ideal_fold_outline

    robot = _robot(overrides)
    mesh = robot.scene.mesh
    t0 = time.perf_counter()
    state = SimState.load(path)
    robot.load_state(state)
    t_robot = robot.time
    ran = bool(robot.fold())
    row: dict[str, Any] = {
        "state": state.name,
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

            out = Path(figures) / f"{variant}__{state.name}.png"
            out.parent.mkdir(parents=True, exist_ok=True)
            fold_top_view(
                verts,
                mesh.faces,
                table_height=robot.config.table_top,
                outline_size=size,
                path=out,
                title=f"{variant} {state.name}: IoU {q['iou']:.2f}",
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
    index = library_index(None if args.states == "states" else args.states)
    d = Path(index["directory"])
    entries = [e for e in index["states"] if e.get("kind") == args.kind]
    if args.limit is not None:
        entries = entries[: args.limit]
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    with process_pool(max(1, args.jobs)) as pool:
        futures = [
            pool.submit(_fold, str(d / e["file"]), name, ov, args.figures)
            for name, ov in variants.items()
            for e in entries
        ]
        for f in futures:
            r = f.result()
            rows.append(r)
            print(json.dumps(r), flush=True)
    out = {
        "states": str(d),
        "kind": args.kind,
        "variants": {n: dict(ov) for n, ov in variants.items()},
        "summary": {n: _summary([r for r in rows if r["variant"] == n]) for n in variants},
        "wall_s": round(time.perf_counter() - t0, 1),
        "rows": rows,
    }
    print(json.dumps(out["summary"], indent=1))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
