"""clothfold.sim.gym_env: the folding task as a Gymnasium environment (coarse shirt, one stop).

One environment serves the module (its reset cache keeps the moments after the resets, so the
seeds that come back cost no simulation): gymnasium's ``check_env``, the action checks, a greedy
episode up to the grasp budget, then the example's two policies for one step each.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium")

import gymnasium
from gymnasium.utils.env_checker import check_env, data_equivalence

from clothfold.errors import InvalidInputError
from clothfold.procedure import ProcedureConfig
from clothfold.sim.gym_env import ENV_ID, FoldingEnv

pytestmark = [pytest.mark.sim, pytest.mark.slow]

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "gym_random_and_greedy.py"
SEED = 123  # one of check_env's seeds: cached by then
OBS_KEYS = {
    "marker_ids",
    "marker_positions",
    "n_markers",
    "held_vertex",
    "holding_arm",
    "action_mask",
    "depth",
}


@pytest.fixture(scope="module")
def env(sim_config):
    env = gymnasium.make(
        ENV_ID,
        sim_config=sim_config,
        config=ProcedureConfig(n_views=1, max_grasps=2),
        depth_shape=(12, 16),
        reset_cache=8,
    )
    yield env
    env.close()


def test_passes_gymnasiums_env_checker(env):
    assert isinstance(env.unwrapped, FoldingEnv)
    check_env(env.unwrapped)  # warnings are errors here (pyproject filterwarnings)


def test_observation_has_no_truth_and_actions_are_checked(env):
    # the first seed whose one-view scan decoded markers (check_env's seed is cached by now)
    for seed in (SEED, 1, 2, 3):
        obs, info = env.reset(seed=seed)
        assert set(obs) == OBS_KEYS and obs in env.observation_space
        if int(obs["n_markers"]) > 0:
            break
    n = int(obs["n_markers"])
    assert (
        n > 0 and np.all(obs["marker_ids"][n:] == -1) and np.all(np.diff(obs["marker_ids"][:n]) > 0)
    )
    assert int(obs["holding_arm"]) in (0, 1) and int(obs["held_vertex"]) >= 0
    mask = obs["action_mask"]
    assert mask.any() and mask[int(obs["held_vertex"])] == 0
    assert {"true_held", "truly_at_shoulders", "reason"} <= set(info) and info["reason"] == ""
    # a vertex that is not a valid grasp point: nothing happens, a small penalty
    unseen = int(np.flatnonzero(mask == 0)[0])
    obs2, reward, terminated, truncated, info2 = env.step(unseen)
    assert reward == pytest.approx(-0.1) and not terminated and not truncated
    assert info2["invalid_action"] and info2["grasps"] == 0
    assert all(np.array_equal(obs[k], obs2[k]) for k in obs)
    # outside the action space: an error naming the action
    base = env.unwrapped
    for bad in (-1, base.action_space.n, 1.5, True, "3", None):
        with pytest.raises(InvalidInputError, match="action"):
            base.step(bad)
    with pytest.raises(InvalidInputError, match="options"):
        base.reset(seed=SEED, options={"state": 1})


def test_greedy_episode_to_its_end_then_the_example_from_the_cache(env):
    seed = 5  # not reset before: the real drop, pick-up and scan
    obs, _ = env.reset(seed=seed)
    first = None
    total, done = 0.0, False
    while not done:
        action = env.unwrapped.greedy_action(obs)
        assert obs["action_mask"][action] == 1 and action == env.unwrapped.greedy_action()
        obs, reward, terminated, truncated, info = env.step(action)
        if first is None:
            first = (obs, reward, terminated, truncated, info)
        total += reward
        done = terminated or truncated
    record = env.unwrapped.record
    assert info["reason"] == record.reason != ""
    assert truncated == (info["reason"] == "grasp budget exhausted")
    assert info["grasps"] == record.grasps <= 2
    assert total == pytest.approx(-record.grasps + (10.0 if info["reason"] == "folded" else 0.0))
    assert ("fold_quality" in info) == any(s.kind == "fold" and s.info["ran"] for s in record.steps)
    assert not obs["action_mask"].any()
    with pytest.raises(gymnasium.error.ResetNeeded, match="ended"):
        env.unwrapped.step(0)
    # the example's two policies, one step each from the same seed: the reset comes from the
    # cache now, and its greedy step repeats the first step of the episode above
    spec = importlib.util.spec_from_file_location("gym_random_and_greedy", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    results = mod.compare(env, seed, max_steps=1)
    assert set(results) == {"random", "greedy"}
    assert all(r["steps"] == 1 and r["grasps"] <= 1 for r in results.values())
    greedy = results["greedy"]
    assert greedy["return"] == first[1]
    assert data_equivalence(greedy["info"], first[4], exact=True)
