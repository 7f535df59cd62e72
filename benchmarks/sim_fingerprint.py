"""Fingerprint of a short scripted simulator run: one hash per step of the state and the images.

Runs reset → pick-up → scan → turn → grasp from below with the free arm → verification → fold
(or release) on a coarse shirt and prints, after every step, a hash of ``data.qpos`` /
``data.qvel``, of the images captured and of what the robot reported. Two versions of the code
that print the same lines ran the same simulation bit for bit (same MuJoCo calls, same random
draws, same floating-point operations), which is how a restructuring of :mod:`clothfold.sim` is
checked::

    PYTHONPATH=<old>/src python benchmarks/sim_fingerprint.py > old.txt
    PYTHONPATH=<new>/src python benchmarks/sim_fingerprint.py > new.txt
    diff old.txt new.txt

It uses only the :class:`clothfold.interface.Robot` methods, ``reset``, ``gripper_pose``,
``render_view`` and ``truth()["cloth_vertices"]``, so it runs on any version of the simulator.
"""

from __future__ import annotations

import argparse
import hashlib
import os
from dataclasses import dataclass
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from clothfold.garment import build_tshirt_mesh
from clothfold.sim import SimConfig, SimRobot
from clothfold.sim.grasp import cloth_in_closing_region


@dataclass
class _Pose:
    position: np.ndarray
    rotation: np.ndarray
    opening: float


def _h(*arrays: Any) -> str:
    m = hashlib.sha256()
    for a in arrays:
        b = np.ascontiguousarray(np.asarray(a))
        m.update(str(b.dtype).encode() + str(b.shape).encode())
        m.update(b.tobytes())
    return m.hexdigest()[:16]


def _views(views: list) -> str:
    parts = []
    for v in views:
        poses = v.gripper_poses or {}
        parts.append(
            _h(
                v.rgb,
                v.depth,
                v.mask,
                v.intrinsics,
                v.camera_pose,
                v.gripper_pose,
                *[poses[a] for a in sorted(poses)],
            )
            + f":{v.camera}:{v.arm}:{v.shadows}:{sorted(poses)}"
        )
    return f"{len(views)} views " + " ".join(parts)


def _frame(approach: Any, closing: Any) -> np.ndarray:
    a = np.asarray(approach, float)
    a = a / np.linalg.norm(a)
    c = np.asarray(closing, float)
    c = c - a * (a @ c)
    c = c / np.linalg.norm(c)
    return np.stack([a, c, np.cross(a, c)], axis=1)


def _pose_from_below(robot: SimRobot, arm: str) -> _Pose | None:
    X = robot.truth()["cloth_vertices"]
    faces = robot.scene.mesh.faces
    for i in np.argsort(X[:, 2], kind="stable")[:30]:
        low = X[i]
        nb = X[np.linalg.norm(X - low, axis=1) < 0.1]
        nb = nb - nb.mean(axis=0)
        _, vec = np.linalg.eigh(nb.T @ nb)
        n = vec[:, 0].copy()
        n[2] = 0.0
        if np.linalg.norm(n) < 1e-6:
            continue
        pose = _Pose(low + np.array([0.0, 0.0, 0.035]), _frame([0, 0, 1], n), 0.08)
        inside = cloth_in_closing_region(X, faces, pose.position, pose.rotation, pose.opening)
        if not inside.empty and robot.reachable(arm, pose):
            return pose
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--edge", type=float, default=0.06)
    ap.add_argument(
        "--truth",
        choices=("none", "full", "nomarkers"),
        default="full",
        help="after every step also call truth() (nomarkers: truth(markers=False)); "
        "the state lines must not depend on it",
    )
    args = ap.parse_args()
    cfg = SimConfig(
        mesh=build_tshirt_mesh(edge_length=args.edge),
        image_width=320,
        image_height=240,
        scan_rate=3.0,
    )
    robot = SimRobot(cfg)

    def state(step: str, extra: str = "") -> None:
        d = robot.data
        print(
            f"{step:10s} t={robot.time:.6f} qpos={_h(d.qpos)} qvel={_h(d.qvel)} "
            f"mocap={_h(d.mocap_pos, d.mocap_quat)} fault={robot.fault!r} {extra}",
            flush=True,
        )
        if args.truth == "none":
            return
        t = robot.truth() if args.truth == "full" else robot.truth(markers=False)
        held = t["held_vertices"]
        print(
            f"{'':10s} truth vertices={_h(t['cloth_vertices'])} "
            f"held={[held[a] for a in ('left', 'right')]} n_layers={t.get('n_layers')}",
            flush=True,
        )
        if args.truth == "full":
            markers = _h(t["marker_ids"], t["marker_positions"], t["marker_visible"])
            print(f"{'':10s} markers={markers}", flush=True)

    robot.reset(args.seed)
    state("reset")
    arm = robot.pick_up_highest_point()
    state("pickup", f"arm={arm}")
    if arm is None:
        return
    state("scan", _views(robot.scan(arm, 2)))
    robot.rotate_held(arm, 0.5)
    state("rotate")
    free = "right" if arm == "left" else "left"
    robot.step(0.3)
    state("step")
    pose = _pose_from_below(robot, free)
    state("plan", f"pose={None if pose is None else _h(pose.position, pose.rotation)}")
    if pose is None:
        return
    out = robot.grasp(free, pose)
    state(
        "grasp",
        f"success={out.success} opening={out.opening!r} reason={out.reason!r} "
        f"duration={out.duration!r} holding={robot.holding(free)}",
    )
    if out.success:
        state("verify", _views(robot.present_for_verification()))
        state("fold", f"ran={robot.fold()}")
    else:
        robot.release(free)
        state("release")
    state("render", _views([robot.render_view("head"), robot.render_view(f"{free}_forearm")]))


if __name__ == "__main__":
    main()
