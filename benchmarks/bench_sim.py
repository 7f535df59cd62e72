"""Speed of the MuJoCo backend: physics steps per second, render passes, pick-up + scan.

Prints one JSON object. Run with one OpenMP thread on a quiet machine, e.g.

    OMP_NUM_THREADS=1 python benchmarks/bench_sim.py                 # packaged mesh
    OMP_NUM_THREADS=1 python benchmarks/bench_sim.py --edge-length 0.06 --views 4

Figures are medians over ``--repeats`` chunks. "lying" is the crumpled shirt on the table right
after ``reset``; "hanging" is the shirt held by one gripper right after the pick-up (both with
self-collision on). Real-time factor = simulated seconds per wall second.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import statistics
import time

import mujoco
import numpy as np

from clothfold.sim import SimConfig, SimRobot


def steps_per_second(robot: SimRobot, n_steps: int, repeats: int) -> dict:
    dt = robot.config.timestep
    rates = []
    for _ in range(repeats):
        t = time.perf_counter()
        robot.step(n_steps * dt)
        rates.append(n_steps / (time.perf_counter() - t))
    sps = statistics.median(rates)
    return {
        "steps_per_s": round(sps, 1),
        "real_time_factor": round(sps * dt, 3),
        "contacts": int(robot.data.ncon),
        "fault": robot.fault,
    }


def render_times(robot: SimRobot, repeats: int) -> dict:
    cfg = robot.config
    r = mujoco.Renderer(robot.model, height=cfg.image_height, width=cfg.image_width)
    cam = robot.scene.ids.cameras["head"]
    mujoco.mj_forward(robot.model, robot.data)
    out = {}

    def timed(fn) -> float:
        fn()  # warm-up
        ts = []
        for _ in range(repeats):
            t = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t)
        return round(1000 * statistics.median(ts), 2)

    def rgb(shadows: bool):
        def f():
            r.update_scene(robot.data, camera=cam)
            r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
            r.render()

        return f

    out["rgb_shadows_ms"] = timed(rgb(True))
    out["rgb_no_shadows_ms"] = timed(rgb(False))
    r.enable_depth_rendering()
    out["depth_ms"] = timed(rgb(False))
    r.disable_depth_rendering()
    r.enable_segmentation_rendering()
    out["segmentation_ms"] = timed(rgb(False))
    r.disable_segmentation_rendering()
    r.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--edge-length", type=float, default=None, help="mesh edge [m]; packaged")
    ap.add_argument("--views", type=int, default=8)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--steps", type=int, default=100, help="steps per timing chunk")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--width", type=int, default=640)
    args = ap.parse_args()

    cfg = SimConfig(
        edge_length=args.edge_length, image_width=args.width, image_height=args.width * 3 // 4
    )
    t = time.perf_counter()
    robot = SimRobot(cfg)
    build = time.perf_counter() - t
    t = time.perf_counter()
    robot.reset(args.seed)
    reset_wall = time.perf_counter() - t
    reset_sim = float(robot.data.time)
    res: dict = {
        "mujoco": mujoco.__version__,
        "omp_threads": os.environ.get("OMP_NUM_THREADS"),
        "n_vertices": int(robot.model.nflexvert),
        "n_faces": len(robot.scene.mesh.faces),
        "image": [cfg.image_width, cfg.image_height],
        "build_s": round(build, 2),
        "reset": {"wall_s": round(reset_wall, 2), "sim_s": round(reset_sim, 2)},
    }
    res["lying"] = steps_per_second(robot, args.steps, args.repeats)
    res["render_lying"] = render_times(robot, 5)
    t0, w0 = robot.time, time.perf_counter()
    arm = robot.pick_up_highest_point()
    res["pick_up"] = {
        "arm": arm,
        "wall_s": round(time.perf_counter() - w0, 2),
        "robot_s": round(robot.time - t0, 2),
    }
    if arm is not None:
        res["hanging"] = steps_per_second(robot, args.steps, args.repeats)
        t0, w0 = robot.time, time.perf_counter()
        views = robot.scan(arm, args.views)
        res["scan"] = {
            "n_views": args.views,
            "n_images": len(views),
            "wall_s": round(time.perf_counter() - w0, 2),
            "robot_s": round(robot.time - t0, 2),
        }
        res["pick_up_plus_scan_wall_s"] = round(res["pick_up"]["wall_s"] + res["scan"]["wall_s"], 2)
        res["render_hanging"] = render_times(robot, 5)
    res["fault"] = robot.fault
    print(json.dumps(res))


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
