"""``clothfold doctor``: check that this installation works, one line per check with the fix.

The checks, in order:

* ``clothfold``: the imported package's version, and that the installed metadata agrees;
* ``python`` and each core dependency (numpy, scipy, mujoco, opencv, trimesh, potpourri3d,
  scikit-learn, tqdm) against the ranges clothfold declares (its ``pyproject.toml`` in a source
  checkout, else the installed metadata); each is also imported, except mujoco;
* ``rendering``: a tiny MuJoCo model rendered offscreen with the current ``MUJOCO_GL``
  (:mod:`clothfold.sim` makes it ``egl`` when unset), in a child process so that a crashing GL
  backend cannot take the doctor down; when it fails, the other headless backends (``egl``,
  ``osmesa``) are tried and the fix names one that works here;
* the packaged data: ``mesh`` (the T-shirt mesh and its geodesics), ``scorer`` (the default grasp
  scorer, fitted on the shipped grasp attempts) and ``states`` (the state library, loaded in a
  child process and checked against this scene's fingerprint).

:func:`run_checks` returns them as :class:`CheckResult` s, :func:`format_report` makes the lines.
Nothing here imports :mod:`mujoco`: the checks that need it run ``python -m clothfold.sim.probe``.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import json
import os
import platform
import re
import site
import subprocess
import sys
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from ._validation import check_positive
from .errors import InvalidInputError

__all__ = [
    "CheckResult",
    "DeclaredRequirements",
    "declared_requirements",
    "version_satisfies",
    "check_clothfold",
    "check_python",
    "check_packages",
    "check_rendering",
    "check_mesh",
    "check_scorer",
    "check_states",
    "run_checks",
    "format_report",
]

DEFAULT_TIMEOUT = 120.0
"""Seconds a child-process probe may take (the first EGL context can be slow to create)."""

IMPORT_NAMES = {
    "numpy": "numpy",
    "scipy": "scipy",
    "mujoco": None,  # imported only by the rendering probe, in a child process
    "opencv-python-headless": "cv2",
    "trimesh": "trimesh",
    "potpourri3d": "potpourri3d",
    "scikit-learn": "sklearn",
    "tqdm": "tqdm",
}
"""Module imported to check each declared distribution (None: not imported by the doctor)."""

OPENCV_ALTERNATIVES = ("opencv-python", "opencv-contrib-python", "opencv-contrib-python-headless")
"""Distributions that also provide ``cv2`` where ``opencv-python-headless`` is declared."""


@dataclass(frozen=True, slots=True)
class CheckResult:
    """The outcome of one check."""

    name: str
    """What was checked (``"python"``, a distribution name, ``"rendering"``, ``"mesh"``, ...)."""
    ok: bool
    """Whether it passed."""
    detail: str
    """What was found (a version, the backend that rendered, the error)."""
    fix: str = ""
    """What to do when it failed (empty when ``ok``)."""


class DeclaredRequirements(NamedTuple):
    """What clothfold declares it needs."""

    python: str
    """The ``requires-python`` specifier, e.g. ``">=3.11"``."""
    packages: dict[str, str]
    """Core dependency name -> version specifier (``""``: any version), in declaration order."""
    source: str
    """Where they were read (the ``pyproject.toml`` path or ``"installed metadata"``)."""


# ---------------------------------------------------------------------- versions

_REQUIREMENT = re.compile(
    r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(?:\[[^\]]*\])?\s*([^;]*?)\s*(;.*)?$"
)
_CLAUSE = re.compile(r"^(~=|===|==|!=|<=|>=|<|>)\s*([0-9][0-9A-Za-z.*+!_-]*)$")


def _release(version: str) -> tuple[int, ...]:
    """The release numbers of a version (``"4.1.0rc1+cu12"`` -> ``(4, 1, 0)``)."""
    m = re.match(r"^\s*v?(\d+(?:\.\d+)*)", version)
    if m is None:
        raise InvalidInputError(f"version: expected a version such as 4.1.0, got {version!r}")
    return tuple(int(p) for p in m.group(1).split("."))


def _compare(a: tuple[int, ...], b: tuple[int, ...]) -> int:
    n = max(len(a), len(b))
    pa, pb = a + (0,) * (n - len(a)), b + (0,) * (n - len(b))
    return (pa > pb) - (pa < pb)


def version_satisfies(version: str, specifier: str) -> bool:
    """Whether ``version`` lies in ``specifier`` (comma-separated clauses, all must hold).

    Compares release numbers only (``4.1.0rc1`` counts as ``4.1.0``), which is what the declared
    ranges need; operators ``>=``, ``<=``, ``>``, ``<``, ``==`` (also ``==4.1.*``), ``!=``, ``~=``.

    Parameters
    ----------
    version : str
        An installed version, e.g. ``"4.1.0"``.
    specifier : str
        E.g. ``">=4.1,<4.2"``; empty: any version.

    Returns
    -------
    bool

    Raises
    ------
    InvalidInputError
        If ``version`` has no release number or a clause of ``specifier`` is not understood.

    Examples
    --------
    >>> version_satisfies("4.1.0", ">=4.1,<4.2"), version_satisfies("4.2.0", ">=4.1,<4.2")
    (True, False)
    """
    if not isinstance(version, str):
        raise InvalidInputError(f"version: expected a str, got {type(version).__name__}")
    if not isinstance(specifier, str):
        raise InvalidInputError(f"specifier: expected a str, got {type(specifier).__name__}")
    have = _release(version)
    for clause in filter(None, (c.strip() for c in specifier.split(","))):
        m = _CLAUSE.match(clause)
        if m is None:
            raise InvalidInputError(
                f"specifier: expected clauses such as '>=4.1' separated by commas, got {clause!r}"
            )
        op, text = m.groups()
        if op in ("==", "!=") and text.endswith(".*"):
            prefix = _release(text[:-2])
            same = have[: len(prefix)] + (0,) * max(0, len(prefix) - len(have)) == prefix
            if same != (op == "=="):
                return False
            continue
        if not _clause_holds(have, op, _release(text)):
            return False
    return True


def _clause_holds(have: tuple[int, ...], op: str, want: tuple[int, ...]) -> bool:
    c = _compare(have, want)
    if op == "~=":  # ~=X.Y means >=X.Y and ==X.*
        if len(want) < 2:
            raise InvalidInputError(f"specifier: '~=' needs at least two numbers, got {want}")
        head = want[:-1]
        return c >= 0 and _compare(have[: len(head)], head) == 0
    return {
        ">=": c >= 0,
        "<=": c <= 0,
        ">": c > 0,
        "<": c < 0,
        "==": c == 0,
        "===": c == 0,
        "!=": c != 0,
    }[op]


def _parse_requirement(text: str) -> tuple[str, str, str]:
    """``"mujoco>=4.1,<4.2"`` -> ``("mujoco", ">=4.1,<4.2", "")`` (name, specifier, marker)."""
    m = _REQUIREMENT.match(text)
    if m is None:
        raise InvalidInputError(f"requirement: expected 'name>=version', got {text!r}")
    name, spec, marker = m.groups()
    spec = spec.strip().strip("()").replace(" ", "")
    return name, spec, (marker or "").lstrip(";").strip()


def _source_pyproject() -> Path | None:
    """The checkout's ``pyproject.toml`` when clothfold is imported from a source tree."""
    path = Path(__file__).resolve().parents[2] / "pyproject.toml"
    if not path.is_file():
        return None
    try:
        project = tomllib.loads(path.read_text(encoding="utf-8")).get("project", {})
    except (OSError, tomllib.TOMLDecodeError):
        return None
    return path if project.get("name") == "clothfold" else None


def declared_requirements() -> DeclaredRequirements:
    """The Python and core dependency ranges clothfold declares.

    Read from the source checkout's ``pyproject.toml`` when clothfold is imported from one (the
    truth for that code, even where an older install left stale metadata), else from the
    installed distribution's metadata. Optional extras are left out.

    Returns
    -------
    DeclaredRequirements

    Raises
    ------
    InvalidInputError
        If neither is found (clothfold imported from a copy that is neither installed nor a
        checkout).
    """
    path = _source_pyproject()
    if path is not None:
        project = tomllib.loads(path.read_text(encoding="utf-8"))["project"]
        python = str(project.get("requires-python", ""))
        lines = [str(r) for r in project.get("dependencies", [])]
        source = str(path)
    else:
        try:
            meta = importlib.metadata.metadata("clothfold")
        except importlib.metadata.PackageNotFoundError:
            raise InvalidInputError(
                "clothfold: no installed metadata and no source pyproject.toml found; "
                "install it (pip install clothfold, or pip install -e . in a checkout)"
            ) from None
        python = str((meta.get_all("Requires-Python") or [""])[0])
        lines = list(importlib.metadata.requires("clothfold") or [])
        source = "installed metadata"
    packages: dict[str, str] = {}
    for line in lines:
        name, spec, marker = _parse_requirement(line)
        if "extra" in marker:
            continue
        packages[name] = spec
    return DeclaredRequirements(python=python.replace(" ", ""), packages=packages, source=source)


def _installed_version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def _pip_fix(name: str, spec: str) -> str:
    return f"pip install '{name}{spec}'"


def check_clothfold() -> CheckResult:
    """The imported clothfold's version and location; fails when installed metadata disagrees."""
    from . import __version__

    where = Path(__file__).resolve().parent
    installed = _installed_version("clothfold")
    if installed is not None and installed != __version__:
        return CheckResult(
            "clothfold",
            False,
            f"{__version__} imported from {where}, but the installed metadata says {installed}",
            "reinstall it: pip install -e . (checkout) or pip install --force-reinstall clothfold",
        )
    return CheckResult("clothfold", True, f"{__version__} at {where} ({_install_kind(where)})")


def _install_kind(where: Path) -> str:
    """How the imported package relates to the installed distribution (for the report)."""
    try:
        dist = importlib.metadata.distribution("clothfold")
    except importlib.metadata.PackageNotFoundError:
        return "not installed: imported from a source tree"
    try:
        origin = json.loads(dist.read_text("direct_url.json") or "{}")
    except ValueError:
        origin = {}
    url = str(origin.get("url", ""))
    if origin.get("dir_info", {}).get("editable") and url.startswith("file://"):
        from urllib.parse import unquote, urlparse
        from urllib.request import url2pathname

        root = Path(url2pathname(unquote(urlparse(url).path))).resolve()
        if where.is_relative_to(root):
            return f"editable install of {root}"
        return f"not the installed copy, an editable install of {root}"
    installed = Path(str(dist.locate_file("clothfold"))).resolve()
    return "installed" if installed == where else f"not the installed copy at {installed}"


def check_python(declared: DeclaredRequirements | None = None) -> CheckResult:
    """Check the running interpreter's version against ``requires-python``.

    Parameters
    ----------
    declared : DeclaredRequirements, optional
        Default: :func:`declared_requirements`.

    Returns
    -------
    CheckResult

    Raises
    ------
    InvalidInputError
        If ``declared`` is not a :class:`DeclaredRequirements`.
    """
    declared = _declared(declared)
    version = platform.python_version()
    spec = declared.python
    if version_satisfies(version, spec):
        return CheckResult("python", True, f"{version} (requires {spec or 'any'})")
    return CheckResult(
        "python",
        False,
        f"{version} at {sys.executable}, but clothfold requires {spec}",
        f"use a Python {spec} interpreter for the virtual environment",
    )


def check_packages(declared: DeclaredRequirements | None = None) -> list[CheckResult]:
    """Each core dependency's installed version against its declared range, and its import.

    Parameters
    ----------
    declared : DeclaredRequirements, optional
        Default: :func:`declared_requirements`.

    Returns
    -------
    list of CheckResult
        One per declared dependency, in declaration order.

    Raises
    ------
    InvalidInputError
        If ``declared`` is not a :class:`DeclaredRequirements`.
    """
    declared = _declared(declared)
    results = []
    for name, spec in declared.packages.items():
        wanted = spec or "any version"
        version = _installed_version(name)
        provider = name
        if version is None and name == "opencv-python-headless":
            for alt in OPENCV_ALTERNATIVES:
                version = _installed_version(alt)
                if version is not None:
                    provider = alt
                    break
        if version is None:
            results.append(
                CheckResult(name, False, f"not installed (requires {wanted})", _pip_fix(name, spec))
            )
            continue
        shown = version if provider == name else f"{version} (as {provider})"
        if not version_satisfies(version, spec):
            results.append(
                CheckResult(
                    name, False, f"{shown}, but clothfold requires {wanted}", _pip_fix(name, spec)
                )
            )
            continue
        module = IMPORT_NAMES.get(name, name.replace("-", "_"))
        if module is not None:
            try:
                importlib.import_module(module)
            except Exception as exc:  # a broken install: missing shared library, ABI mismatch
                results.append(
                    CheckResult(
                        name,
                        False,
                        f"{shown} is installed, but `import {module}` fails: "
                        f"{type(exc).__name__}: {exc}",
                        f"pip install --force-reinstall '{provider}{spec}'",
                    )
                )
                continue
        results.append(CheckResult(name, True, f"{shown} (requires {wanted})"))
    return results


def _declared(declared: DeclaredRequirements | None) -> DeclaredRequirements:
    if declared is None:
        return declared_requirements()
    if not isinstance(declared, DeclaredRequirements):
        raise InvalidInputError(
            f"declared: expected DeclaredRequirements or None, got {type(declared).__name__}"
        )
    return declared


# ---------------------------------------------------------------------- child-process probes


class ProbeOutcome(NamedTuple):
    """What a ``python -m clothfold.sim.probe`` child reported."""

    ok: bool
    info: dict[str, Any]
    """Its JSON result (empty when it printed none)."""
    error: str
    """Why it failed (its error, a crash signal, a timeout); empty when ok."""


def _probe_command(probe: str) -> list[str]:
    """The child process's command line (tests replace it)."""
    return [sys.executable, "-m", "clothfold.sim.probe", probe]


def _child_env(overrides: Mapping[str, str | None]) -> dict[str, str]:
    """The environment with ``overrides`` (None: removed); the child imports this clothfold."""
    env = dict(os.environ)
    for key, value in overrides.items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    here = str(Path(__file__).resolve().parents[1])  # the directory that holds clothfold/
    site_dirs = {
        str(Path(p).resolve()) for p in [*site.getsitepackages(), site.getusersitepackages()]
    }
    if here not in site_dirs:  # a source tree on sys.path: the child must import it, not another
        paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
        env["PYTHONPATH"] = os.pathsep.join([here, *[p for p in paths if p != here]])
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def run_probe(
    probe: str, *, env: Mapping[str, str | None] | None = None, timeout: float = DEFAULT_TIMEOUT
) -> ProbeOutcome:
    """Run one probe of :mod:`clothfold.sim.probe` in a child process and read its result.

    Parameters
    ----------
    probe : {"render", "states"}
        Which probe.
    env : mapping, optional
        Environment variables to set for the child (None values are removed), e.g.
        ``{"MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": None}``.
    timeout : float
        Seconds before the child is killed and the probe counts as failed.

    Returns
    -------
    ProbeOutcome
        Never raises for the child's failures: a crash (killed by a signal), a timeout, an error
        exit without a result are all ``ok=False`` with the reason.

    Raises
    ------
    InvalidInputError
        If ``probe`` is unknown or ``timeout`` is not > 0.
    """
    if probe not in ("render", "states"):
        raise InvalidInputError(f"probe: expected 'render' or 'states', got {probe!r}")
    check_positive(timeout, "timeout")
    if env is not None and not isinstance(env, Mapping):
        raise InvalidInputError(f"env: expected a mapping or None, got {type(env).__name__}")
    try:
        proc = subprocess.run(
            _probe_command(probe),
            env=_child_env(env or {}),
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return ProbeOutcome(False, {}, f"no answer within {timeout:g} s (killed)")
    except OSError as exc:
        return ProbeOutcome(False, {}, f"could not start {sys.executable}: {exc}")
    info: dict[str, Any] = {}
    for line in reversed(proc.stdout.splitlines()):
        try:
            parsed = json.loads(line)
        except ValueError:
            continue
        if isinstance(parsed, dict):
            info = parsed
            break
    if proc.returncode < 0:
        return ProbeOutcome(False, info, f"the process crashed (signal {-proc.returncode})")
    if info.get("ok") is True and proc.returncode == 0:
        return ProbeOutcome(True, info, "")
    error = str(info.get("error") or "")
    if not error:
        lines = [s for s in proc.stderr.splitlines() if s.strip()]
        error = lines[-1].strip() if lines else f"exit status {proc.returncode}, no output"
    return ProbeOutcome(False, info, error)


# ---------------------------------------------------------------------- rendering


def _headless_backends() -> tuple[str, ...]:
    """The ``MUJOCO_GL`` values to try when the current one fails, on this platform."""
    if sys.platform.startswith("linux"):
        return ("egl", "osmesa")
    if sys.platform == "darwin":
        return ("cgl", "glfw")
    return ("glfw", "wgl") if sys.platform == "win32" else ("glfw",)


def check_rendering(*, timeout: float = DEFAULT_TIMEOUT) -> CheckResult:
    """Render a tiny model offscreen with the current ``MUJOCO_GL``, in a child process.

    When that fails, each other headless backend (``egl``, ``osmesa`` on Linux) is tried too, so
    the fix names one that renders here, or says what to install when none does.

    Parameters
    ----------
    timeout : float
        Seconds each probe may take.

    Returns
    -------
    CheckResult

    Raises
    ------
    InvalidInputError
        If ``timeout`` is not > 0.
    """
    check_positive(timeout, "timeout")
    current = os.environ.get("MUJOCO_GL", "").strip().lower()
    effective = current or "egl"  # clothfold.sim's default
    shown = f"MUJOCO_GL={current}" if current else "MUJOCO_GL unset (clothfold.sim uses egl)"
    outcome = run_probe("render", timeout=timeout)
    if outcome.ok:
        w, h = outcome.info.get("size", ["?", "?"])
        version = outcome.info.get("mujoco", "?")
        return CheckResult("rendering", True, f"{w}x{h} offscreen frame, mujoco {version}, {shown}")
    working = []
    for backend in _headless_backends():
        if backend == effective:
            continue
        other = run_probe(
            "render", env={"MUJOCO_GL": backend, "PYOPENGL_PLATFORM": None}, timeout=timeout
        )
        if other.ok:
            working.append(backend)
    tried = ", ".join(b for b in _headless_backends() if b != effective)
    if working:
        fix = f"export MUJOCO_GL={working[0]} (it renders here)"
        if os.environ.get("PYOPENGL_PLATFORM", working[0]) != working[0]:
            fix += " and unset PYOPENGL_PLATFORM"
    elif sys.platform.startswith("linux"):
        fix = (
            f"no headless backend renders here (tried {tried} too): install EGL (a GPU driver, "
            "or apt install libegl1) and set MUJOCO_GL=egl, or install OSMesa "
            "(apt install libosmesa6) and set MUJOCO_GL=osmesa"
        )
    else:
        fix = f"none of {tried} renders here either: set MUJOCO_GL to one your OpenGL supports"
    return CheckResult("rendering", False, f"{shown}: {outcome.error}", fix)


# ---------------------------------------------------------------------- packaged data


def check_mesh() -> CheckResult:
    """The packaged T-shirt mesh loads and its geodesic distances can be computed."""
    try:
        import numpy as np

        from .garment import load_tshirt_mesh, tshirt_mesh_path
        from .geodesic import mesh_geodesics

        mesh = load_tshirt_mesh()
        D = mesh_geodesics(mesh)
        if D.shape != (mesh.n_vertices, mesh.n_vertices) or not np.all(np.isfinite(D)):
            raise ValueError(f"geodesics of shape {D.shape} with non-finite entries")
        where = tshirt_mesh_path()
    except Exception as exc:
        return CheckResult(
            "mesh",
            False,
            f"the packaged T-shirt mesh does not load: {type(exc).__name__}: {exc}",
            "reinstall clothfold (the wheel ships clothfold/data/tshirt_mesh), or in a checkout "
            "rebuild it: clothfold build-mesh --out data/tshirt_mesh",
        )
    return CheckResult(
        "mesh", True, f"{mesh.n_vertices} vertices, {mesh.n_faces} faces, geodesics, from {where}"
    )


def check_scorer() -> CheckResult:
    """The default grasp scorer fits on the shipped grasp attempts."""
    try:
        from .grasping.scoring import default_scorer, grasp_data_path

        scorer = default_scorer()
        where = grasp_data_path()
        report = scorer.report_
    except Exception as exc:
        return CheckResult(
            "scorer",
            False,
            f"the default grasp scorer does not fit: {type(exc).__name__}: {exc}",
            "reinstall clothfold (the wheel ships clothfold/data/grasp_attempts.csv)",
        )
    extra = "" if report is None else f", {report.n_samples} attempts"
    return CheckResult("scorer", True, f"fitted on {where}{extra}")


def check_states(*, timeout: float = DEFAULT_TIMEOUT) -> CheckResult:
    """The packaged state library loads and matches this scene (in a child process).

    Parameters
    ----------
    timeout : float
        Seconds the probe may take.

    Returns
    -------
    CheckResult

    Raises
    ------
    InvalidInputError
        If ``timeout`` is not > 0.
    """
    check_positive(timeout, "timeout")
    # no GL is needed to load states: a broken GL setting must not fail this check too
    outcome = run_probe("states", env={"MUJOCO_GL": "disable"}, timeout=timeout)
    if outcome.ok:
        info = outcome.info
        return CheckResult(
            "states",
            True,
            f"{info.get('states')} saved states of scene {info.get('fingerprint')} "
            f"from {info.get('directory')}",
        )
    return CheckResult(
        "states",
        False,
        f"the state library does not load: {outcome.error}",
        "reinstall clothfold (the wheel ships clothfold/data/states); states saved from another "
        "scene are rebuilt with clothfold.sim.scenarios.build_state_library",
    )


# ---------------------------------------------------------------------- all of them


def run_checks(*, timeout: float = DEFAULT_TIMEOUT) -> list[CheckResult]:
    """Run every check, in the order of the module docstring.

    Parameters
    ----------
    timeout : float
        Seconds each child-process probe may take.

    Returns
    -------
    list of CheckResult

    Raises
    ------
    InvalidInputError
        If ``timeout`` is not > 0.
    """
    check_positive(timeout, "timeout")
    results = [check_clothfold()]
    try:
        declared = declared_requirements()
    except InvalidInputError as exc:
        results.append(CheckResult("requirements", False, str(exc), "pip install clothfold"))
    else:
        results.append(check_python(declared))
        results.extend(check_packages(declared))
    steps: list[Callable[[], CheckResult]] = [
        lambda: check_rendering(timeout=timeout),
        check_mesh,
        check_scorer,
        lambda: check_states(timeout=timeout),
    ]
    results.extend(step() for step in steps)
    return results


def format_report(results: Sequence[CheckResult]) -> str:
    """One line per check (``OK``/``FAIL``, the name, what was found, the fix), then a summary.

    Parameters
    ----------
    results : sequence of CheckResult
        From :func:`run_checks`.

    Returns
    -------
    str
        E.g. ``"OK    numpy: 2.4.6 (requires >=1.26)"`` /
        ``"FAIL  rendering: MUJOCO_GL=glfw: ...  -> fix: export MUJOCO_GL=egl ..."``, and a last
        line ``"all 13 checks passed"`` or ``"2 of 13 checks failed: rendering, states"``.

    Raises
    ------
    InvalidInputError
        If ``results`` is empty or holds anything but :class:`CheckResult`.
    """
    if isinstance(results, str | bytes) or not isinstance(results, Sequence) or not results:
        raise InvalidInputError("results: expected a non-empty sequence of CheckResult")
    lines = []
    for r in results:
        if not isinstance(r, CheckResult):
            raise InvalidInputError(f"results: expected CheckResult items, got {type(r).__name__}")
        line = f"{'OK' if r.ok else 'FAIL':<4}  {r.name}: {r.detail}"
        if not r.ok and r.fix:
            line += f"  -> fix: {r.fix}"
        lines.append(line)
    failed = [r.name for r in results if not r.ok]
    if failed:
        lines.append(f"{len(failed)} of {len(results)} checks failed: {', '.join(failed)}")
    else:
        lines.append(f"all {len(results)} checks passed")
    return "\n".join(lines)
