"""A simulator view saved and loaded (clothfold.views_io): exact, and its cloud on the shirt."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from clothfold.sim import SimRobot
from clothfold.views_io import load_view, save_view

pytestmark = pytest.mark.sim


def test_a_rendered_view_round_trips_and_its_cloud_lies_on_the_shirt(sim_config, tmp_path):
    config = replace(sim_config, settle_time=0.05, image_width=64, image_height=48)
    robot = SimRobot(config, seed=1)  # the shirt dropped on the table, hardly settled
    view = robot.render_view("head", shadows=True)
    assert view.mask.any()
    loaded = load_view(save_view(view, tmp_path / "view"))
    assert np.array_equal(loaded.rgb, view.rgb) and np.array_equal(loaded.mask, view.mask)
    assert loaded.depth.dtype == view.depth.dtype
    assert np.array_equal(loaded.depth, view.depth, equal_nan=True)
    assert np.array_equal(loaded.intrinsics, view.intrinsics)
    assert np.array_equal(loaded.camera_pose, view.camera_pose)
    assert (loaded.camera, loaded.shadows, loaded.arm) == ("head", True, view.arm)
    # the cloud is in the world frame: every point is on the shirt's surface (the mesh's
    # vertices, 6 cm apart, are the truth here; the files hold none of it)
    cloud = trimesh.load(tmp_path / "view" / "cloud.ply")
    assert len(cloud.vertices) > 0
    distance, _ = cKDTree(robot.truth(markers=False)["cloth_vertices"]).query(cloud.vertices)
    assert np.max(distance) < 0.06


def test_run_episode_saves_the_views_the_procedure_gets(sim_config, tmp_path, monkeypatch):
    """run_episode's wiring, without an episode: a stand-in procedure scans once."""
    import clothfold.sim.episode as episode_module
    from clothfold.procedure import EpisodeRecord, StepRecord
    from clothfold.views_io import load_views

    config = replace(sim_config, settle_time=0.05, image_width=64, image_height=48)
    # a "scan" of one stop without turning: the head camera now
    monkeypatch.setattr(SimRobot, "scan", lambda self, arm, n: [self.render_view("head")])
    got = {}

    class OneScan:
        def __init__(self, robot):
            self.robot = robot

        def run(self, *, rng, on_step):
            got["views"] = self.robot.scan("left", 1)  # the robot run_episode hands on
            on_step(StepRecord("pickup", 1.0, 1.0))
            got["views"] += self.robot.scan("left", 1)
            on_step(StepRecord("scan", 1.0, 1.0))
            return EpisodeRecord()

    monkeypatch.setattr(episode_module, "build_procedure", lambda robot, mesh, **kw: OneScan(robot))
    steps = []
    record = episode_module.run_episode(
        5,
        sim_config=config,
        scorer=None,
        on_step=steps.append,
        save_states=tmp_path / "states",
        save_views=tmp_path / "views",
    )
    assert record.seed == 5 and [s.kind for s in steps] == ["pickup", "scan"]
    assert sorted(p.name for p in (tmp_path / "states").iterdir()) == [
        "000_pickup.npz",
        "001_scan.npz",
    ]
    names = sorted(p.name for p in (tmp_path / "views").iterdir())
    assert names == ["index.json", "view_0000_pickup", "view_0001_scan"]
    loaded = load_views(tmp_path / "views")
    for a, b in zip(loaded, got["views"], strict=True):
        assert np.array_equal(a.depth, b.depth, equal_nan=True) and np.array_equal(a.rgb, b.rgb)
