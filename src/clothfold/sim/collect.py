"""Collect labelled grasp attempts in the simulator, as the paper trained its SVM (Sec. VII-A).

"We let the robot continuously grasp random points on the T-shirt while being suspended from one
gripper. Successes and failures were automatically recorded [...]. If a grasp succeeded, the
T-shirt was suspended from the grasping gripper and the other gripper released the shirt and was
subsequently used for grasping attempts." (Sec. VII-A; Sec. VI-C: "the robot randomly picks points
on the cloth surface and physically executed the first valid grasp found".)

Each episode (one seed) drops the shirt, picks it up at its highest point, and then repeats:

1. turn the hanging shirt by a random one of the ``n_views`` stops of a scan
   (``k · 360° / n_views``) and look at it (a one-stop :meth:`~clothfold.sim.SimRobot.scan`);
   perceive that view with the folding procedure's perception
   (:func:`~clothfold.perception.default_perceiver`: head-camera cloud with normals, fold lines
   from the shadowed view, Sec. IV and VI-A);
2. choose a point of the observed cloud uniformly at random (the cloud is a voxel grid, so this is
   uniform over the observed surface);
3. cut the cloud at the fold lines around it (Sec. VI-A) and sample valid poses (Sec. VI-B);
4. execute the first valid pose that the free arm reaches;
5. record the pose's features (Sec. VI-C) and the *sensed* success label, and, in separate
   columns, the simulator's ground truth (layers and vertices held), never read by the learning;
6. on success the holding gripper releases and the roles swap; on failure the same gripper keeps
   holding and the other one tries again.

Choices and deviations (clothfold's, not the paper's):

* "The first valid grasp found": :func:`~clothfold.grasping.sample_grasp_poses` returns its valid
  poses sorted by a heuristic, so taking its first one would train only on the sampler's
  favourites. The poses are tried here in a random order instead (a uniform draw from the valid
  set, which is what the first valid sample of a random search is), at most ``max_candidates`` of
  them (reachability is checked by IK for each).
* Protocol version 3 plans on what the camera sees *now*, as the folding procedure does
  (``ProcedureConfig.reobserve``): the hanging shirt swings and twists between the stops of a
  scan, so poses planned on the cloud registered from a whole scan (versions 1-2) described
  cloth that had moved (``docs/grasp-scorer.md`` has the numbers). So each attempt looks once,
  after a random turn, and plans on that view only; poses are not turned for reach (a turn would
  make the view stale): when the free arm reaches no pose of ``max_points`` points of one view,
  the shirt turns and is looked at again.
* Selection (an extension for the paper's observation in Sec. VII-A that executed grasps succeed
  more often than the classifier's precision predicts, because the best-scored pose is executed):
  with ``selection="best"`` and a fitted :class:`~clothfold.grasping.GraspScorer`, the valid poses
  are tried best-scored first instead of in random order. With a scorer, every row also records
  the executed pose's decision value (``decision``; NaN without one), so the two selections can be
  compared on held-out seeds against the scorer's cross-validated precision
  (:func:`selection_check`).
* A simulator fault ends the episode; the attempt it happened in is not recorded (its label would
  describe the fault, not the grasp). Nor is a grasp whose motion failed before the gripper closed
  (its truth, ``SimRobot.truth()["grasp"]``, has no ``n_layers``): the shirt is rescanned and
  another point chosen.

:func:`collect_grasps` runs episodes in-process (``jobs=1``) or over processes and appends every
attempt to a CSV as soon as it is done (each row is written, flushed and synced under a file lock):
an interrupted run loses nothing already written, and a rerun resumes, skipping the seeds already
in the file and adding new ones until the file holds ``n`` attempts. The CSV is the canonical
training artefact: :func:`clothfold.grasping.load_training_csv` reads it (extra columns are kept
apart from the features) and :meth:`clothfold.grasping.GraspScorer.from_csv` fits the scorer.
"""

from __future__ import annotations

import csv
import functools
import os
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from clothfold._lock import locked
from clothfold._validation import check_choice, check_int, check_positive
from clothfold.errors import InvalidInputError
from clothfold.grasping import (
    FEATURE_NAMES,
    GraspScorer,
    grasp_features,
    pad_cover,
    sample_grasp_poses,
)
from clothfold.interface import View, other_arm
from clothfold.perception import default_perceiver, segment_by_fold_lines
from clothfold.procedure import first_reachable_pose
from clothfold.sim.backend import SimRobot
from clothfold.sim.scene import SimConfig

__all__ = [
    "COLLECTION_VERSION",
    "CSV_COLUMNS",
    "TRUTH_COLUMNS",
    "grasp_attempts",
    "collect_grasps",
    "load_attempt_cloud",
    "selection_check",
]

COLLECTION_VERSION = 4
"""Version of the collection protocol, stored in every row. 1: the sampler adjusted roll, centre
and opening only; 2: it also backs off along the approach axis (the paper's "moving the simulated
gripper pose along its roll axis", :func:`~clothfold.grasping.sample_grasp_poses`
``max_backoff``); 1 and 2 planned on the cloud of a 4-stop scan. 3: each attempt plans on one
current view (module docstring). 4: as 3, with the truth of the pad model (columns
``true_pad_cover``, ``true_cause``, ``grasp_model``; ``SimConfig.grasp_model``), the extra feature
``pad_cover`` and the sampler's collision margin. The features and the label mean the same in all
four."""

TRUTH_COLUMNS = ("true_success", "true_layers", "true_vertices", "true_pad_cover", "true_cause")
"""Simulator ground truth of each attempt (evaluation only; the scorer learns ``label``)."""

META_COLUMNS = (
    "seed",
    "attempt",
    "arm",
    *TRUTH_COLUMNS,
    "n_points",
    "n_lines",
    "n_valid",
    "turn",
    "selection",
    "decision",
    "pad_cover",
    "mesh_vertices",
    "image_width",
    "grasp_model",
    "robot_time",
    "wall_time",
    "reason",
    "version",
)
CSV_COLUMNS: tuple[str, ...] = (*FEATURE_NAMES, "label", *META_COLUMNS)
"""Columns of the collection CSV, in order.

The features (:data:`~clothfold.grasping.FEATURE_NAMES`), ``label`` (1 = sensed success), then:
``seed`` and ``attempt`` (episode and index in it), ``arm`` (the grasping arm), the truth columns
(:data:`TRUTH_COLUMNS`: held at all, layers between the pads, vertices attached, the share of the
pad area with cloth between the pads, and the cause: ``held``, ``empty`` — no cloth between the
fingers when they closed —, ``grazed`` — too little under the pads,
:func:`clothfold.sim.hands.grasp_truth`), ``n_points``
(size of the viewed cloud), ``n_lines`` (3D fold lines it found), ``n_valid`` (valid poses the
sampler found), ``turn`` (the random turn of the held shirt before the view [rad]), ``selection``
(``random`` or ``best``) and ``decision`` (the scorer's decision value of the executed pose, NaN
without a scorer), ``pad_cover`` (the executed pose's :func:`clothfold.grasping.pad_cover` on the
cloud it was planned on, an extra feature), ``mesh_vertices``, ``image_width`` and ``grasp_model``
(the scene variant and :attr:`SimConfig.grasp_model`), ``robot_time`` /
``wall_time`` (simulated / wall seconds since the previous row of the episode, looks included; the
first row of an episode includes the reset and the pick-up), ``reason`` (why a grasp failed) and
``version`` (:data:`COLLECTION_VERSION`).
"""

MAX_POINTS_PER_VIEW = 5
"""Grasp points tried on one view before the shirt is turned and looked at again."""


def _look(
    robot: SimRobot, arm: str, n_views: int, rng: np.random.Generator
) -> tuple[list[View], float]:
    """Turn the shirt held by ``arm`` to a random scan stop and look at it (Sec. IV-B).

    The turn is ``k · 2π / n_views`` with ``k`` uniform in ``0 .. n_views - 1`` (no turn for
    ``k = 0``), at the scan rate; then a one-stop :meth:`SimRobot.scan` (which also brings the
    gripper to the scan position and aims the head) gives the views. Returns ``(views, turn)``;
    no views on a fault or if ``arm`` holds nothing.
    """
    k = int(rng.integers(n_views))
    angle = 2 * np.pi * k / n_views
    if k:
        robot.rotate_held(arm, angle)  # type: ignore[arg-type]
        if robot.fault or not robot.holding(arm):  # type: ignore[arg-type]
            return [], angle
    return list(robot.scan(arm, 1)), angle  # type: ignore[arg-type]


def grasp_attempts(
    seed: int,
    n_attempts: int,
    *,
    sim_config: SimConfig | None = None,
    n_views: int = 4,
    radius: float = 0.15,
    max_candidates: int = 10,
    max_tries: int | None = None,
    max_pickups: int = 3,
    scorer: GraspScorer | None = None,
    selection: str = "random",
    save_clouds: str | os.PathLike[str] | None = None,
) -> Iterator[dict[str, Any]]:
    """Yield up to ``n_attempts`` executed grasp attempts of one episode, one row each (Sec. VII-A).

    Parameters
    ----------
    seed : int
        Seeds the shirt's start (:meth:`SimRobot.reset`) and every random choice (grasp points,
        sampler, pose order): the same seed and config give the same rows (wall times aside).
    n_attempts : int
        Executed grasps to record (>= 1).
    sim_config : SimConfig, optional
        Scene variant; default ``SimConfig()`` (the packaged mesh, 640 × 480 images).
    n_views : int
        Before each view the shirt turns by a random one of ``n_views`` scan stops (>= 1).
    radius : float
        Segmentation radius around the chosen point [m] (Sec. VI-A).
    max_candidates : int
        Valid poses (in random order) checked for reachability per grasp point.
    max_tries : int, optional
        Grasp points tried in all, including those without a reachable valid pose, before the
        episode gives up; default ``10 * n_attempts``.
    max_pickups : int
        Pick-ups from the table allowed (the first one included) when the shirt is dropped.
    scorer : GraspScorer, optional
        A fitted scorer: records the executed pose's decision value; needed for ``"best"``.
    selection : {"random", "best"}
        Order in which valid poses are tried: random (the training protocol, Sec. VI-C) or
        best-scored first (the folding procedure's choice, Sec. VI-C / VII-A).
    save_clouds : str or path-like, optional
        Also write what each recorded attempt was planned on to
        ``save_clouds/seed_<seed>_<attempt>.npz``: the segmented cloud (``points``, ``normals``)
        and the executed pose (``position``, ``rotation``, ``opening``) in the holding
        gripper's frame, with ``label`` — enough to compute any other feature later
        (:func:`load_attempt_cloud`).

    Yields
    ------
    dict
        One row: every column of :data:`CSV_COLUMNS`. Features are finite floats, ``label``
        and the truth columns ints.

    Raises
    ------
    InvalidInputError
        For a non-integer or negative ``seed``, ``n_attempts < 1``, ``n_views < 1``, a
        non-positive ``radius``, ``max_candidates``, ``max_tries``, ``max_pickups`` < 1, an
        unknown ``selection``, or ``"best"`` without a fitted scorer.
    """
    seed = check_int(seed, "seed", 0)
    n_attempts = check_int(n_attempts, "n_attempts", 1)
    n_views = check_int(n_views, "n_views", 1)
    radius = check_positive(radius, "radius")
    max_candidates = check_int(max_candidates, "max_candidates", 1)
    limit = 10 * n_attempts if max_tries is None else check_int(max_tries, "max_tries", 1)
    max_pickups = check_int(max_pickups, "max_pickups", 1)
    if sim_config is not None and not isinstance(sim_config, SimConfig):
        raise InvalidInputError(
            f"sim_config: expected a SimConfig or None, got {type(sim_config).__name__}"
        )
    selection = check_choice(selection, "selection", ("random", "best"))
    _check_scorer(scorer, selection)
    clouds = None if save_clouds is None else Path(save_clouds)
    return _attempts(
        seed,
        n_attempts,
        sim_config,
        n_views,
        radius,
        max_candidates,
        limit,
        max_pickups,
        scorer,
        selection,
        clouds,
    )


def _check_scorer(scorer: Any, selection: str) -> None:
    if scorer is None:
        if selection == "best":
            raise InvalidInputError("scorer: expected a fitted GraspScorer for 'best', got None")
        return
    if not isinstance(scorer, GraspScorer) or scorer.pipeline_ is None:
        raise InvalidInputError(
            f"scorer: expected a fitted GraspScorer or None, got {type(scorer).__name__}"
            + (" (not fitted)" if isinstance(scorer, GraspScorer) else "")
        )


def _attempts(
    seed: int,
    n_attempts: int,
    sim_config: SimConfig | None,
    n_views: int,
    radius: float,
    max_candidates: int,
    limit: int,
    max_pickups: int,
    scorer: GraspScorer | None,
    selection: str,
    clouds: Path | None = None,
) -> Iterator[dict[str, Any]]:
    w_mark = time.perf_counter()
    rng = np.random.default_rng(seed)
    robot = SimRobot(sim_config, seed=seed)
    t_mark = 0.0  # robot time restarts at the reset
    mesh = robot.scene.mesh
    scene = {
        "mesh_vertices": int(mesh.n_vertices),
        "image_width": int(robot.config.image_width),
        "grasp_model": str(robot.config.grasp_model),
    }
    perceive = default_perceiver(mesh)  # the folding procedure's perception
    tries = attempt = 0
    arm = robot.pick_up_highest_point()
    pickups = 1
    obs, turn, points_tried = None, 0.0, 0
    while attempt < n_attempts and tries < limit and not robot.fault:
        if arm is None or not robot.holding(arm):
            if pickups >= max_pickups:
                return
            arm, obs = robot.pick_up_highest_point(), None
            pickups += 1
            continue
        if obs is None or points_tried >= MAX_POINTS_PER_VIEW:
            views, turn = _look(robot, arm, n_views, rng)
            obs, points_tried = perceive(views, arm), 0
            if len(obs.points) < 50:
                obs = None
                tries += 1
                continue
        tries += 1
        points_tried += 1
        p = obs.points[rng.integers(len(obs.points))]
        keep = segment_by_fold_lines(obs.points, p, obs.fold_lines, radius=radius)
        pts, nrm = obs.points[keep], obs.normals[keep]
        if len(pts) < 10:
            continue
        search = sample_grasp_poses(pts, nrm, p, rng=rng)
        if not search.poses:
            continue
        if scorer is not None and selection == "best":
            candidates = scorer.score_poses(pts, nrm, search.poses)[:max_candidates]
        else:
            order = rng.permutation(len(search.poses))[:max_candidates]
            candidates = [search.poses[i] for i in order]
        free = other_arm(arm)
        pose, _ = first_reachable_pose(robot, free, candidates, robot.gripper_pose(arm))
        if pose is None:
            continue  # nothing moved: the same view serves the next point
        source = [cast(Any, pose).source]  # the pose in the holder frame
        x = grasp_features(pts, nrm, source)[0]
        cover = float(pad_cover(pts, source)[0])
        decision = float(scorer.decision_function(x[None])[0]) if scorer else float("nan")
        out = robot.grasp(free, pose)
        if robot.fault:
            return
        truth = robot.truth(markers=False)["grasp"].get(free, {})
        if "n_layers" not in truth:
            obs = None  # never closed (a motion out of reach): no attempt; the arm may have moved
            continue
        if out.success:
            robot.release(arm)
            arm = free
        n_cloud, n_lines = len(obs.points), len(obs.fold_lines)
        obs = None  # the attempt moved the cloth: rescan
        held = truth.get("held_vertices") or []
        if clouds is not None:
            _save_cloud(clouds / f"seed_{seed}_{attempt}.npz", pts, nrm, source[0], out.success)
        w_now, t_now = time.perf_counter(), robot.time
        yield {
            **dict(zip(FEATURE_NAMES, (float(v) for v in x), strict=True)),
            "label": int(bool(out.success)),
            "seed": seed,
            "attempt": attempt,
            "arm": free,
            "true_success": int(len(held) > 0),
            "true_layers": int(truth.get("n_layers", 0) or 0),
            "true_vertices": len(held),
            "true_pad_cover": float(truth.get("pad_cover", 0.0)),
            "true_cause": str(truth.get("cause", "")),
            "n_points": n_cloud,
            "n_lines": n_lines,
            "n_valid": len(search.poses),
            "turn": float(turn),
            "selection": selection,
            "decision": decision,
            "pad_cover": cover,
            **scene,
            "robot_time": t_now - t_mark,
            "wall_time": w_now - w_mark,
            "reason": out.reason.replace(",", ";").replace("\n", " "),
            "version": COLLECTION_VERSION,
        }
        w_mark, t_mark = time.perf_counter(), robot.time
        attempt += 1


def _save_cloud(path: Path, pts: Any, nrm: Any, pose: Any, label: bool) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(
        tmp,
        points=np.asarray(pts, dtype=np.float64),
        normals=np.asarray(nrm, dtype=np.float64),
        position=np.asarray(pose.position, dtype=np.float64),
        rotation=np.asarray(pose.rotation, dtype=np.float64),
        opening=np.float64(pose.opening),
        label=np.int64(bool(label)),
    )
    os.replace(tmp, path)


def load_attempt_cloud(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read one attempt written with ``save_clouds``.

    Returns ``points``, ``normals``, ``pose`` (a :class:`clothfold.grasping.GraspPose` in the
    cloud's frame: the holding gripper's) and ``label``.

    Raises
    ------
    InvalidInputError
        If the file is not such an attempt.
    """
    from clothfold.grasping import GraspPose

    try:
        with np.load(os.fspath(path)) as z:
            pose = GraspPose(
                position=z["position"], rotation=z["rotation"], opening=float(z["opening"])
            )
            return {
                "points": z["points"].astype(np.float64),
                "normals": z["normals"].astype(np.float64),
                "pose": pose,
                "label": int(z["label"]),
            }
    except (OSError, KeyError, ValueError) as exc:
        raise InvalidInputError(f"path: {path} is not a saved grasp attempt ({exc})") from None


# ---------------------------------------------------------------------- the CSV


def _cell(v: Any) -> str:
    return repr(float(v)) if isinstance(v, float | np.floating) else str(v)


def _append(path: Path, row: dict[str, Any]) -> None:
    """Append one row under an exclusive lock, flushed and synced (crash-safe)."""
    with open(path, "a", newline="") as fh, locked(fh):
        csv.writer(fh).writerow([_cell(row[c]) for c in CSV_COLUMNS])
        fh.flush()
        os.fsync(fh.fileno())


def _prepare(path: Path) -> tuple[int, set[int]]:
    """Check (or create) the collection CSV at ``path``; return its row count and seeds.

    A missing or empty file gets the header. A file whose header is not :data:`CSV_COLUMNS`, or
    with a malformed row, is refused with :class:`InvalidInputError` and left unchanged. Only
    then is the end repaired: a complete last row without a final newline gets one; a last row
    cut short by an interrupted write (too few fields, no final newline) is moved to
    ``<path>.cut`` (appended there, never lost) and removed from the CSV.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+", newline="", encoding="utf-8") as fh, locked(fh):
        fh.seek(0)
        text = fh.read()
        if not text:
            csv.writer(fh).writerow(CSV_COLUMNS)
            fh.flush()
            return 0, set()
        complete = text.endswith("\n")
        rows = list(csv.reader(text.splitlines()))
        header = tuple(rows[0]) if rows else ()
        if header != CSV_COLUMNS:
            raise InvalidInputError(
                f"out: {path} is not a collection CSV of version {COLLECTION_VERSION}: "
                f"expected the columns {list(CSV_COLUMNS)}, got {list(header)}"
            )
        body = rows[1:]
        partial = not complete and len(body) > 0 and len(body[-1]) < len(CSV_COLUMNS)
        checked = body[:-1] if partial else body
        for i, r in enumerate(checked):
            if r and len(r) != len(CSV_COLUMNS):
                raise InvalidInputError(
                    f"out: {path} row {i + 2} has {len(r)} fields, expected {len(CSV_COLUMNS)}"
                )
        if partial:
            cut = text.rfind("\n") + 1
            with open(path.with_name(path.name + ".cut"), "a", encoding="utf-8") as keep:
                keep.write(text[cut:] + "\n")
            fh.truncate(cut)
        elif not complete:
            fh.write("\n")
        fh.flush()
        os.fsync(fh.fileno())
    body = [r for r in checked if r]
    i_seed = CSV_COLUMNS.index("seed")
    return len(body), {int(r[i_seed]) for r in body}


def _episode(
    seed: int, path: str, n_attempts: int, options: dict[str, Any], parent: int | None = None
) -> tuple[int, int]:
    """Run one episode, appending each row as soon as it exists; ``(seed, rows written)``.

    In a worker process (``parent``: the collecting process's pid) it stops before appending
    once the parent is gone (killed): a rerun of the collection redoes this episode, and rows of
    an orphaned worker would be doubled.
    """
    n = 0
    for row in grasp_attempts(seed, n_attempts, **options):
        if parent is not None and os.getppid() != parent:
            break
        _append(Path(path), row)
        n += 1
    return seed, n


def _count_rows(path: Path) -> int:
    with open(path, "rb") as fh:
        return max(sum(1 for line in fh if line.strip()) - 1, 0)


def collect_grasps(
    n: int,
    out: str | os.PathLike[str],
    *,
    seed: int = 0,
    jobs: int = 1,
    attempts_per_episode: int = 10,
    sim_config: SimConfig | None = None,
    n_views: int = 4,
    scorer: GraspScorer | None = None,
    selection: str = "random",
    progress: bool = True,
    executor: str = "local",
    address: str | None = None,
    save_clouds: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """Collect grasp attempts until ``out`` holds at least ``n`` of them (Sec. VII-A).

    Appending and resumable: rows already in ``out`` stay as they are, every new attempt is
    appended as soon as it is done. Episodes use seeds ``seed, seed + 1, ...``; a rerun continues
    after the highest seed at or above ``seed`` already in the file (seeds below it that left no
    row — a failed pick-up, or an episode interrupted before its first row — are not retried).

    Parameters
    ----------
    n : int
        Attempts the file should hold (>= 1); nothing runs if it already holds them.
    out : str or path-like
        The collection CSV (created with the header of :data:`CSV_COLUMNS` if missing).
    seed : int
        First episode seed (>= 0).
    jobs : int
        Processes; 1 runs in this process. With Ray: episodes in flight at once.
    attempts_per_episode : int
        Attempts per episode (one shirt, one pick-up), as the paper's sequential grasping.
    sim_config : SimConfig, optional
        Scene variant (must be picklable for ``jobs > 1``).
    n_views : int
        Random turns before each view: one of ``n_views`` scan stops.
    scorer, selection
        As in :func:`grasp_attempts` (e.g. ``"best"`` on held-out seeds into another file).
    progress : bool
        Show a progress bar on standard error.
    executor, address
        ``"local"`` (this process or a process pool) or ``"ray"``: episodes as Ray tasks (the
        ``ray`` extra) on a private local instance, or on the cluster at ``address`` (or
        ``RAY_ADDRESS``). With Ray the rows are appended here, by this process, as each attempt
        arrives (the workers need no access to ``out``); resume is the same.
    save_clouds : str or path-like, optional
        Keep each attempt's cloud and pose (:func:`grasp_attempts`); written by the worker that
        ran it (with Ray on a cluster: a directory every node can write).

    Returns
    -------
    dict
        ``out``, ``rows`` (in the file), ``added``, ``episodes`` (run now), ``success_share``
        (of all rows), ``success_share_added``, ``wall_s`` (this call),
        ``wall_s_per_attempt`` (this call's wall time / rows added), ``median_attempt_wall_s``
        and ``median_attempt_robot_s`` (medians of the added rows' ``wall_time`` /
        ``robot_time``), ``version``.

    Raises
    ------
    InvalidInputError
        For arguments out of range, or an ``out`` file that is not a collection CSV.
    """
    n = check_int(n, "n", 1)
    seed = check_int(seed, "seed", 0)
    jobs = check_int(jobs, "jobs", 1)
    per = check_int(attempts_per_episode, "attempts_per_episode", 1)
    n_views = check_int(n_views, "n_views", 1)
    if sim_config is not None and not isinstance(sim_config, SimConfig):
        raise InvalidInputError(
            f"sim_config: expected a SimConfig or None, got {type(sim_config).__name__}"
        )
    selection = check_choice(selection, "selection", ("random", "best"))
    _check_scorer(scorer, selection)
    from clothfold._ray import check_executor

    executor, address = check_executor(executor, address)
    options: dict[str, Any] = {
        "sim_config": sim_config,
        "n_views": n_views,
        "scorer": scorer,
        "selection": selection,
        "save_clouds": None if save_clouds is None else os.fspath(save_clouds),
    }
    from tqdm.auto import tqdm

    path = Path(out)
    have, seeds = _prepare(path)
    start = time.perf_counter()
    mine = [s for s in seeds if s >= seed]
    next_seed = max(mine) + 1 if mine else seed
    bar = tqdm(total=n, initial=min(have, n), desc="grasps", disable=not progress, file=sys.stderr)
    rows, episodes, empty = have, 0, 0
    if rows >= n:
        pass  # complete: nothing to start
    elif executor == "ray":
        rows, episodes = _collect_ray(path, n, rows, next_seed, jobs, per, options, bar, address)
    elif jobs == 1:
        while rows < n and empty < 5:
            k = 0
            for row in grasp_attempts(next_seed, min(per, n - rows), **options):
                _append(path, row)
                k += 1
                bar.update(1)
            rows, episodes, next_seed = rows + k, episodes + 1, next_seed + 1
            empty = 0 if k else empty + 1
    else:
        rows, episodes = _collect_parallel(path, n, rows, next_seed, jobs, per, options, bar)
    bar.close()
    return _summary(path, have, episodes, time.perf_counter() - start)


def _collect_parallel(
    path: Path,
    n: int,
    rows: int,
    next_seed: int,
    jobs: int,
    per: int,
    options: dict[str, Any],
    bar: Any,
) -> tuple[int, int]:
    from concurrent.futures import FIRST_COMPLETED, wait

    from clothfold._pool import process_pool

    episodes, empty = 0, 0
    with process_pool(jobs) as pool:
        running: dict[Any, int] = {}  # future -> attempts asked of it
        while True:
            while len(running) < jobs and empty < 5 * jobs:
                ask = min(per, n - rows - sum(running.values()))
                if ask < 1:
                    break
                fut = pool.submit(_episode, next_seed, str(path), ask, options, os.getpid())
                running[fut] = ask
                next_seed += 1
            if not running:
                break
            finished, _ = wait(running, timeout=2.0, return_when=FIRST_COMPLETED)
            for fut in finished:
                running.pop(fut)
                _, k = fut.result()
                rows += k
                episodes += 1
                empty = 0 if k else empty + 1
            bar.update(max(_count_rows(path) - bar.n, 0))
    return rows, episodes


def _collect_ray(
    path: Path,
    n: int,
    rows: int,
    next_seed: int,
    jobs: int,
    per: int,
    options: dict[str, Any],
    bar: Any,
    address: str | None,
) -> tuple[int, int]:
    """:func:`_collect_parallel` on Ray: episodes as generator tasks, rows appended here."""
    from clothfold._ray import ray_stream

    asked: dict[int, int] = {}  # task -> attempts asked of it and not yet delivered
    state = {"rows": rows, "episodes": 0, "empty": 0}

    def next_args(k: int) -> tuple[Any, ...] | None:
        ask = min(per, n - state["rows"] - sum(asked.values()))
        if ask < 1 or state["empty"] >= 5 * jobs:
            return None
        asked[k] = ask
        return (next_seed + k, ask)

    def item(k: int, row: dict[str, Any]) -> None:
        _append(path, row)
        asked[k] -= 1
        state["rows"] += 1
        bar.update(1)

    def finished(k: int, got: int) -> None:
        asked.pop(k)
        state["episodes"] += 1
        state["empty"] = 0 if got else state["empty"] + 1

    ray_stream(
        functools.partial(grasp_attempts, **options),
        next_args,
        jobs=jobs,
        address=address,
        item=item,
        finished=finished,
    )
    return state["rows"], state["episodes"]


def _summary(path: Path, have: int, episodes: int, wall: float) -> dict[str, Any]:
    from clothfold.grasping import load_training_csv

    total = _count_rows(path)
    summary: dict[str, Any] = {
        "out": str(path),
        "rows": total,
        "added": total - have,
        "episodes": episodes,
        "success_share": float("nan"),
        "success_share_added": float("nan"),
        "wall_s": wall,
        "wall_s_per_attempt": wall / max(total - have, 1),
        "median_attempt_wall_s": float("nan"),
        "median_attempt_robot_s": float("nan"),
        "version": COLLECTION_VERSION,
    }
    if total:
        data = load_training_csv(path)
        new = slice(have, None)
        summary.update(
            success_share=float(np.mean(data.y)),
            success_share_added=float(np.mean(data.y[new])) if total > have else float("nan"),
            median_attempt_wall_s=float(np.median(data.extra["wall_time"][new]))
            if total > have
            else float("nan"),
            median_attempt_robot_s=float(np.median(data.extra["robot_time"][new]))
            if total > have
            else float("nan"),
        )
    return summary


# ---------------------------------------------------------------------- Sec. VII-A check


def _share(mask: NDArray[np.bool_], y: NDArray[np.int64]) -> float:
    return float(np.mean(y[mask])) if np.any(mask) else float("nan")


def selection_check(
    train_csv: str | os.PathLike[str],
    heldout_csv: str | os.PathLike[str],
    *,
    rng: np.random.Generator | int | None = 0,
    versions: Sequence[int] | None = None,
) -> dict[str, Any]:
    """Executed best-scored grasps vs the classifier's precision (paper Sec. VII-A, footnote 1).

    The paper notes that in the folding runs "the actual success rate of grasps in terms of
    precision was higher than predicted", since only the highest-scored pose of each grasp point
    is executed. This fits the scorer on ``train_csv`` (its cross-validated precision at the
    operating point is the prediction) and reads held-out attempts from ``heldout_csv``
    (collected with the same scorer, other seeds, ``selection`` ``"best"`` and/or ``"random"``):

    Parameters
    ----------
    train_csv, heldout_csv : str or path-like
        Collection CSVs (:data:`CSV_COLUMNS`); the held-out one must have ``decision`` values.
    rng : numpy.random.Generator or int or None
        Folds of the cross-validation that chooses the operating point.
    versions : sequence of int, optional
        Fit on the training rows of these collection protocol versions only (as the scorer the
        held-out attempts were collected with, e.g. ``--scorer-versions 3``).

    Returns
    -------
    dict
        ``cv_precision``, ``cv_recall``, ``threshold`` (from the training data); for each
        selection present (``best``, ``random``): ``n``, ``success`` (share of all its executed
        attempts), ``n_predicted`` and ``success_predicted`` (those with decision >= threshold,
        i.e. the grasps the procedure would execute; for ``random`` this is the held-out
        precision); ``seeds_overlap`` (held-out seeds also in the training data, should be 0).

    Raises
    ------
    InvalidInputError
        If a file is not a collection CSV, the held-out rows have no decision values, or the
        selection column holds other values.
    """
    from clothfold.grasping import GraspScorer, load_training_csv

    train, held = load_training_csv(train_csv), load_training_csv(heldout_csv)
    for name, data in (("train_csv", train), ("heldout_csv", held)):
        missing = [c for c in META_COLUMNS if c not in data.extra]
        if missing:
            raise InvalidInputError(f"{name}: not a collection CSV, missing columns {missing}")
    d = np.asarray(held.extra["decision"], dtype=np.float64)
    if not np.all(np.isfinite(d)):
        raise InvalidInputError(
            f"heldout_csv: expected finite decision values (collected with a scorer), got "
            f"{int(np.sum(~np.isfinite(d)))} NaN/inf of {d.size}"
        )
    sel = np.asarray(held.extra["selection"]).astype(str)
    bad = sorted(set(sel.tolist()) - {"best", "random"})
    if bad:
        raise InvalidInputError(f"heldout_csv: selection: expected 'best' or 'random', got {bad}")
    if versions is not None:
        train = train.with_versions(versions)
    scorer = GraspScorer().fit(train.X, train.y, rng=rng)
    rep = scorer.report_
    out: dict[str, Any] = {
        "n_train": int(train.y.size),
        "cv_precision": rep.precision if rep else float("nan"),
        "cv_recall": rep.recall if rep else float("nan"),
        "threshold": float(scorer.threshold_),
        "seeds_overlap": len(set(train.extra["seed"].tolist()) & set(held.extra["seed"].tolist())),
    }
    pred = d >= scorer.threshold_
    for s in ("best", "random"):
        m = sel == s
        if not np.any(m):
            continue
        out[s] = {
            "n": int(m.sum()),
            "success": _share(m, held.y),
            "n_predicted": int((m & pred).sum()),
            "success_predicted": _share(m & pred, held.y),
        }
    return out
