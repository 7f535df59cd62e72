"""Cost of the simulator per variant, against a plain flex sheet measured in the same run.

Prints one JSON object. For each variant (``before``: main's settings before the speed work;
``default``: ``SimConfig()``; physics variants as in ``bench_physics_ab.py``) and each seed: the
wall time of the pick-up plus one 8-stop scan, its robot (simulated) time, and the simulated
seconds per wall second of the hanging shirt (the gripper still). The reference is 1,000 steps of
a plain 23 x 23-vertex flex sheet with self-collision falling on a plane (2 ms, CG 1e-6; about
the shirt's vertex count), timed in the same process before and after, so that the ratio
"pick-up + scan / 1,000 reference steps" does not depend on the machine's speed or load.

    OMP_NUM_THREADS=1 python benchmarks/bench_scan_cost.py --seeds 20 21 --variants before default
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import statistics
import time

import mujoco

from clothfold.sim import SimConfig, SimRobot

VARIANTS: dict[str, dict[str, float]] = {
    # main before issue 14: 2 ms, turns at 1 rad/s, hanging settles always to their 1 s limit
    "before": {
        "timestep": 0.002,
        "solver_tolerance": 1e-6,
        "scan_rate": 1.0,
        "hang_settle_speed": 1e-9,
        "air_damping": 0.0,
    },
    "default": {},  # SimConfig() as it is now
    "2ms_tol1e-6": {"timestep": 0.002, "solver_tolerance": 1e-6},
    "4ms_tol1e-5": {"timestep": 0.004, "solver_tolerance": 1e-5},
    "5ms_tol1e-5": {"timestep": 0.005, "solver_tolerance": 1e-5},
    "5ms_tol1e-5_air1": {"timestep": 0.005, "solver_tolerance": 1e-5, "air_damping": 1.0},
}

SHEET = """
<mujoco>
  <option timestep="0.002" integrator="discrete" solver="CG" tolerance="1e-6" iterations="100"/>
  <worldbody>
    <geom type="plane" size="2 2 0.1"/>
    <flexcomp name="sheet" type="grid" count="23 23 1" spacing="0.04 0.04 0.04" pos="0 0 0.6"
              radius="0.004" dim="2" mass="0.2">
      <contact selfcollide="auto" condim="3" solref="0.003 1"/>
      <edge equality="false"/>
      <elasticity young="5e5" poisson="0.3" thickness="1e-3" damping="0.01" elastic2d="both"/>
    </flexcomp>
  </worldbody>
</mujoco>
"""


def reference_sheet_seconds(n_steps: int = 1000) -> float:
    """Wall time of ``n_steps`` of the reference sheet (compiled and reset first)."""
    m = mujoco.MjModel.from_xml_string(SHEET)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    t = time.perf_counter()
    for _ in range(n_steps):
        mujoco.mj_step(m, d)
    return time.perf_counter() - t


def hanging_real_time_factor(robot: SimRobot, seconds: float = 1.0) -> float:
    """Simulated seconds per wall second while the held shirt hangs still."""
    t = time.perf_counter()
    robot.step(seconds)
    return seconds / (time.perf_counter() - t)


def _log_hanging_settles(robot: SimRobot) -> list[float]:
    """Record how long each settle of the hanging shirt runs (its limit: ``hang_settle_time``)."""
    log: list[float] = []
    settle = robot.physics.settle_hanging

    def logged() -> float:
        t = settle()
        log.append(t)
        return t

    robot.physics.settle_hanging = logged  # type: ignore[method-assign]
    return log


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[20, 21])
    ap.add_argument("--views", type=int, default=8, help="scan stops")
    ap.add_argument("--variants", nargs="+", default=["before", "default"], choices=list(VARIANTS))
    args = ap.parse_args()

    ref = [reference_sheet_seconds()]
    rows = []
    for name in args.variants:
        for seed in args.seeds:
            robot = SimRobot(SimConfig(**VARIANTS[name]), seed=seed)
            settles = _log_hanging_settles(robot)
            t0, r0 = time.perf_counter(), robot.time
            arm = robot.pick_up_highest_point()
            views = robot.scan(arm, args.views) if arm is not None else []
            wall, sim = time.perf_counter() - t0, robot.time - r0
            rtf = hanging_real_time_factor(robot) if arm is not None and not robot.fault else None
            rows.append(
                {
                    "variant": name,
                    "seed": seed,
                    "picked_up": arm is not None,
                    "views": len(views),
                    "fault": robot.fault,
                    "pickup_scan_wall_s": round(wall, 2),
                    "pickup_scan_robot_s": round(sim, 2),
                    "wall_per_robot_s": round(wall / sim, 2) if sim > 0 else None,
                    "hanging_real_time_factor": None if rtf is None else round(rtf, 3),
                    "hanging_settles_s": [round(t, 3) for t in settles],
                }
            )
            ref.append(reference_sheet_seconds())
    ref_s = statistics.median(ref)
    by_variant = {}
    for name in args.variants:
        mine = [r for r in rows if r["variant"] == name and r["picked_up"]]
        walls = [r["pickup_scan_wall_s"] for r in mine]
        rtfs = [r["hanging_real_time_factor"] for r in mine if r["hanging_real_time_factor"]]
        by_variant[name] = {
            "pickup_scan_wall_s_median": statistics.median(walls) if walls else None,
            "ratio_to_1000_reference_steps": round(statistics.median(walls) / ref_s, 2)
            if walls
            else None,
            "hanging_real_time_factor_median": statistics.median(rtfs) if rtfs else None,
            "pickup_scan_robot_s_median": statistics.median(
                [r["pickup_scan_robot_s"] for r in mine]
            )
            if mine
            else None,
            "hanging_settles_ended_early": sum(
                t < SimConfig(**VARIANTS[name]).hang_settle_time - 1e-9
                for r in mine
                for t in r["hanging_settles_s"]
            ),
            "hanging_settles": sum(len(r["hanging_settles_s"]) for r in mine),
        }
    print(
        json.dumps(
            {
                "reference_1000_steps_s": {
                    "median": round(ref_s, 3),
                    "all": [round(x, 3) for x in ref],
                },
                "variants": by_variant,
                "runs": rows,
            }
        )
    )


if __name__ == "__main__":
    main()
