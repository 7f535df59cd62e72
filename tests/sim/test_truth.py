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


def test_marker_truth_on_the_flat_shirt_seen_from_above(sim_config):
    # the flat shirt on the table, back panel up, the head camera straight above it: the back
    # markers face the camera and are whole in view, the front ones face the table, hidden
    import mujoco

    from clothfold.perception import default_perceiver

    cfg = replace(sim_config, image_width=640, image_height=480, head_fovy=60.0)
    robot = SimRobot(cfg, seed=1)
    m, d, ids = robot.model, robot.data, robot.scene.ids
    V = robot.scene.rest_vertices
    flat = np.stack([V[:, 2] + 0.3, V[:, 0], cfg.table_top + 0.01 + 0 * V[:, 0]], 1)
    flat[:, 2] += np.where(V[:, 1] > 0, 0.008, 0.0)
    d.qpos[ids.vert_qpos] = flat - V
    d.qvel[:] = 0
    d.mocap_pos[ids.head_mocap] = [flat[:, 0].mean(), 0.0, cfg.table_top + 0.8]
    d.mocap_quat[ids.head_mocap] = [1, 0, 0, 0]
    mujoco.mj_forward(m, d)
    recorder = TruthRecorder()
    robot.add_truth_observer(recorder)
    view = robot.render_view("head")
    t = recorder[view]
    back = robot.scene.mesh.marker_sides == 1
    # (cosines to the camera centre: about 0.9 at the image border)
    assert np.all(t["marker_facing"][back] > 0.85) and np.all(t["marker_facing"][~back] < -0.85)
    assert not t["marker_visible"][~back].any()
    assert t["marker_visible"][back].all() and t["marker_whole_visible"][back].all()
    assert np.all(t["marker_whole_visible"] <= t["marker_visible"])
    # the detector finds (nearly) every back marker, where the truth puts its centre
    det = default_perceiver(robot.scene.mesh).detect(view)
    where = {int(i): k for k, i in enumerate(t["marker_ids"])}
    found = {int(i): c for i, c in zip(det.ids, det.centres, strict=True)}
    assert set(found) <= {int(i) for i in t["marker_ids"][back]}
    assert len(found) >= back.sum() - 2
    err = [np.linalg.norm(c - t["marker_pixels"][where[i]]) for i, c in found.items()]
    assert max(err) < 2.0
    # the nine points of each printed square: the centre where the marker is, the corners where
    # the detector finds them (its corners are the square's, in OpenCV order up to a rotation)
    sq = t["marker_square_pixels"]
    assert sq.shape == (len(t["marker_ids"]), 9, 2)
    np.testing.assert_allclose(sq[back, 4], t["marker_pixels"][back], atol=0.5)
    for i, corners in zip(det.ids, det.corners, strict=True):
        truth_corners = sq[where[int(i)]][[0, 2, 8, 6]]
        err = min(np.abs(np.roll(truth_corners, r, axis=0) - corners).max() for r in range(-3, 4))
        assert err < 4.0  # px
    # the bent-marker pass adds nothing wrong on flat cloth
    bent = default_perceiver(robot.scene.mesh, bent_markers=True).detect(view)
    assert set(found) <= set(bent.ids.tolist()) <= {int(i) for i in t["marker_ids"][back]}
