"""The pick-up passes over points no arm can reach (issue: seed 14's highest points were)."""

import numpy as np
import pytest

import clothfold.sim.pickup as pickup_mod
from clothfold.sim import SimRobot


@pytest.fixture(scope="module")
def robot(sim_config):
    return SimRobot(sim_config)


def _cloud():
    # a 40 x 40 cm patch 1 cm apart, highest at the far edge (large x)
    x, y = np.meshgrid(np.linspace(0.6, 1.0, 41), np.linspace(-0.2, 0.2, 41))
    return np.c_[x.ravel(), y.ravel(), 0.6 + 0.2 * (x.ravel() - 0.6)]


def test_unreachable_points_cost_no_attempt(robot, monkeypatch):
    pts = _cloud()
    calls = []

    def fake_pick_at(top, cloud):
        reachable = top[0] < 0.85
        calls.append((top.copy(), reachable))
        return None, reachable  # missed where reachable, nothing tried where not

    monkeypatch.setattr(pickup_mod, "cloud", lambda frame: pts)
    monkeypatch.setattr(robot.pickup.cameras, "head_frame", lambda: None)
    monkeypatch.setattr(robot.pickup, "_pick_at", fake_pick_at)
    assert robot.pickup._pick_up() is None
    reach = [r for _, r in calls]
    assert sum(reach) == robot.config.pickup_candidates  # that many reachable points tried
    assert not any(reach[: reach.index(True)])  # the unreachable ones came first (highest)
    assert reach.index(True) > 0
    tops = np.array([t for t, _ in calls])
    assert np.all(np.diff(tops[:, 2]) <= 1e-12)  # highest first
    # distinct points, 5 cm apart
    d = np.linalg.norm(tops[:, None, :2] - tops[None, :, :2], axis=2)
    assert d[np.triu_indices(len(tops), 1)].min() >= 0.05


def test_a_cloud_out_of_reach_everywhere_ends(robot, monkeypatch):
    pts = _cloud()
    calls = []
    monkeypatch.setattr(pickup_mod, "cloud", lambda frame: pts)
    monkeypatch.setattr(robot.pickup.cameras, "head_frame", lambda: None)
    monkeypatch.setattr(
        robot.pickup, "_pick_at", lambda top, cloud: (calls.append(top), (None, False))[1]
    )
    assert robot.pickup._pick_up() is None
    assert 0 < len(calls) <= pickup_mod.MAX_PICKUP_POINTS
