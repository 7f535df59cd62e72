"""The options of the commands that read config files (``[run]``), with their defaults.

Kept apart from :mod:`clothfold.config_file` so that :mod:`clothfold.cli` can show the defaults
without importing the simulator.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ._ray import EXECUTORS
from ._validation import check_bool, check_choice, check_int
from .errors import InvalidInputError

__all__ = ["NONE", "RUN_OPTIONS"]

NONE = "none"
"""How a config file writes None (TOML has no null)."""


def _int_at_least(least: int) -> Callable[[Any, str], Any]:
    def check(v: Any, name: str) -> int:
        return check_int(v, name, least)

    return check


def _text(v: Any, name: str) -> str:
    if not isinstance(v, str) or not v:
        raise InvalidInputError(f"{name}: expected a non-empty string (a path), got {v!r}")
    return v


def _text_or_none(v: Any, name: str) -> str | None:
    return None if v is None or v == NONE else _text(v, name)


def _versions(v: Any, name: str) -> list[int] | None:
    if v is None or v == NONE:
        return None
    if not isinstance(v, list | tuple) or not v:
        raise InvalidInputError(f"{name}: expected a non-empty array of integers, got {v!r}")
    return [check_int(x, f"{name}[{i}]") for i, x in enumerate(v)]


def _executor(v: Any, name: str) -> str:
    return str(check_choice(v, name, EXECUTORS))


def _selection(v: Any, name: str) -> str:
    return str(check_choice(v, name, ("random", "best")))


_RUN_RULES: dict[str, Callable[[Any, str], Any]] = {
    "episodes": _int_at_least(1),
    "n": _int_at_least(1),
    "seed": _int_at_least(0),
    "jobs": _int_at_least(1),
    "executor": _executor,
    "address": _text_or_none,
    "out": _text,
    "per_episode": _int_at_least(1),
    "views": _int_at_least(1),
    "scorer_csv": _text_or_none,
    "scorer_versions": _versions,
    "no_scorer": check_bool,
    "selection": _selection,
    "steps": check_bool,
    "video": check_bool,
    "save_states": check_bool,
    "save_views": _text_or_none,
    "save_clouds": _text_or_none,
    "quiet": check_bool,
}

RUN_OPTIONS: dict[str, dict[str, Any]] = {
    "fold": {
        "episodes": 1,
        "seed": 0,
        "jobs": 1,
        "executor": "local",
        "address": None,
        "out": "runs/fold",
        "scorer_csv": None,
        "scorer_versions": None,
        "no_scorer": False,
        "steps": False,
        "video": False,
        "save_states": False,
        "save_views": None,
        "quiet": False,
    },
    "collect-grasps": {
        "n": None,
        "seed": 0,
        "jobs": 1,
        "executor": "local",
        "address": None,
        "out": "data/grasp_attempts.csv",
        "per_episode": 10,
        "views": 4,
        "scorer_csv": None,
        "scorer_versions": None,
        "selection": "random",
        "save_clouds": None,
        "quiet": False,
    },
}
"""The options of each command that ``[run]`` may set, with the command's defaults (the
command-line flags of the same name with ``_`` for ``-``; a flag given explicitly wins). The other
flags set config fields: ``fold --max-grasps`` / ``--views`` / ``--paper-release`` /
``--paper-walk`` are ``[procedure]`` ``max_grasps`` / ``n_views`` / ``keep_shoulder = false`` /
``keep_shoulder = false, max_point_failures = 0``, ``--edge-length``,
``collect-grasps --image-size`` and ``--scan-rate`` are ``[sim]`` fields."""
