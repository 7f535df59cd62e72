"""Shared fixtures of the MuJoCo backend tests: a coarse shirt, a saved hanging state, an episode.

The expensive parts run once per session: :func:`hanging` settles the dropped shirt, picks it up
and saves the simulator state; tests that need the hanging shirt load it into their own robot
(:meth:`Hanging.robot`), so they do not depend on one another. :func:`episode` continues from
that state through a scan, two grasps, verification and the fold; its tests read its records.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mujoco")

from episode_helpers import EDGE

from clothfold.garment import build_tshirt_mesh
from clothfold.sim import SimConfig, SimRobot, SimState, TruthRecorder
from clothfold.sim.grasp import cloth_in_closing_region
from clothfold.sim.hands import held_patch
from clothfold.sim.stages import run_stage
from clothfold.transforms import frame_from_axes

SEED = 2


@pytest.fixture(scope="session")
def episode_seed() -> int:
    return SEED


@pytest.fixture(scope="session")
def coarse_mesh():
    return build_tshirt_mesh(edge_length=EDGE)


@pytest.fixture(scope="session")
def sim_config(coarse_mesh) -> SimConfig:
    return SimConfig(mesh=coarse_mesh, image_width=320, image_height=240, scan_rate=3.0)


@dataclass
class GraspPose:
    position: np.ndarray
    rotation: np.ndarray
    opening: float


@dataclass
class Episode:
    robot: SimRobot
    records: dict[str, Any] = field(default_factory=dict)
    truths: TruthRecorder = field(default_factory=TruthRecorder)
    """Ground truth of every view the episode captured."""


def _lowest_edge_pose(robot: SimRobot, arm: str) -> GraspPose | None:
    """From ground truth: pinch hanging cloth from below, across the local sheet.

    Tries the lowest vertices (bottom first) and returns the first pose that ``arm`` reaches and
    whose closing would hold cloth right now (the scene's grasp model, ``held_patch``).
    """
    X = robot.truth()["cloth_vertices"]
    faces = robot.scene.mesh.faces
    for i in np.argsort(X[:, 2])[:150]:
        low = X[i]
        nb = X[np.linalg.norm(X - low, axis=1) < 0.1]
        nb = nb - nb.mean(axis=0)
        _, vec = np.linalg.eigh(nb.T @ nb)
        n = vec[:, 0].copy()
        n[2] = 0.0
        if np.linalg.norm(n) < 1e-6:
            continue
        pose = GraspPose(low + np.array([0.0, 0.0, 0.035]), frame_from_axes([0, 0, 1], n), 0.08)
        inside = cloth_in_closing_region(X, faces, pose.position, pose.rotation, pose.opening)
        held = held_patch(inside, robot.config.grasp_model, robot.config.min_pad_cover)
        if held.size and robot.reachable(arm, pose):
            return pose
    return None


def _empty_air_pose(robot: SimRobot, arm: str) -> GraspPose | None:
    """A reachable pose well away from the cloth (>= 0.25 m from every vertex)."""
    X = robot.truth()["cloth_vertices"]
    k = robot.kinematics
    home = k.fk(arm, k.home_q(arm))
    side = 1.0 if arm == "left" else -1.0
    for dy in (0.0, 0.1, 0.2, 0.3):
        for dz in (0.0, -0.05, 0.05):
            p = home[:3, 3] + np.array([0.0, side * dy, dz])
            if np.min(np.linalg.norm(X - p, axis=1)) < 0.25:
                continue
            pose = GraspPose(p, home[:3, :3], 0.08)
            if robot.reachable(arm, pose):
                return pose
    return None


@dataclass
class Hanging:
    """The shirt of seed :data:`SEED` after the reset and the pick-up, as a saved state."""

    state: SimState
    arm: str | None
    records: dict[str, Any]

    def robot(self, config: SimConfig) -> SimRobot:
        """A fresh robot that continues from the saved state."""
        robot = SimRobot(config)
        robot.load_state(self.state)
        return robot


@pytest.fixture(scope="session")
def hanging(sim_config) -> Hanging:
    """reset(SEED) -> pick up, recorded and saved: the start of the simulator tests' episodes."""
    robot = SimRobot(sim_config)
    robot.reset(SEED)
    t = robot.truth()
    rec: dict[str, Any] = {}
    rec["reset"] = {
        "vertices": t["cloth_vertices"],
        "speed": float(np.max(np.abs(robot.data.qvel[robot.scene.ids.vert_dof]))),
        "fault": robot.fault,
        "time": robot.time,
    }
    arm = robot.pick_up_highest_point()
    t = robot.truth()
    rec["pickup"] = {
        "arm": arm,
        "vertices": t["cloth_vertices"],
        "held": t["held_vertices"],
        "gripper": robot.gripper_pose(arm) if arm else None,
        "holding": robot.holding(arm) if arm else False,
        "fault": robot.fault,
        "time": robot.time,
    }
    state = robot.save_state(name="after pickup", info={"seed": SEED, "arm": arm})
    return Hanging(state=state, arm=arm, records=rec)


@pytest.fixture(scope="session")
def episode(sim_config, hanging) -> Episode:
    """From the hanging shirt: scan -> empty-air grasp -> edge grasp -> verification -> fold."""
    robot = hanging.robot(sim_config)
    ep = Episode(robot)
    robot.add_truth_observer(ep.truths)
    rec = ep.records
    rec.update(hanging.records)
    arm = hanging.arm
    if arm is None:
        return ep
    rec["scan"] = {"views": robot.scan(arm, 3), "fault": robot.fault}
    held = robot.truth()["held_vertices"][arm]
    before = (robot.gripper_pose(arm), robot.truth()["cloth_vertices"][held])
    t0 = robot.time
    robot.rotate_held(arm, np.pi / 2)
    rec["rotate"] = {
        "before": before,
        "after": (robot.gripper_pose(arm), robot.truth()["cloth_vertices"][held]),
        "duration": robot.time - t0,
        "fault": robot.fault,
    }
    free = "right" if arm == "left" else "left"
    robot.step(0.6)
    air = _empty_air_pose(robot, free)
    rec["air"] = {"pose": air, "outcome": robot.grasp(free, air) if air is not None else None}
    rec["air"]["holding"] = robot.holding(free)
    rec["air"]["truth"] = robot.truth(markers=False)["grasp"].get(free)
    pose = _lowest_edge_pose(robot, free)
    rec["edge"] = {"pose": pose}
    if pose is None:
        return ep
    before = robot.truth()["cloth_vertices"]
    out = robot.grasp(free, pose)
    rec["edge"].update(outcome=out, before=before, truth=robot.truth(), fault=robot.fault)
    rec["edge"]["grasp_truth"] = rec["edge"]["truth"]["grasp"][free]
    if out.success:
        rec["edge"]["gripper"] = robot.gripper_pose(free)
        rec["edge"]["state"] = robot.save_state(name="both held", info={"seed": SEED})
        spacing = robot.verification.hold_width()  # the fold's, before the presentation
        rec["verify"] = {"views": robot.present_for_verification(), "fault": robot.fault}
        rec["verify"]["spacing"] = (spacing, robot.verification.hold_width())
        # the fold as a stage from the state before it, in this robot (its row is tested too)
        before_fold = robot.save_state(name="before fold", info={"seed": SEED})
        rec["fold_stage"] = run_stage("fold", [before_fold], robot=robot)[0]
        rec["fold"] = {
            "ran": rec["fold_stage"]["ran"],
            "truth": robot.truth(),
            "fault": robot.fault,
        }
    return ep


@pytest.fixture(scope="session")
def states_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("states")


@pytest.fixture(scope="session")
def views_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("views")


@pytest.fixture(scope="session")
def short_episode(sim_config, states_dir, views_dir):
    """Seed ``SHORT_SEED`` from reset to its end (two grasps at most), in this process."""
    from episode_helpers import SHORT_PROCEDURE, SHORT_SEED

    from clothfold.procedure import ProcedureConfig
    from clothfold.sim.episode import run_episode

    return run_episode(
        SHORT_SEED,
        sim_config=sim_config,
        config=ProcedureConfig(**SHORT_PROCEDURE),
        save_states=states_dir,
        save_views=views_dir,
    )


@pytest.fixture(scope="session")
def tiny_collection(sim_config, tmp_path_factory) -> tuple[Any, dict[str, Any]]:
    """One grasp attempt collected from seed ``SEED`` in this process: ``(csv path, summary)``."""
    from clothfold.sim.collect import collect_grasps

    out = tmp_path_factory.mktemp("collection") / "grasps.csv"
    summary = collect_grasps(
        1, out, seed=SEED, attempts_per_episode=1, sim_config=sim_config, n_views=3, progress=False
    )
    return out, summary


# -- the shared session fixtures, one worker each under pytest-xdist ---------------------------

_GROUPS = (
    ("sim_hanging", {"hanging", "episode"}),
    ("sim_short_episode", {"short_episode", "states_dir", "views_dir"}),
    ("sim_collection", {"tiny_collection"}),
)


def pytest_collection_modifyitems(config, items):
    """Keep the tests of one expensive session fixture on one xdist worker (``--dist loadgroup``).

    Without it each worker that meets such a test builds the fixture again (a pick-up, an
    episode, a collection: a minute or more each); with it every other test spreads freely.
    """
    for item in items:
        names = set(getattr(item, "fixturenames", ()))
        for group, fixtures in _GROUPS:
            if names & fixtures:
                item.add_marker(pytest.mark.xdist_group(group))
                break
