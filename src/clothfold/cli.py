"""The ``clothfold`` command.

Sub-commands::

    clothfold fold --episodes N --seed S --jobs J --out DIR  # the experiment (Sec. VII-B)
    clothfold collect-grasps --n N --seed S --jobs J --out F # labelled grasps (Sec. VII-A)
    clothfold train-scorer --csv F --out DIR                 # the SVM protocol (Sec. VII-A)
    clothfold build-mesh --out DIR [--size M] [--edge-length 0.043]
    clothfold stage {verify,fold,scan,regrasp} STATE.npz ... # one stage from saved states
    clothfold doctor [--json]                                # check this installation

``fold`` and ``collect-grasps`` also read their options and every simulator (and procedure)
setting from a TOML file, ``--config FILE`` (:mod:`clothfold.config_file`; flags given explicitly
override it), and ``--print-config`` prints the resolved config instead of running.

Each prints a JSON summary on standard output (``doctor``: one line per check, or ``--json``);
progress goes to standard error. Invalid input (e.g. a CSV with too few grasps of a class for the
folds) prints the error and exits with 2. Every command runs on the core install: what needs the
``viz`` extra (``train-scorer``'s ROC figure, ``fold --video``) is skipped with a one-line message
on standard error when the extra is missing.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from pathlib import Path
from typing import Any

from ._run_options import RUN_OPTIONS
from .errors import InvalidInputError

STAGE_NAMES = ("verify", "fold", "scan", "regrasp")
"""``clothfold stage``'s stages (:data:`clothfold.sim.stages.STAGES`; no MuJoCo import here)."""
LIBRARY_KINDS = ("hanging", "both_held", "near_miss", "two_layers")
"""The state library's kinds (:data:`clothfold.sim.scenarios.LIBRARY_KINDS`)."""

__all__ = ["main"]

_VIZ_HINT = "pip install 'clothfold[viz]'"
"""How to get the optional figure and video writers."""


def _missing_extra(*modules: str) -> str | None:
    """Why one of ``modules`` cannot be imported (``"ModuleNotFoundError: ..."``), or None."""
    import importlib

    for module in modules:
        try:
            importlib.import_module(module)
        except ImportError as exc:
            return f"{type(exc).__name__}: {exc}"
    return None


class _StepPrinter:
    """Prints each step of an episode to standard error as it ends (``clothfold fold --steps``)."""

    def __init__(self, seed: int) -> None:
        self.seed = seed

    def __call__(self, step) -> None:
        keys = (
            "arm",
            "vertex",
            "n_markers",
            "n_poses",
            "located",
            "why",
            "success",
            "reason",
            "held",
            "at_shoulder",
            "ok",
            "ran",
        )
        info = {k: step.info[k] for k in keys if k in step.info and step.info[k] != ""}
        print(
            f"seed {self.seed}: {step.kind:<8} robot {step.robot_time:6.1f} s "
            f"wall {step.wall_time:6.1f} s {json.dumps(info, default=str)}",
            file=sys.stderr,
            flush=True,
        )


def _fold_episode(
    seed: int,
    *,
    video_dir: str | None = None,
    video_seed: int = -1,
    steps: bool = False,
    states_dir: str | None = None,
    views_dir: str | None = None,
    fold_view_dir: str | None = None,
    **kw,
):
    """One episode; the one with ``video_seed`` also writes ``video_dir/episode_<seed>.mp4``.

    ``states_dir`` / ``views_dir``: save the states / views under ``<dir>/seed_<seed>``.
    """
    from .sim.episode import run_episode

    video = None
    if video_dir is not None and seed == video_seed:
        video = Path(video_dir) / f"episode_{seed}.mp4"
    states = None if states_dir is None else Path(states_dir) / f"seed_{seed}"
    views = None if views_dir is None else Path(views_dir) / f"seed_{seed}"
    on_step = _StepPrinter(seed) if steps else None
    fold_view = None if fold_view_dir is None else Path(fold_view_dir) / f"seed_{seed}.png"
    return run_episode(
        seed,
        video=video,
        on_step=on_step,
        save_states=states,
        save_views=views,
        fold_view=fold_view,
        **kw,
    )


def _fold(args: argparse.Namespace) -> int:
    from ._atomic import write_text_atomic
    from .config_file import dump_config, to_toml
    from .errors import EpisodesFailed
    from .experiments import (
        format_report_markdown,
        load_saved_episode,
        run_episodes,
        summarise_episodes,
        write_report,
    )
    from .geodesic import mesh_geodesics
    from .grasping import GraspScorer
    from .sim.scene import resolve_mesh

    resolved = _resolve(args, "fold")  # --config, then the flags given
    if args.print_config:
        print(to_toml(resolved), end="")
        return 0
    sim_config = resolved.sim
    config = resolved.procedure
    if args.no_scorer:
        scorer = None
    else:
        scorer = (
            GraspScorer.from_csv(args.scorer_csv, rng=0, versions=args.scorer_versions)
            if args.scorer_csv
            else "default"
        )
    video = bool(args.video)
    if video:
        why = _missing_extra("imageio.v2", "imageio_ffmpeg")
        if why is not None:
            print(
                f"clothfold fold: --video skipped, writing MP4 needs imageio and imageio-ffmpeg "
                f"({why}; {_VIZ_HINT})",
                file=sys.stderr,
            )
            video = False
    episode = functools.partial(
        _fold_episode,
        sim_config=sim_config,
        config=config,
        scorer=scorer,
        video_dir=args.out if video else None,
        video_seed=args.seed,
        steps=args.steps,
        states_dir=str(Path(args.out) / "states") if args.save_states else None,
        views_dir=args.save_views,
        fold_view_dir=str(Path(args.out) / "fold_views"),
    )
    seeds = list(range(args.seed, args.seed + args.episodes))
    run_config = _run_config(args, sim_config, config)
    saved = Path(args.out) / "episodes"  # one JSON per finished episode: a rerun resumes
    saved.mkdir(parents=True, exist_ok=True)
    done: dict[int, Any] = {}
    for s in seeds:
        f = saved / f"seed_{s}.json"
        if f.is_file():
            record = load_saved_episode(f, s, run_config)  # refuses another configuration's
            if record is None:
                print(
                    f"{f}: not a record of seed {s}; moved to {f.name}.invalid, running it again",
                    file=sys.stderr,
                )
            else:
                done[s] = record
    if done and not args.quiet:
        print(f"resuming: {len(done)} of {len(seeds)} episodes already in {saved}", file=sys.stderr)
    config_path = dump_config(resolved, Path(args.out) / "config.toml")  # after the resume check

    def save(seed: int, record: Any) -> None:
        write_text_atomic(
            saved / f"seed_{seed}.json", json.dumps({**record.to_dict(), "config": run_config})
        )
        done[seed] = record

    todo = [s for s in seeds if s not in done]
    try:
        run_episodes(
            episode,
            todo,
            jobs=args.jobs,
            progress=not args.quiet,
            on_result=save,
            executor=args.executor,
            address=args.address,
        )
    except EpisodesFailed as exc:
        errors = Path(args.out) / "errors"
        errors.mkdir(exist_ok=True)
        for s, text in exc.errors.items():
            write_text_atomic(errors / f"seed_{s}.txt", text)
        print(
            f"clothfold fold: error: {exc}\ntracebacks in {errors}; the finished episodes are "
            f"saved in {saved}: run the same command again to retry the failed ones",
            file=sys.stderr,
        )
        return 1
    records = [done[s] for s in seeds]
    mesh = resolve_mesh(sim_config)
    summary = summarise_episodes(
        records, geodesics=mesh_geodesics(mesh), shoulders=mesh.shoulder_vertices
    )
    report_config = {**run_config, "run": dict(resolved.run)}
    paths = {
        **write_report(summary, records, args.out, config=report_config),
        "config": config_path,
    }
    if not args.quiet:
        print(format_report_markdown(summary), file=sys.stderr)
    print(json.dumps({"report": {k: str(v) for k, v in paths.items()}, "summary": summary}))
    return 0 if records else 1


def _run_config(args: argparse.Namespace, sim_config: Any, config: Any) -> dict[str, Any]:
    """What a ``clothfold fold`` record depends on (stored in it; a resume must match it)."""
    from . import __version__
    from .config_file import RunConfig, config_to_dict
    from .procedure.records import jsonable

    tables = config_to_dict(RunConfig(sim=sim_config, procedure=config))  # every field
    if args.no_scorer:
        scorer: Any = None
    elif args.scorer_csv:
        scorer = {"csv": str(Path(args.scorer_csv).resolve()), "versions": args.scorer_versions}
    else:
        scorer = "default"
    out = {
        "clothfold": __version__,
        "scorer": scorer,
        "procedure": tables["procedure"],
        "sim": tables["sim"],
    }
    return dict(json.loads(json.dumps(jsonable(out), default=str)))


def _collect_grasps(args: argparse.Namespace) -> int:
    import dataclasses

    from .config_file import RunConfig, config_to_dict, to_toml
    from .grasping import GraspScorer
    from .sim import SimConfig
    from .sim.collect import collect_grasps

    resolved = _resolve(args, "collect-grasps")  # --config, then the flags given
    if args.print_config:
        print(to_toml(resolved), end="")
        return 0
    scorer = (
        GraspScorer.from_csv(args.scorer_csv, rng=0, versions=args.scorer_versions)
        if args.scorer_csv
        else None
    )
    sim_config = resolved.sim
    if isinstance(sim_config.mesh, str):  # read the mesh once, not in every episode
        from .garment import read_tshirt_mesh

        once: dict[str, Any] = {"mesh": read_tshirt_mesh(sim_config.mesh)}
        sim_config = dataclasses.replace(sim_config, **once)
    elif sim_config.mesh is None and sim_config.edge_length is not None:  # build it once
        from .garment import build_tshirt_mesh

        once = {"mesh": build_tshirt_mesh(edge_length=sim_config.edge_length), "edge_length": None}
        sim_config = dataclasses.replace(sim_config, **once)
    summary = collect_grasps(
        args.n,
        args.out,
        seed=args.seed,
        jobs=args.jobs,
        attempts_per_episode=args.per_episode,
        sim_config=sim_config,
        n_views=args.views,
        scorer=scorer,
        selection=args.selection,
        progress=not args.quiet,
        executor=args.executor,
        address=args.address,
        save_clouds=args.save_clouds,
    )
    tables = config_to_dict(resolved)
    default = config_to_dict(RunConfig(sim=SimConfig(), procedure=None))["sim"]
    changed = {  # the simulator's fields that differ from the defaults
        k: v
        for part, fields in tables["sim"].items()
        for k, v in fields.items()
        if v != default[part][k]
    }
    print(
        json.dumps(
            {**summary, "sim_config": changed, "scorer_csv": args.scorer_csv, "config": tables}
        )
    )
    return 0 if summary["rows"] >= args.n else 1


def _resolve(args: argparse.Namespace, command: str) -> Any:
    """The command's :class:`~clothfold.config_file.RunConfig`: ``--config``, then the flags.

    Every flag that was given (not None) overrides the file; the options end up on ``args``
    (``args.seed`` etc.), checked.
    """
    import dataclasses

    from .config_file import RunConfig, load_config
    from .procedure import ProcedureConfig

    if args.config is not None:
        file = load_config(args.config, command=command)
    else:
        file = RunConfig(procedure=None if command == "collect-grasps" else ProcedureConfig())
    given = {k: getattr(args, k) for k in RUN_OPTIONS[command] if getattr(args, k) is not None}
    run = {**RUN_OPTIONS[command], **file.run}
    if given.get("no_scorer"):  # a scorer choice on the command line replaces the file's
        run.update(scorer_csv=None, scorer_versions=None)
    if "scorer_csv" in given and "no_scorer" in run:
        run["no_scorer"] = False
    run.update(given)
    if run.get("n", 0) is None:
        raise InvalidInputError("--n: required (on the command line or as n in [run] of --config)")
    for k, v in run.items():
        setattr(args, k, v)
    _check_combinations(args)
    sim_changes: dict[str, Any] = {}
    if args.edge_length is not None:
        sim_changes["edge_length"] = args.edge_length
    if command == "collect-grasps":
        if args.image_size:
            try:
                w, h = (int(v) for v in args.image_size.lower().split("x"))
            except ValueError:
                raise InvalidInputError(
                    f"--image-size: expected WIDTHxHEIGHT (e.g. 320x240), got {args.image_size!r}"
                ) from None
            sim_changes.update(image_width=w, image_height=h)
        if args.scan_rate is not None:
            sim_changes["scan_rate"] = args.scan_rate
    sim = dataclasses.replace(file.sim, **sim_changes)
    if command == "collect-grasps":
        return RunConfig(sim=sim, procedure=None, run=run)
    changes: dict[str, Any] = {}
    if args.max_grasps is not None:
        changes["max_grasps"] = args.max_grasps
    if args.views is not None:
        changes["n_views"] = args.views
    if args.paper_release:
        changes["keep_shoulder"] = False
    if args.paper_walk:
        changes.update(keep_shoulder=False, max_point_failures=0)
    procedure = dataclasses.replace(file.procedure or ProcedureConfig(), **changes)
    return RunConfig(sim=sim, procedure=procedure, run=run)


def _train_scorer(args: argparse.Namespace) -> int:
    from .grasping import PAPER_OPERATING_POINT, evaluate_scorer, load_training_csv, plot_roc

    data = load_training_csv(args.csv)
    if args.versions:
        data = data.with_versions(args.versions)
    report = evaluate_scorer(data.X, data.y, n_splits=args.folds, rng=args.seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    why = _missing_extra("matplotlib.figure")
    if why is None:
        plot_roc(report, path=out / "roc.png")
    else:
        print(
            "clothfold train-scorer: figure skipped, roc.png needs matplotlib "
            f"({why}; {_VIZ_HINT})",
            file=sys.stderr,
        )
    paper_share = PAPER_OPERATING_POINT["n_positive"] / PAPER_OPERATING_POINT["n_samples"]
    summary = {
        **report.summary(),
        "positive_share": report.positive_share,
        "f_all_positive": report.at_positive_share(report.positive_share)["f_all_positive"],
        "at_paper_share": report.at_positive_share(paper_share),
        "versions": args.versions,
        "csv": str(args.csv),
    }
    (out / "scorer_report.json").write_text(json.dumps(summary, indent=1, default=float))
    print(json.dumps(summary, default=float))
    return 0


def _build_mesh(args: argparse.Namespace) -> int:
    from .garment import build_mesh_files

    summary = build_mesh_files(args.out, size=args.size, edge_length=args.edge_length)
    print(json.dumps(summary))
    return 0


def _doctor(args: argparse.Namespace) -> int:
    from .doctor import format_report, run_checks

    results = run_checks(timeout=args.timeout)
    ok = all(r.ok for r in results)
    if args.json:
        import dataclasses

        print(json.dumps({"ok": ok, "checks": [dataclasses.asdict(r) for r in results]}))
    else:
        print(format_report(results), flush=True)
    return 0 if ok else 1


def _stage(args: argparse.Namespace) -> int:
    from .sim import SimConfig
    from .sim.scenarios import library_states
    from .sim.stages import run_stage

    states: list[Any] = []
    for item in args.states:
        path = Path(item)
        states += sorted(path.glob("*.npz")) if path.is_dir() else [path]
    if args.library is not None:
        states += library_states(None if args.library == "all" else args.library)
    if not states:
        raise InvalidInputError("states: expected saved states (files, a directory or --library)")
    sim_config = SimConfig(edge_length=args.edge_length)  # None: the packaged mesh
    rows = run_stage(args.stage, states, sim_config=sim_config)
    for row in rows:
        print(json.dumps(row, default=str))
    truly = [r for r in rows if r["truly_at_shoulders"]]
    summary: dict[str, Any] = {"stage": args.stage, "states": len(rows), "truly": len(truly)}
    if args.stage == "verify":
        summary["passed_when_truly"] = sum(bool(r["ok"]) for r in truly)
        summary["passed_when_not"] = sum(bool(r["ok"]) for r in rows if not r["truly_at_shoulders"])
    elif args.stage == "fold":
        summary["ran"] = sum(bool(r["ran"]) for r in rows)
    else:
        summary["estimated"] = sum(r["vertex"] is not None for r in rows)
        summary["hits"] = sum(bool(r["hit"]) for r in rows)
        if args.stage == "regrasp":
            summary["grasped"] = sum(bool(r["success"]) for r in rows)
            summary["both_at_shoulders"] = sum(bool(r["both_at_shoulders"]) for r in rows)
    print(json.dumps({"summary": summary}))
    return 0


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default unless its help already says it, or it is None / False."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or action.default is None or action.default is False:
            return text
        return str(super()._get_help_string(action))


_MINIMA = {  # integer options and their least value
    "episodes": 1,
    "seed": 0,
    "jobs": 1,
    "views": 1,
    "max_grasps": 1,
    "n": 1,
    "per_episode": 1,
    "folds": 2,
}


def _check_args(args: argparse.Namespace) -> None:
    """Refuse out-of-range integers (InvalidInputError)."""
    for name, least in _MINIMA.items():
        value = getattr(args, name, None)
        if value is not None and value < least:
            flag = "--" + name.replace("_", "-")
            raise InvalidInputError(f"{flag}: expected an integer >= {least}, got {value}")


def _check_combinations(args: argparse.Namespace) -> None:
    """Refuse options that need another one (InvalidInputError), after ``--config`` is read."""
    if getattr(args, "scorer_versions", None) and not getattr(args, "scorer_csv", None):
        raise InvalidInputError("--scorer-versions: needs --scorer-csv (the CSV to select from)")
    if getattr(args, "no_scorer", False) and getattr(args, "scorer_csv", None):
        raise InvalidInputError("--no-scorer: cannot be combined with --scorer-csv")
    if getattr(args, "address", None) and getattr(args, "executor", "local") != "ray":
        raise InvalidInputError(
            f"--address: needs --executor ray, got executor {getattr(args, 'executor', None)!r}"
        )


def _add_edge_length(p: argparse.ArgumentParser, text: str) -> None:
    """The ``--edge-length`` option (``SimConfig.edge_length``; None: the packaged mesh)."""
    p.add_argument("--edge-length", type=float, default=None, help=text)


def _add_config(p: argparse.ArgumentParser, command: str) -> None:
    """``--config FILE`` and ``--print-config`` (:mod:`clothfold.config_file`)."""
    tables = "[sim] and [run]" if command == "collect-grasps" else "[sim], [procedure] and [run]"
    p.add_argument(
        "--config",
        default=None,
        metavar="FILE",
        help=f"TOML config file: {tables} tables (README, 'Config files'); flags given "
        "explicitly override it",
    )
    p.add_argument(
        "--print-config",
        action="store_true",
        help="print the resolved config (every field, as TOML for --config) and exit",
    )


def _add_int(p: argparse.ArgumentParser, flag: str, text: str, default: int) -> None:
    """An integer option whose default is applied after ``--config`` (None: not given)."""
    p.add_argument(flag, type=int, default=None, help=f"{text} (default: {default})")


def _add_executor(p: argparse.ArgumentParser, defaults: dict[str, Any]) -> None:
    """``--executor {local,ray}`` and ``--address`` (:func:`clothfold.experiments.run_episodes`)."""
    from ._ray import EXECUTORS

    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        default=None,
        help="run the episodes in local processes or as Ray tasks (the ray extra; "
        f"docs/cluster.md) (default: {defaults['executor']})",
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="with --executor ray: the Ray cluster to join (e.g. auto, ray://head:10001; "
        "default: RAY_ADDRESS, else a private local instance with --jobs CPUs)",
    )


def _add_flag(p: argparse.ArgumentParser, flag: str, text: str) -> None:
    """A switch; None when not given, so that ``--config`` may set it."""
    p.add_argument(flag, action="store_true", default=None, help=text)


def _add_versions(p: argparse.ArgumentParser, flag: str, what: str) -> None:
    """A flag selecting CSV rows by collection protocol version (the column ``version``)."""
    p.add_argument(
        flag,
        type=int,
        nargs="+",
        default=None,
        help=f"{what} (collection protocol, column 'version')",
    )


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``clothfold`` command."""
    from . import __version__

    fmt = _HelpFormatter
    parser = argparse.ArgumentParser(
        prog="clothfold", description=__doc__.split("\n")[0], formatter_class=fmt
    )
    parser.add_argument("--version", action="version", version=f"clothfold {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_parser = sub.add_parser

    def add_parser(name: str, **kw: Any) -> argparse.ArgumentParser:
        return _add_parser(name, formatter_class=fmt, **kw)

    sub.add_parser = add_parser  # type: ignore[method-assign]

    fold = RUN_OPTIONS["fold"]
    p = sub.add_parser("fold", help="run folding episodes in the simulator, write the report")
    _add_config(p, "fold")
    _add_int(p, "--episodes", "episodes (seeds) to run", fold["episodes"])
    _add_int(p, "--seed", "first seed; episode i uses seed + i", fold["seed"])
    _add_int(p, "--jobs", "parallel processes (Ray: episodes at once)", fold["jobs"])
    _add_executor(p, fold)
    p.add_argument(
        "--out",
        default=None,
        help="report directory; episodes already saved in OUT/episodes are not run again "
        f"(default: {fold['out']})",
    )
    from .procedure.config import ProcedureConfig

    procedure = ProcedureConfig()
    _add_int(p, "--views", "views per 360° scan ([procedure] n_views)", procedure.n_views)
    _add_int(p, "--max-grasps", "grasp budget per episode", procedure.max_grasps)
    _add_edge_length(p, "shirt mesh edge [m] (default: the packaged mesh)")
    p.add_argument(
        "--scorer-csv", default=None, help="fit the SVM scorer on this CSV (default: shipped data)"
    )
    _add_versions(p, "--scorer-versions", "fit on the rows of these versions only (--scorer-csv)")
    _add_flag(p, "--no-scorer", "no SVM: keep the sampler's order")
    _add_flag(p, "--steps", "print every step as it ends (stderr)")
    _add_flag(
        p,
        "--paper-release",
        "the paper's rule: after any grasp not at the other shoulder release the held one "
        "(ProcedureConfig.keep_shoulder=False)",
    )
    _add_flag(
        p,
        "--paper-walk",
        "the paper's greedy walk: --paper-release, and failed grasp points are aimed at again "
        "(ProcedureConfig.paper_walk())",
    )
    _add_flag(
        p,
        "--video",
        "write OUT/episode_<seed>.mp4 of the first episode (needs the viz extra; skipped "
        "with a message without it)",
    )
    _add_flag(
        p,
        "--save-states",
        "save the simulator state after every step as OUT/states/seed_<seed>/<k>_<kind>.npz "
        "(SimRobot.load_state continues from it)",
    )
    p.add_argument(
        "--save-views",
        default=None,
        metavar="DIR",
        help="save every view the robot captures (scan stops, verification: RGB, depth, mask, "
        "camera and gripper poses, point cloud) as DIR/seed_<seed>/view_<k>_<kind>/ with an "
        "index.json (clothfold.views_io.load_views reads them; docs/real-robot.md)",
    )
    _add_flag(p, "--quiet", "no progress bar or report on stderr")
    p.set_defaults(func=_fold)

    grasps = RUN_OPTIONS["collect-grasps"]
    p = sub.add_parser(
        "collect-grasps",
        help="grasp random points of the hanging shirt in the simulator, append labelled rows",
    )
    _add_config(p, "collect-grasps")
    p.add_argument(
        "--n",
        type=int,
        default=None,
        help="attempts the CSV should hold (required, or in --config)",
    )
    _add_int(p, "--seed", "first episode seed", grasps["seed"])
    _add_int(p, "--jobs", "parallel processes (Ray: episodes at once)", grasps["jobs"])
    _add_executor(p, grasps)
    p.add_argument(
        "--out", default=None, help=f"collection CSV (appended) (default: {grasps['out']})"
    )
    _add_int(p, "--per-episode", "attempts per episode (seed)", grasps["per_episode"])
    _add_int(p, "--views", "random turn before each view: one of VIEWS stops", grasps["views"])
    _add_edge_length(p, "shirt mesh edge [m] (default: the packaged mesh)")
    p.add_argument(
        "--image-size", default=None, help="camera images, WIDTHxHEIGHT (default: SimConfig's)"
    )
    p.add_argument(
        "--scan-rate",
        type=float,
        default=None,
        help="fastest mean scan turn rate [rad/s] (default: SimConfig's, the wrist's limit)",
    )
    p.add_argument("--scorer-csv", default=None, help="fit a scorer on this CSV (decision column)")
    _add_versions(p, "--scorer-versions", "fit on the rows of these versions only (--scorer-csv)")
    p.add_argument(
        "--selection",
        choices=("random", "best"),
        default=None,
        help="try valid poses in random order (training) or best-scored first (needs a scorer) "
        f"(default: {grasps['selection']})",
    )
    p.add_argument(
        "--save-clouds",
        default=None,
        metavar="DIR",
        help="keep each attempt's cloud and pose in DIR (seed_<s>_<k>.npz; other features later)",
    )
    _add_flag(p, "--quiet", "no progress bar or report on stderr")
    p.set_defaults(func=_collect_grasps)

    p = sub.add_parser(
        "stage",
        help="run one stage (verify, fold, scan, regrasp) from saved states, against the truth",
    )
    p.add_argument("stage", choices=STAGE_NAMES, help="which stage of the procedure")
    p.add_argument(
        "states",
        nargs="*",
        help="saved states (.npz files or directories of them, e.g. from fold --save-states)",
    )
    p.add_argument(
        "--library",
        nargs="?",
        const="all",
        default=None,
        choices=("all", *LIBRARY_KINDS),
        help="also the shipped state library (data/states), all or one kind",
    )
    _add_edge_length(
        p, "shirt mesh edge [m] of the run that saved them (default: the packaged mesh)"
    )
    p.set_defaults(func=_stage)

    p = sub.add_parser("train-scorer", help="the paper's SVM protocol on a grasp CSV")
    p.add_argument("--csv", required=True, help="grasp attempts CSV (from collect-grasps)")
    p.add_argument(
        "--out",
        default="runs/scorer",
        help="directory for scorer_report.json and roc.png (the figure needs the viz extra)",
    )
    p.add_argument("--folds", type=int, default=10, help="cross-validation folds")
    p.add_argument("--seed", type=int, default=0, help="seed of the folds and the SVM")
    _add_versions(p, "--versions", "only the rows of these versions")
    p.set_defaults(func=_train_scorer)

    from .garment import (
        DEFAULT_EDGE_LENGTH,
        DEFAULT_SIZE,
        MAX_EDGE_LENGTH,
        MIN_EDGE_LENGTH,
        TSHIRT_SIZES,
    )

    p = sub.add_parser(
        "build-mesh",
        help="build the T-shirt mesh, texture and metadata (deterministic), print a summary",
    )
    p.add_argument(
        "--out",
        required=True,
        help="output directory (created if needed) for tshirt.obj, tshirt_texture.png and "
        "tshirt.json, e.g. data/tshirt_mesh",
    )
    p.add_argument(
        "--size",
        default=DEFAULT_SIZE,
        choices=TSHIRT_SIZES,
        help="T-shirt size from the size chart",
    )
    p.add_argument(
        "--edge-length",
        type=float,
        default=DEFAULT_EDGE_LENGTH,
        help=f"target triangle edge length [m], in [{MIN_EDGE_LENGTH}, {MAX_EDGE_LENGTH}]",
    )
    p.set_defaults(func=_build_mesh)

    p = sub.add_parser(
        "doctor",
        help="check this installation (versions, headless rendering, packaged data); "
        "exit 1 if a check fails",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=120.0,
        help="seconds each child-process probe (rendering, state library) may take",
    )
    p.add_argument("--json", action="store_true", help="print the checks as one JSON object")
    p.set_defaults(func=_doctor)

    args = parser.parse_args(argv)
    import signal
    import threading

    def _terminated(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt  # the same path as Ctrl-C: workers stopped, finished work kept

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminated) if main_thread else None
    try:
        _check_args(args)
        return int(args.func(args))
    except KeyboardInterrupt:
        print(
            f"clothfold {args.command}: interrupted; the finished work is saved: run the same "
            "command again to resume",
            file=sys.stderr,
        )
        return 130
    except InvalidInputError as exc:  # bad input: a message, not a traceback
        print(f"clothfold {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # unwritable --out, a missing file, a full disk: say which
        print(f"clothfold {args.command}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    raise SystemExit(main())
