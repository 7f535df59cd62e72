"""Config files: the simulator's and the procedure's settings, and a command's options, as TOML.

``clothfold fold --config run.toml`` and ``clothfold collect-grasps --config run.toml`` read one
file with up to three tables::

    [sim]                     # any SimConfig field, flat ...
    timestep = 0.005
    [sim.cameras]             # ... or in its part: [sim.scene], [sim.cameras], [sim.skills]
    image_width = 320
    image_height = 240
    [sim.scene.gripper]       # GripperGeometry fields (the rest keep their defaults)
    max_opening = 0.08
    [procedure]               # ProcedureConfig fields (clothfold fold only)
    max_grasps = 15
    [run]                     # the command's options (RUN_OPTIONS), as on the command line
    episodes = 20
    jobs = 2

Arrays become tuples; TOML has no null, so a field that may be None takes the string ``"none"``
(``hold_width = "none"``, ``depth_noise = "none"``). ``mesh`` is ``"none"`` (the packaged mesh,
or one built at ``edge_length``) or the directory of a mesh written by
:func:`clothfold.garment.write_tshirt_mesh`. Paths are used as written (relative ones from the
working directory, as on the command line).

Every key is checked: an unknown table, field or option raises
:class:`~clothfold.errors.InvalidInputError` naming the key and its table and listing the valid
names; a value of the wrong type or range raises it naming the field (the configs' own checks).

:func:`load_config` reads a file into a :class:`RunConfig`; :func:`to_toml` and
:func:`dump_config` write one back with every field resolved, so that ``load_config`` of the
written file gives an equal config (``clothfold fold --print-config > run.toml``; every
``clothfold fold`` report directory gets its ``config.toml``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._atomic import write_text_atomic
from ._run_options import _RUN_RULES, NONE, RUN_OPTIONS
from ._validation import check_choice, check_positive
from .errors import InvalidInputError
from .procedure.config import ProcedureConfig
from .sim.cameras import DepthNoise
from .sim.config import CameraConfig, GripperGeometry, SceneConfig, SimConfig, SkillConfig

__all__ = [
    "COMMANDS",
    "RUN_OPTIONS",
    "RunConfig",
    "load_config",
    "parse_config",
    "config_from_dict",
    "config_to_dict",
    "to_toml",
    "dump_config",
]

COMMANDS = ("fold", "collect-grasps")
"""The commands that read config files."""

_ELSEWHERE = {  # [run] keys that are config fields: where they belong
    "max_grasps": "[procedure] max_grasps",
    "n_views": "[procedure] n_views",
    "paper_release": "[procedure] keep_shoulder = false",
    "paper_walk": "[procedure] keep_shoulder = false, max_point_failures = 0",
    "edge_length": "[sim] edge_length",
    "image_size": "[sim] image_width and image_height",
    "scan_rate": "[sim] scan_rate",
}


# ------------------------------------------------------------------------------ the config


@dataclass(frozen=True)
class RunConfig:
    """What a config file holds: the simulator's and the procedure's configs and run options.

    Parameters
    ----------
    sim : SimConfig
        The simulator (``[sim]``).
    procedure : ProcedureConfig or None
        The folding procedure (``[procedure]``); None for a command that has none
        (``collect-grasps``): then the file may not have the table.
    run : mapping of str to value
        The command's options (``[run]``, names as in :data:`RUN_OPTIONS`), checked; only those
        given (a loaded file) or all of them (a command's resolved config).
    """

    sim: SimConfig = field(default_factory=SimConfig)
    procedure: ProcedureConfig | None = field(default_factory=ProcedureConfig)
    run: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.sim, SimConfig):
            raise InvalidInputError(f"sim: expected a SimConfig, got {type(self.sim).__name__}")
        if self.procedure is not None and not isinstance(self.procedure, ProcedureConfig):
            raise InvalidInputError(
                f"procedure: expected a ProcedureConfig or None, got "
                f"{type(self.procedure).__name__}"
            )
        if not isinstance(self.run, Mapping):
            raise InvalidInputError(f"run: expected a mapping, got {type(self.run).__name__}")
        object.__setattr__(self, "run", _check_run(self.run, None, "run"))


def _valid(names: Any) -> str:
    return ", ".join(sorted(names))


def _unknown(key: str, table: str, names: Any, hint: str = "") -> InvalidInputError:
    where = f"[{table}]" if table else "the top level"
    return InvalidInputError(
        f"{table + '.' if table else ''}{key}: unknown key in {where}{hint}; "
        f"expected one of: {_valid(names)}"
    )


def _check_run(table: Mapping[str, Any], command: str | None, where: str) -> dict[str, Any]:
    names = set(RUN_OPTIONS[command]) if command else set(_RUN_RULES)
    out: dict[str, Any] = {}
    for key, value in table.items():
        if key not in names:
            hint = ""
            if command == "fold" and key == "views":
                hint = " (it is the config field [procedure] n_views)"
            elif key in _ELSEWHERE:
                hint = f" (it is the config field {_ELSEWHERE[key]})"
            elif key in _RUN_RULES:
                hint = f" (not an option of clothfold {command})"
            raise _unknown(str(key), where, names, hint)
        out[key] = _RUN_RULES[key](value, f"{where}.{key}")
    return out


# ------------------------------------------------------------------------------ reading

_PART_CLASSES: dict[str, type[Any]] = {
    "scene": SceneConfig,
    "cameras": CameraConfig,
    "skills": SkillConfig,
}
_PART_FIELDS = {p: tuple(f.name for f in dataclasses.fields(c)) for p, c in _PART_CLASSES.items()}
_PART_OF = {name: part for part, names in _PART_FIELDS.items() for name in names}
_DEFAULT_GRIPPER = SceneConfig().gripper
_NULLABLE = {"mesh"} | {  # the fields that may be None (annotated "... | None")
    f.name
    for cls in (*_PART_CLASSES.values(), ProcedureConfig)
    for f in dataclasses.fields(cls)
    if "None" in str(f.type)
}
_FLOAT_FIELDS = {
    f.name
    for cls in (*_PART_CLASSES.values(), ProcedureConfig)
    for f in dataclasses.fields(cls)
    if str(f.type).startswith("float")
}


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _number_tuple(v: list[Any] | tuple[Any, ...], name: str) -> tuple[float, ...]:
    bad = [x for x in v if not _is_number(x)]
    if bad:
        raise InvalidInputError(f"{name}: expected an array of numbers, got {list(v)!r}")
    return tuple(float(x) for x in v)


def _sub_table(v: Any, name: str, cls: type[Any], base: Any, positive: bool = False) -> Any:
    if not isinstance(v, Mapping):
        return v  # the field's own check says what it expects
    names = [f.name for f in dataclasses.fields(cls)]
    for key in v:
        if key not in names:
            raise _unknown(str(key), name, names)
        if positive:  # GripperGeometry does not check its fields itself
            check_positive(v[key], f"{name}.{key}")
    try:
        return dataclasses.replace(base, **v) if base is not None else cls(**v)
    except InvalidInputError as exc:
        raise InvalidInputError(f"{name}.{exc}") from None


def _field_value(name: str, v: Any, where: str) -> Any:
    """A field's value from TOML (or JSON): lists to tuples, "none" to None, tables to objects."""
    if name in _NULLABLE and (v is None or v == NONE):
        return None
    if isinstance(v, list | tuple):
        return _number_tuple(v, f"{where}.{name}")
    if name == "gripper":
        return _sub_table(v, f"{where}.gripper", GripperGeometry, _DEFAULT_GRIPPER, positive=True)
    if name == "depth_noise":
        return _sub_table(v, f"{where}.depth_noise", DepthNoise, None)
    if name == "mesh":
        if isinstance(v, str) and not Path(v).is_dir():
            raise InvalidInputError(
                f"{where}.mesh: expected {NONE!r} or the directory of a mesh written by "
                f"write_tshirt_mesh, got {v!r} (no such directory)"
            )
        if not isinstance(v, str):
            raise InvalidInputError(
                f"{where}.mesh: expected {NONE!r} or a mesh directory (a string), got {v!r}"
            )
        return v
    if name in _FLOAT_FIELDS and _is_number(v) and isinstance(v, int):
        return float(v)
    return v


def _sim_from_table(table: Any) -> SimConfig:
    if not isinstance(table, Mapping):
        raise InvalidInputError(f"sim: expected a table [sim], got {table!r}")
    values: dict[str, Any] = {}
    where_of: dict[str, str] = {}

    def add(name: str, value: Any, where: str) -> None:
        if name in values:
            raise InvalidInputError(f"{where}.{name}: given twice (also in [{where_of[name]}])")
        values[name], where_of[name] = _field_value(name, value, where), where

    for key, value in table.items():
        if key in _PART_FIELDS:
            where = f"sim.{key}"
            if not isinstance(value, Mapping):
                raise InvalidInputError(f"{where}: expected a table [{where}], got {value!r}")
            for name, v in value.items():
                if name not in _PART_FIELDS[key]:
                    other = _PART_OF.get(name)
                    hint = f" (it is a field of [sim.{other}])" if other else ""
                    raise _unknown(str(name), where, _PART_FIELDS[key], hint)
                add(name, v, where)
        elif key in _PART_OF:
            add(key, table[key], "sim")
        else:
            raise _unknown(str(key), "sim", [*_PART_FIELDS, *_PART_OF])
    for name, v in values.items():  # one at a time: the error names the table of the field
        try:
            SimConfig(**{name: v})
        except InvalidInputError as exc:
            raise InvalidInputError(f"[{where_of[name]}] {exc}") from None
    return SimConfig(**values)


def _procedure_from_table(table: Any) -> ProcedureConfig:
    if not isinstance(table, Mapping):
        raise InvalidInputError(f"procedure: expected a table [procedure], got {table!r}")
    names = [f.name for f in dataclasses.fields(ProcedureConfig)]
    values: dict[str, Any] = {}
    for key, value in table.items():
        if key not in names:
            raise _unknown(str(key), "procedure", names)
        v = _field_value(key, value, "procedure")
        try:
            ProcedureConfig(**{key: v})
        except InvalidInputError as exc:
            raise InvalidInputError(f"[procedure] {exc}") from None
        values[key] = v
    return ProcedureConfig(**values)


def _check_command(command: Any) -> str | None:
    if command is None:
        return None
    return str(check_choice(command, "command", COMMANDS))


def config_from_dict(
    data: Mapping[str, Any], *, command: str | None = None, source: str = "config"
) -> RunConfig:
    """A :class:`RunConfig` from the tables of a config file, already parsed.

    Parameters
    ----------
    data : mapping
        Top-level tables ``sim``, ``procedure`` and ``run`` (each optional), as
        :func:`tomllib.load` gives them, or as :func:`config_to_dict` writes them (None allowed
        where ``"none"`` is).
    command : {"fold", "collect-grasps"}, optional
        Check ``[run]`` against this command's options (default: any command's); for
        ``"collect-grasps"`` the file may not have ``[procedure]`` and ``procedure`` is None.
    source : str
        Names the file in error messages.

    Returns
    -------
    RunConfig

    Raises
    ------
    InvalidInputError
        For an unknown table or key (naming it and its table, listing the valid names), or a
        value of the wrong type or range (naming the field).
    """
    command = _check_command(command)
    if not isinstance(source, str):
        raise InvalidInputError(f"source: expected a string, got {type(source).__name__}")
    if not isinstance(data, Mapping):
        raise InvalidInputError(f"data: expected a mapping of tables, got {type(data).__name__}")
    try:
        return _from_tables(data, command)
    except InvalidInputError as exc:
        raise InvalidInputError(f"{source}: {exc}") from None


def _from_tables(data: Mapping[str, Any], command: str | None) -> RunConfig:
    tables = ("sim", "run") if command == "collect-grasps" else ("sim", "procedure", "run")
    for key in data:
        if key not in tables:
            hint = " (collect-grasps runs no folding procedure)" if key == "procedure" else ""
            raise InvalidInputError(
                f"{key}: unknown table{hint}; expected one of: {_valid(tables)}"
            )
    sim = _sim_from_table(data.get("sim", {}))
    procedure = None
    if "procedure" in tables:
        procedure = _procedure_from_table(data.get("procedure", {}))
    run_table = data.get("run", {})
    if not isinstance(run_table, Mapping):
        raise InvalidInputError(f"run: expected a table [run], got {run_table!r}")
    return RunConfig(sim=sim, procedure=procedure, run=_check_run(run_table, command, "run"))


def parse_config(text: str, *, command: str | None = None, source: str = "<string>") -> RunConfig:
    """A :class:`RunConfig` from the text of a TOML config file (see :func:`config_from_dict`).

    Raises
    ------
    InvalidInputError
        If ``text`` is not TOML (naming ``source`` and the parser's message), or as
        :func:`config_from_dict`.
    """
    if not isinstance(text, str):
        raise InvalidInputError(f"text: expected a string, got {type(text).__name__}")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError(
            f"{source}: expected a TOML file, got a syntax error: {exc}"
        ) from None
    return config_from_dict(data, command=command, source=source)


def load_config(path: str | os.PathLike[str], *, command: str | None = None) -> RunConfig:
    """Read a TOML config file (module docstring) into a :class:`RunConfig`.

    Parameters
    ----------
    path : str or path-like
        The file.
    command : {"fold", "collect-grasps"}, optional
        As in :func:`config_from_dict`.

    Raises
    ------
    InvalidInputError
        If ``path`` is not a path, or as :func:`parse_config`.
    OSError
        If the file cannot be read.
    """
    if not isinstance(path, str | os.PathLike):
        raise InvalidInputError(f"path: expected a str or path-like, got {type(path).__name__}")
    p = Path(path)
    return parse_config(p.read_text(encoding="utf-8"), command=command, source=str(p))


# ------------------------------------------------------------------------------ writing


def _plain(x: Any) -> Any:
    """Python scalars, lists and dicts (numpy scalars and tuples converted)."""
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple | np.ndarray):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def _mesh_entry(mesh: Any) -> str | None:
    if mesh is None:
        return None
    if isinstance(mesh, str | os.PathLike):
        return str(mesh)
    raise InvalidInputError(
        "sim.mesh: expected None or a mesh directory to write to a config file, got a "
        f"{type(mesh).__name__} object; write it with clothfold.garment.write_tshirt_mesh and "
        "give its directory"
    )


def config_to_dict(config: RunConfig) -> dict[str, Any]:
    """Every field of ``config`` as nested dicts (the tables of its TOML file, None kept).

    ``sim`` has the parts ``scene`` (with ``gripper``), ``cameras`` (``depth_noise`` a dict or
    None) and ``skills``; ``procedure`` (absent when None) and ``run`` are flat. Tuples become
    lists and numpy scalars Python numbers, so the result is JSON-ready; :func:`config_from_dict`
    of it gives an equal config.

    Raises
    ------
    InvalidInputError
        If ``config`` is not a RunConfig, or its mesh is an object (not None or a directory).
    """
    if not isinstance(config, RunConfig):
        raise InvalidInputError(f"config: expected a RunConfig, got {type(config).__name__}")
    sim: dict[str, Any] = {}
    for part in _PART_CLASSES:
        fields = dataclasses.asdict(getattr(config.sim, part))
        if part == "scene":
            fields["mesh"] = _mesh_entry(config.sim.mesh)
        sim[part] = fields
    out: dict[str, Any] = {"sim": sim}
    if config.procedure is not None:
        out["procedure"] = dataclasses.asdict(config.procedure)
    out["run"] = dict(config.run)
    return dict(_plain(out))


def _toml_value(v: Any, name: str) -> str:
    if v is None:
        return json.dumps(NONE)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return repr(v)  # shortest round-trip form; 'inf' / '-inf' / '1e-05' are TOML
    if isinstance(v, str):
        return json.dumps(v)  # JSON string escapes are TOML basic-string escapes
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x, f"{name}[]") for x in v) + "]"
    raise InvalidInputError(f"{name}: expected a TOML value, got {type(v).__name__}")


def _toml_table(lines: list[str], table: Mapping[str, Any], path: str) -> None:
    scalars = {k: v for k, v in table.items() if not isinstance(v, Mapping)}
    if scalars or not table:
        if lines:
            lines.append("")
        lines.append(f"[{path}]")
        lines += [f"{k} = {_toml_value(v, f'{path}.{k}')}" for k, v in scalars.items()]
    for k, v in table.items():
        if isinstance(v, Mapping):
            _toml_table(lines, v, f"{path}.{k}")


def to_toml(config: RunConfig) -> str:
    """The TOML text of ``config``, every field written (:func:`load_config` reads it back).

    Raises
    ------
    InvalidInputError
        As :func:`config_to_dict`.
    """
    from . import __version__

    data = config_to_dict(config)
    lines = [f"# clothfold {__version__}: every field resolved; None is written {NONE!r}"]
    body: list[str] = []
    for name, table in data.items():
        _toml_table(body, table, name)
    return "\n".join([*lines, "", *body]) + "\n"


def dump_config(config: RunConfig, path: str | os.PathLike[str]) -> Path:
    """Write ``to_toml(config)`` to ``path`` (atomically; parents created); return the path.

    Raises
    ------
    InvalidInputError
        If ``path`` is not a path, or as :func:`config_to_dict`.
    """
    if not isinstance(path, str | os.PathLike):
        raise InvalidInputError(f"path: expected a str or path-like, got {type(path).__name__}")
    text = to_toml(config)
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(p, text)
    return p
