"""The folding task as a Gymnasium environment: a random and the greedy policy on one seed.

Makes ``clothfold/Fold-v0`` (:class:`clothfold.sim.gym_env.FoldingEnv`: one step is one regrasp
decision, the action the mesh vertex to grasp next), runs one episode with a policy that picks a
valid action at random (``action_space.sample(mask=obs["action_mask"])``) and one with the
paper's greedy policy (``env.unwrapped.greedy_action(obs)``) from the same seed, and prints each
return with how the episode ended. The fold IoU comes from the simulator's ground truth in
``info``, which is for evaluation only.

Needs the ``gym`` extra (``pip install 'clothfold[gym]'``). A whole episode takes minutes on the
default shirt; a coarse mesh, small images and few scan stops run much faster:

    python examples/gym_random_and_greedy.py --seed 0 --edge-length 0.06 --image-size 320 240 \\
        --views 2 --max-grasps 6
"""

from __future__ import annotations

import argparse
from typing import Any

import gymnasium

import clothfold.sim.gym_env  # registers clothfold/Fold-v0
from clothfold.procedure import ProcedureConfig
from clothfold.sim import SimConfig


def random_policy(env: gymnasium.Env, obs: dict[str, Any]) -> int:
    """A valid action (a seen marker's vertex) drawn at random from the action space."""
    return int(env.action_space.sample(mask=obs["action_mask"]))


def greedy_policy(env: gymnasium.Env, obs: dict[str, Any]) -> int:
    """The paper's greedy choice: the seen point geodesically nearest the target shoulder(s)."""
    return env.unwrapped.greedy_action(obs)


def run_policy(env: gymnasium.Env, policy, seed: int, max_steps: int | None = None) -> dict:
    """One episode of ``policy`` from ``seed``: the return, how it ended and the last info."""
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    total, steps = 0.0, 0
    terminated = truncated = False
    while not (terminated or truncated):
        if max_steps is not None and steps >= max_steps:
            break
        obs, reward, terminated, truncated, info = env.step(policy(env, obs))
        total += float(reward)
        steps += 1
    quality = info.get("fold_quality") or {}
    return {
        "return": total,
        "steps": steps,
        "grasps": info["grasps"],
        "reason": info["reason"] or f"stopped after {steps} steps",
        "fold_iou": quality.get("iou"),
        "info": info,
    }


def compare(env: gymnasium.Env, seed: int, max_steps: int | None = None) -> dict[str, dict]:
    """The random and the greedy policy, one episode each, from the same seed."""
    return {
        name: run_policy(env, policy, seed, max_steps)
        for name, policy in (("random", random_policy), ("greedy", greedy_policy))
    }


def main(argv: list[str] | None = None) -> dict[str, dict]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--edge-length", type=float, default=None, help="shirt mesh edge [m]")
    parser.add_argument("--image-size", type=int, nargs=2, default=None, metavar=("W", "H"))
    parser.add_argument("--views", type=int, default=8, help="stops per 360° scan")
    parser.add_argument("--max-grasps", type=int, default=20)
    parser.add_argument("--max-steps", type=int, default=None, help="stop each episode early")
    args = parser.parse_args(argv)

    kw: dict[str, Any] = {}
    if args.edge_length:
        kw["edge_length"] = args.edge_length
    if args.image_size:
        kw["image_width"], kw["image_height"] = args.image_size
    env = gymnasium.make(
        clothfold.sim.gym_env.ENV_ID,
        sim_config=SimConfig(**kw),
        config=ProcedureConfig(n_views=args.views, max_grasps=args.max_grasps),
        reset_cache=1,  # the second episode starts from the first one's reset, not simulated again
    )
    results = compare(env, args.seed, args.max_steps)
    env.close()
    for name, r in results.items():
        iou = "" if r["fold_iou"] is None else f", fold IoU {r['fold_iou']:.2f}"
        print(
            f"{name:>6}: return {r['return']:+.1f} in {r['steps']} steps, "
            f"{r['grasps']} grasps, {r['reason']}{iou}"
        )
    return results


if __name__ == "__main__":
    main()
