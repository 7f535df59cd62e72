"""How fast the hanging shirt comes to rest: cloth vertex speeds after the pick-up and a scan turn.

Prints one JSON object: for each seed, every ``--chunk`` physics steps for ``--seconds`` after the
pick-up (which ends with its own settle) and after one scan turn of 45°, the largest, 95th
percentile and RMS cloth vertex speed [m/s]. A settle criterion ("stop when the cloth is slower
than ...") can only end a settle early if these fall below it within the settle's time limit.

    OMP_NUM_THREADS=1 python benchmarks/bench_settle.py --seeds 21 22
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json

import numpy as np

from clothfold.sim import SimConfig, SimRobot


def _speeds(robot: SimRobot) -> list[float]:
    v = np.linalg.norm(robot.data.qvel[robot.scene.ids.vert_dof].reshape(-1, 3), axis=1)
    return [
        round(float(v.max()), 3),
        round(float(np.percentile(v, 95)), 3),
        round(float(np.sqrt(np.mean(v**2))), 4),
    ]


def _trace(robot: SimRobot, seconds: float, chunk: int) -> list[dict]:
    dt = robot.config.timestep
    out = []
    for k in range(round(seconds / (chunk * dt))):
        robot.physics.run(chunk)
        mx, p95, rms = _speeds(robot)
        out.append({"t": round((k + 1) * chunk * dt, 3), "max": mx, "p95": p95, "rms": rms})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[21, 22])
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--chunk", type=int, default=25, help="physics steps between samples")
    args = ap.parse_args()
    out = {}
    for seed in args.seeds:
        robot = SimRobot(SimConfig(), seed=seed)
        arm = robot.pick_up_highest_point()
        if arm is None:
            out[seed] = {"picked_up": False}
            continue
        hang = _trace(robot, args.seconds, args.chunk)
        robot.scanning.rotate(arm, np.pi / 4)
        turn = _trace(robot, args.seconds, args.chunk)
        out[seed] = {"picked_up": True, "after_pickup": hang, "after_turn": turn}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
