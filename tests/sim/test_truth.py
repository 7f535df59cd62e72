"""Ground truth on its own channel: truth(), truth observers, and neither changes the run."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from clothfold.sim import SimRobot, TruthRecorder

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def quick_config(sim_config):
    return replace(sim_config, settle_time=0.05, image_width=64, image_height=48)


def test_reading_the_truth_does_not_change_the_simulation(quick_config):
    runs = []
    robot = SimRobot(quick_config, seed=1)
    start = robot.save_state(name="after reset")
    for mode in ("none", "markers", "plain"):
        robot.load_state(start)
        for _ in range(3):
            robot.step(0.02)
            if mode == "markers":
                assert "marker_visible" in robot.truth()
            elif mode == "plain":
                assert "marker_visible" not in robot.truth(markers=False)
        runs.append((robot.data.qpos.copy(), robot.data.qvel.copy(), robot.time))
    for qpos, qvel, t in runs[1:]:
        assert np.array_equal(qpos, runs[0][0]) and np.array_equal(qvel, runs[0][1])
        assert t == runs[0][2]


def test_truth_keys_and_no_grasp_before_a_grasp(quick_config):
    robot = SimRobot(quick_config, seed=1)
    t = robot.truth(markers=False)
    assert t["held_vertices"] == {"left": [], "right": []}
    assert t["n_layers"] == {"left": 0, "right": 0}
    assert t["grasp"] == {} and t["fault"] == "" and t["time"] == robot.time
    assert t["cloth_vertices"].shape == (len(robot.scene.rest_vertices), 3)


def test_recorder_pairs_each_view_with_its_truth(quick_config):
    robot = SimRobot(quick_config, seed=1)
    recorder = TruthRecorder()
    robot.add_truth_observer(recorder)
    a, b = robot.render_view("head"), robot.render_view("left_forearm")
    robot.remove_truth_observer(recorder)
    c = robot.render_view("head")
    assert len(recorder) == 2 and [r.index for r in recorder] == [0, 1]
    assert a in recorder and b in recorder and c not in recorder
    assert recorder[a] is recorder.records[0].truth and recorder.records[1].view is b
    np.testing.assert_array_equal(recorder[a]["cloth_vertices"], robot.truth()["cloth_vertices"])
    assert set(recorder[a]) >= {"held_vertices", "marker_ids", "marker_visible", "marker_pixels"}
    with pytest.raises(KeyError):
        recorder[c]
    np.testing.assert_array_equal(a.rgb, c.rgb)  # observing changed nothing
    recorder.clear()
    assert len(recorder) == 0
