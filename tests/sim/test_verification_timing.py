"""Verification's presentation rests ``verify_settle_time`` before each view, whatever the scan's
``view_settle_time`` (its operating point is calibrated with its own settle)."""

from __future__ import annotations

import pytest

from clothfold.errors import InvalidInputError
from clothfold.sim import SimConfig
from clothfold.sim.verification import Verification


class _Physics:
    def __init__(self, config):
        self.config = config
        self.calls: list[tuple] = []

    def settle_hanging(self):
        self.calls.append(("settle_hanging",))
        return 0.2

    def settle(self, max_time, *, min_time=0.0, **_):
        self.calls.append(("settle", max_time, min_time))
        return max_time

    def look_at(self, point):
        self.calls.append(("look_at",))


class _Motion:
    def __init__(self, physics):
        self.p = physics

    def pair_plans(self, centre, width, angle, R):
        return ("pair", width, angle)

    def execute(self, plans):
        self.p.calls.append(("execute", plans[2]))


class _Cameras:
    def __init__(self, physics):
        self.p = physics

    def view(self, camera, *, arm):
        self.p.calls.append(("view", camera, arm))
        return object()


@pytest.mark.parametrize("view_settle", [0.0, 0.1, 0.5])
def test_each_view_follows_its_own_settle(view_settle):
    cfg = SimConfig(view_settle_time=view_settle, verify_settle_time=0.3)
    ph = _Physics(cfg)
    views = Verification(ph, _Motion(ph), _Cameras(ph)).present()
    assert len(views) == len(cfg.verify_angles)
    settles = [c for c in ph.calls if c[0] == "settle"]
    assert settles == [("settle", 0.3, 0.3)] * len(cfg.verify_angles)
    # the order: turn to the angle, rest, capture
    kinds = [c[0] for c in ph.calls]
    first = kinds.index("look_at")
    assert kinds[first + 1 :] == ["execute", "settle", "view"] * len(cfg.verify_angles) + [
        "execute"
    ]


def test_verify_settle_time_is_validated():
    with pytest.raises(InvalidInputError, match="verify_settle_time"):
        SimConfig(verify_settle_time=-0.2)
    assert SimConfig().verify_settle_time == 0.2
