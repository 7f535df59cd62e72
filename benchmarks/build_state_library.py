"""Build the labelled simulator state library shipped under ``data/states``.

Runs :func:`clothfold.sim.scenarios.build_state_library` on the default scene and prints the
index (one line per state: its kind, the holder, the held vertices' geodesic distances to the
shoulders, the layers held) and the library's size. Rebuild it whenever the default scene
changes (``tests/sim/test_scenarios.py`` compares the fingerprints):

    OMP_NUM_THREADS=1 python benchmarks/build_state_library.py --out data/states

``--verification`` builds the larger labelled two-gripper set of
:func:`clothfold.sim.scenarios.build_verification_set` instead (resumable; about 20 s per
candidate on 2 cores), for ``benchmarks/bench_verification_states.py``:

    OMP_NUM_THREADS=1 python benchmarks/build_state_library.py --verification --out runs/vset

The packaged set (``data/verification_states``) asks for 20 both held, 20 near misses and 8 two
layers (``--per-kind 20 20 8``; the candidates may run out first, as for two layers).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import time
from pathlib import Path

from clothfold.sim import SimRobot
from clothfold.sim.scenarios import build_state_library, build_verification_set


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="data/states", help="library directory (index.json, *.npz)")
    ap.add_argument(
        "--verification",
        action="store_true",
        help="build the labelled two-gripper verification set instead (resumable)",
    )
    ap.add_argument(
        "--per-kind",
        nargs=3,
        type=int,
        metavar=("BOTH_HELD", "NEAR_MISS", "TWO_LAYERS"),
        help="with --verification: states wanted per kind (default: the builder's 16 16 8)",
    )
    args = ap.parse_args()
    t0 = time.perf_counter()

    def progress(name: str) -> None:
        print(f"[{time.perf_counter() - t0:6.1f} s] trying {name}", flush=True)

    if args.verification:
        per_kind = None
        if args.per_kind:
            per_kind = dict(
                zip(("both_held", "near_miss", "two_layers"), args.per_kind, strict=True)
            )
        entries = build_verification_set(
            args.out, robot=SimRobot(), per_kind=per_kind, progress=progress
        )
    else:
        if args.per_kind:
            ap.error("--per-kind: needs --verification")
        entries = build_state_library(args.out, robot=SimRobot(), progress=progress)
    size = sum(f.stat().st_size for f in Path(args.out).glob("*.npz"))
    for e in entries:
        print(
            json.dumps(
                {k: e[k] for k in ("name", "kind", "holder", "shoulder_distance_m", "n_layers")}
            )
        )
    print(json.dumps({"states": len(entries), "bytes": size, "wall_s": time.perf_counter() - t0}))


if __name__ == "__main__":
    main()
