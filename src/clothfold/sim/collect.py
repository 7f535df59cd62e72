"""Collect labelled grasp attempts in the simulator, as the paper trained its SVM (Sec. VII-A).

"We let the robot continuously grasp random points on the T-shirt while being suspended from one
gripper. Successes and failures were automatically recorded [...]. If a grasp succeeded, the
T-shirt was suspended from the grasping gripper and the other gripper released the shirt and was
subsequently used for grasping attempts."

Each episode (one seed) drops the shirt, picks it up, and then repeats: scan; choose a random point
of the observed cloud; cut the cloud at the folds around it (Sec. VI-A); sample poses (Sec. VI-B);
execute the first valid pose that the free arm reaches; record the pose's features (Sec. VI-C) and
the *sensed* success label, and, in separate columns, the simulator's ground truth (layers and
vertices held). On success the other gripper releases and the roles swap.

:func:`collect_grasps` runs episodes over processes and appends every attempt to a CSV as soon as
it is done (an interrupted run loses nothing already written; rerunning skips the seeds already in
the file and adds new ones until the file holds ``n`` attempts). The CSV is the canonical training
artifact: :func:`clothfold.grasping.load_training_csv` reads it and
:meth:`clothfold.grasping.GraspScorer.from_csv` fits the scorer from it.
"""

from __future__ import annotations

import csv
import fcntl
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from clothfold._validation import as_rng
from clothfold.errors import InvalidInputError
from clothfold.grasping import FEATURE_NAMES, grasp_features, sample_grasp_poses
from clothfold.interface import other_arm
from clothfold.perception import segment_by_fold_lines
from clothfold.pipeline import ScanPerceiver
from clothfold.procedure import first_reachable_pose
from clothfold.sim.backend import SimRobot
from clothfold.sim.scene import SimConfig

__all__ = ["COLLECTION_VERSION", "CSV_COLUMNS", "grasp_attempts", "collect_grasps"]

COLLECTION_VERSION = 1
"""Version of the collection protocol, stored in every row."""

META_COLUMNS = (
    "seed",
    "attempt",
    "arm",
    "true_success",
    "true_layers",
    "true_vertices",
    "robot_time",
    "wall_time",
    "reason",
    "version",
)
CSV_COLUMNS = (*FEATURE_NAMES, "label", *META_COLUMNS)
"""Columns of the collection CSV: the features, the sensed label, then metadata and truth."""

_TURNS = (np.pi / 2, -np.pi / 2, np.pi)


def grasp_attempts(
    seed: int,
    n_attempts: int,
    *,
    sim_config: SimConfig | None = None,
    n_views: int = 4,
    radius: float = 0.15,
    max_tries: int | None = None,
) -> Iterator[dict[str, Any]]:
    """Yield up to ``n_attempts`` executed grasp attempts of one episode (one row each).

    Parameters
    ----------
    seed : int
        Seeds the shirt's start and every random choice.
    n_attempts : int
        Executed grasps to record.
    sim_config : SimConfig, optional
    n_views : int
        Stops of each scan.
    radius : float
        Segmentation radius around the chosen point [m].
    max_tries : int, optional
        Random points tried in all (including those without a reachable valid pose) before the
        episode gives up; default ``10 * n_attempts``.
    """
    if int(n_attempts) < 1:
        raise InvalidInputError(f"n_attempts: expected an integer >= 1, got {n_attempts}")
    rng = as_rng(int(seed))
    robot = SimRobot(sim_config, seed=int(seed))
    mesh = robot.scene.mesh
    perceive = ScanPerceiver(mesh.marker_ids, dictionary=mesh.marker_dictionary)
    tries = 0
    limit = 10 * int(n_attempts) if max_tries is None else int(max_tries)
    attempt = 0
    arm = robot.pick_up_highest_point()
    obs = None
    while attempt < n_attempts and tries < limit and not robot.fault:
        if arm is None or not robot.holding(arm):
            arm, obs = robot.pick_up_highest_point(), None
            tries += 1
            continue
        if obs is None:
            obs = perceive(robot.scan(arm, n_views), arm)
        tries += 1
        if len(obs.points) < 50:
            obs = None
            continue
        p = obs.points[rng.integers(len(obs.points))]
        keep = segment_by_fold_lines(obs.points, p, obs.fold_lines, radius=radius)
        pts, nrm = obs.points[keep], obs.normals[keep]
        if len(pts) < 10:
            continue
        search = sample_grasp_poses(pts, nrm, p, rng=rng)
        free = other_arm(arm)
        pose, angle = first_reachable_pose(
            robot, free, search.poses[:10], obs.gripper_pose, turn_angles=_TURNS
        )
        if pose is None:
            continue
        X = grasp_features(pts, nrm, [pose.source])[0]
        if angle:
            robot.rotate_held(arm, angle)
        t0, w0 = robot.time, time.perf_counter()
        out = robot.grasp(free, pose)
        truth = out.truth or {}
        held = truth.get("held_vertices") or []
        yield {
            **dict(zip(FEATURE_NAMES, (float(v) for v in X), strict=True)),
            "label": int(bool(out.success)),
            "seed": int(seed),
            "attempt": attempt,
            "arm": free,
            "true_success": int(len(held) > 0),
            "true_layers": int(truth.get("n_layers", 0) or 0),
            "true_vertices": len(held),
            "robot_time": robot.time - t0,
            "wall_time": time.perf_counter() - w0,
            "reason": out.reason.replace(",", ";"),
            "version": COLLECTION_VERSION,
        }
        attempt += 1
        obs = None  # the attempt moved the cloth: rescan
        if out.success:
            robot.release(arm)
            arm = free
        elif robot.holding(free):
            robot.release(free)


def _append(path: Path, row: dict[str, Any]) -> None:
    with open(path, "a", newline="") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            csv.writer(fh).writerow([_cell(row[c]) for c in CSV_COLUMNS])
            fh.flush()
            os.fsync(fh.fileno())
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _cell(v: Any) -> str:
    return repr(float(v)) if isinstance(v, float | np.floating) else str(v)


def _episode(seed: int, path: str, n_attempts: int, sim_config: SimConfig | None, n_views: int):
    n = 0
    for row in grasp_attempts(seed, n_attempts, sim_config=sim_config, n_views=n_views):
        _append(Path(path), row)
        n += 1
    return seed, n


def _existing(path: Path) -> tuple[int, set[int]]:
    if not path.exists() or path.stat().st_size == 0:
        return 0, set()
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    if tuple(header) != CSV_COLUMNS:
        raise InvalidInputError(f"out: {path} has other columns than a collection CSV: {header}")
    i = header.index("seed")
    return len(rows) - 1, {int(r[i]) for r in rows[1:] if r}


def collect_grasps(
    n: int,
    out: str | os.PathLike[str],
    *,
    seed: int = 0,
    jobs: int = 1,
    attempts_per_episode: int = 10,
    sim_config: SimConfig | None = None,
    n_views: int = 4,
    progress: bool = True,
) -> dict[str, Any]:
    """Collect until ``out`` holds at least ``n`` attempts (appending, resumable, parallel).

    Episodes use seeds ``seed, seed + 1, ...``, skipping those already in ``out``. Returns a
    summary: rows in the file, rows added, success share, seconds per attempt (wall).
    """
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    from tqdm.auto import tqdm

    if int(n) < 1 or int(jobs) < 1 or int(attempts_per_episode) < 1:
        raise InvalidInputError(
            f"n, jobs, attempts_per_episode: expected integers >= 1, got {n}, {jobs}, "
            f"{attempts_per_episode}"
        )
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    have, done = _existing(path)
    if have == 0:
        with open(path, "w", newline="") as fh:
            csv.writer(fh).writerow(CSV_COLUMNS)
    start = time.perf_counter()
    next_seed = int(seed)
    bar = tqdm(total=int(n), initial=min(have, int(n)), desc="grasps", disable=not progress)
    rows = have
    empty = 0  # consecutive episodes that recorded nothing (a broken setup must not loop forever)
    with ProcessPoolExecutor(max_workers=int(jobs)) as pool:
        running: dict[Any, int] = {}
        while rows < n or running:
            while (
                rows + attempts_per_episode * len(running) < n
                and len(running) < jobs
                and empty < 5 * jobs
            ):
                while next_seed in done:
                    next_seed += 1
                fut = pool.submit(
                    _episode, next_seed, str(path), attempts_per_episode, sim_config, n_views
                )
                running[fut] = next_seed
                next_seed += 1
            if not running:
                break
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in finished:
                running.pop(fut)
                _, k = fut.result()
                rows += k
                empty = 0 if k else empty + 1
                bar.update(k)
    bar.close()
    total, _ = _existing(path)
    from clothfold.grasping import load_training_csv

    data = load_training_csv(path)
    return {
        "out": str(path),
        "rows": total,
        "added": total - have,
        "success_share": float(np.mean(data.y)),
        "wall_s_per_attempt": (time.perf_counter() - start) / max(total - have, 1),
        "version": COLLECTION_VERSION,
    }
