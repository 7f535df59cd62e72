import json
import re
import sys
import tomllib
from pathlib import Path

import pytest

import clothfold
from clothfold import doctor
from clothfold.cli import main
from clothfold.doctor import (
    CheckResult,
    DeclaredRequirements,
    ProbeOutcome,
    check_packages,
    check_python,
    check_rendering,
    check_states,
    declared_requirements,
    format_report,
    run_checks,
    run_probe,
    version_satisfies,
)
from clothfold.errors import InvalidInputError

ROOT = Path(__file__).resolve().parents[1]
LINE = re.compile(r"^(OK  |FAIL)  [\w.-]+: .+$")


@pytest.mark.parametrize(
    ("version", "spec", "expected"),
    [
        ("4.1.0", ">=4.1,<4.2", True),
        ("4.1.7", ">=4.1,<4.2", True),
        ("4.2.0", ">=4.1,<4.2", False),
        ("4.0.1", ">=4.1,<4.2", False),
        ("5.1.0.95", ">=4.9", True),
        ("1.26", ">=1.26", True),
        ("1.25.2", ">=1.26", False),
        ("2.0.0rc1", ">=1.26", True),
        ("4.1.0+cu12", "==4.1", True),
        ("4.1.3", "==4.1.*", True),
        ("4.2", "==4.1.*", False),
        ("4.1.3", "!=4.1.*", False),
        ("1.4.2", "~=1.4", True),
        ("2.0", "~=1.4", False),
        ("3.11.7", ">3.11", True),
        ("3.11.0", ">3.11", False),
        ("3.10.0", "<=3.10", True),
        ("3.10.9", "<=3.10", False),
        ("0.1", "", True),
    ],
)
def test_version_satisfies_known_answers(version, spec, expected):
    assert version_satisfies(version, spec) is expected


def test_version_satisfies_refuses_what_it_cannot_read():
    with pytest.raises(InvalidInputError, match="version: expected a version"):
        version_satisfies("latest", ">=1")
    with pytest.raises(InvalidInputError, match="specifier: expected clauses"):
        version_satisfies("1.0", "at least 1")
    with pytest.raises(InvalidInputError, match="specifier: '~=' needs at least two"):
        version_satisfies("1.0", "~=1")
    with pytest.raises(InvalidInputError, match="version: expected a str"):
        version_satisfies(1.0, ">=1")


def test_declared_requirements_are_the_pyproject_ranges():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    declared = declared_requirements()
    assert declared.python == project["requires-python"]
    # the installed metadata's order is not pyproject's (a wheel may sort it): compare as sets
    names = {re.split(r"[<>=!~ ;\[]", d, maxsplit=1)[0].lower() for d in project["dependencies"]}
    assert set(declared.packages) == names
    assert set(declared.packages["mujoco"].split(",")) == {">=4.1", "<4.2"}  # any order
    assert len(declared.packages) == len(project["dependencies"])  # no extras
    for name in ("numpy", "scipy", "mujoco", "opencv-python-headless", "trimesh"):
        assert name in declared.packages
    assert {"potpourri3d", "scikit-learn"} <= set(declared.packages)


def _declared(**packages):
    return DeclaredRequirements(python=">=3.11", packages=packages, source="test")


def test_packages_in_range_pass_and_others_fail_with_a_pip_fix(monkeypatch):
    versions = {"numpy": "2.4.6", "mujoco": "4.2.0", "scipy": "1.10.1"}

    def fake_version(name):
        if name not in versions:
            raise doctor.importlib.metadata.PackageNotFoundError(name)
        return versions[name]

    monkeypatch.setattr(doctor.importlib.metadata, "version", fake_version)
    declared = _declared(numpy=">=1.26", mujoco=">=4.1,<4.2", scipy=">=1.11", trimesh=">=4.0")
    results = {r.name: r for r in check_packages(declared)}
    assert list(results) == ["numpy", "mujoco", "scipy", "trimesh"]
    assert results["numpy"].ok and results["numpy"].detail == "2.4.6 (requires >=1.26)"
    assert not results["mujoco"].ok
    assert results["mujoco"].detail == "4.2.0, but clothfold requires >=4.1,<4.2"
    assert results["mujoco"].fix == "pip install 'mujoco>=4.1,<4.2'"
    assert not results["scipy"].ok and results["scipy"].fix == "pip install 'scipy>=1.11'"
    assert not results["trimesh"].ok and results["trimesh"].detail.startswith("not installed")


def test_a_package_that_does_not_import_fails(monkeypatch):
    monkeypatch.setattr(doctor.importlib.metadata, "version", lambda name: "5.1.0")
    monkeypatch.setitem(sys.modules, "cv2", None)  # installed, but `import cv2` fails
    (result,) = check_packages(_declared(**{"opencv-python-headless": ">=4.9"}))
    assert not result.ok and "`import cv2` fails" in result.detail
    assert result.fix == "pip install --force-reinstall 'opencv-python-headless>=4.9'"


def test_opencv_from_another_distribution_counts(monkeypatch):
    def fake_version(name):
        if name != "opencv-python":
            raise doctor.importlib.metadata.PackageNotFoundError(name)
        return "4.10.0"

    monkeypatch.setattr(doctor.importlib.metadata, "version", fake_version)
    (result,) = check_packages(_declared(**{"opencv-python-headless": ">=4.9"}))
    assert result.ok and result.detail == "4.10.0 (as opencv-python) (requires >=4.9)"


def test_python_outside_the_range_fails(monkeypatch):
    assert check_python().ok
    monkeypatch.setattr(doctor.platform, "python_version", lambda: "3.10.4")
    result = check_python(_declared())
    assert not result.ok and "3.10.4" in result.detail and ">=3.11" in result.fix
    with pytest.raises(InvalidInputError, match="declared: expected DeclaredRequirements"):
        check_python({"python": ">=3.11"})


def test_a_crashing_probe_cannot_kill_the_doctor(monkeypatch):
    monkeypatch.setattr(
        doctor, "_probe_command", lambda probe: [sys.executable, "-c", "import os; os.abort()"]
    )
    outcome = run_probe("render", timeout=60)
    assert not outcome.ok and re.fullmatch(r"the process crashed \(signal \d+\)", outcome.error)


def test_a_hanging_probe_times_out(monkeypatch):
    monkeypatch.setattr(
        doctor,
        "_probe_command",
        lambda probe: [sys.executable, "-c", "import time; time.sleep(30)"],
    )
    outcome = run_probe("states", timeout=0.5)
    assert not outcome.ok and outcome.error == "no answer within 0.5 s (killed)"


def test_run_probe_validates_its_arguments():
    with pytest.raises(InvalidInputError, match="probe: expected 'render' or 'states'"):
        run_probe("gpu")
    with pytest.raises(InvalidInputError, match="timeout: expected a finite value > 0"):
        run_probe("render", timeout=0)


def _fake_probes(monkeypatch, renders):
    """run_probe that renders only with the MUJOCO_GL values in ``renders`` ("" = unset)."""
    calls = []

    def fake(probe, *, env=None, timeout=doctor.DEFAULT_TIMEOUT):
        gl = (env or {}).get("MUJOCO_GL", doctor.os.environ.get("MUJOCO_GL", ""))
        calls.append(gl)
        if gl in renders:
            return ProbeOutcome(True, {"size": [32, 32], "mujoco": "4.1.0", "ok": True}, "")
        return ProbeOutcome(False, {}, f"FatalError: no {gl or 'default'} context")

    monkeypatch.setattr(doctor, "run_probe", fake)
    return calls


def test_rendering_failure_names_the_backend_that_works(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    monkeypatch.setenv("PYOPENGL_PLATFORM", "glx")
    calls = _fake_probes(monkeypatch, renders={"osmesa"})
    result = check_rendering()
    assert calls == ["glfw", "egl", "osmesa"]
    assert not result.ok and result.detail == "MUJOCO_GL=glfw: FatalError: no glfw context"
    assert result.fix == "export MUJOCO_GL=osmesa (it renders here) and unset PYOPENGL_PLATFORM"


def test_rendering_failure_with_no_backend_says_what_to_install(monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    calls = _fake_probes(monkeypatch, renders=set())
    result = check_rendering()
    assert calls == ["", "osmesa"]  # unset means egl (clothfold.sim's default): tried once
    assert not result.ok and "MUJOCO_GL unset (clothfold.sim uses egl)" in result.detail
    assert "MUJOCO_GL=egl" in result.fix and "MUJOCO_GL=osmesa" in result.fix
    assert "libosmesa6" in result.fix


def test_rendering_passes_without_trying_others(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    calls = _fake_probes(monkeypatch, renders={"egl"})
    result = check_rendering()
    assert calls == ["egl"] and result.ok and result.fix == ""
    assert result.detail == "32x32 offscreen frame, mujoco 4.1.0, MUJOCO_GL=egl"


def test_rendering_probe_on_this_machine():
    result = check_rendering(timeout=300)
    if not result.ok:
        pytest.skip(f"no headless GL here: {result.detail}")
    assert result.detail.startswith("32x32 offscreen frame, mujoco ")


def test_a_bad_mujoco_gl_fails_the_probe_with_mujoco_s_message(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "no-such-backend")
    outcome = run_probe("render", timeout=300)
    assert not outcome.ok
    assert "invalid value for environment variable MUJOCO_GL: no-such-backend" in outcome.error


def test_the_packaged_state_library_loads_in_a_child_process(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "no-such-backend")  # the states probe needs no GL
    result = check_states(timeout=300)
    assert result.ok, result.detail
    index = json.loads((ROOT / "data" / "states" / "index.json").read_text())
    assert result.detail.startswith(f"{len(index['states'])} saved states of scene ")
    assert index["fingerprint"][:12] in result.detail


def test_format_report_gives_one_line_per_check_and_a_summary():
    results = [
        CheckResult("numpy", True, "2.4.6 (requires >=1.26)"),
        CheckResult("rendering", False, "MUJOCO_GL=glfw: no display", "export MUJOCO_GL=egl"),
    ]
    lines = format_report(results).splitlines()
    assert lines == [
        "OK    numpy: 2.4.6 (requires >=1.26)",
        "FAIL  rendering: MUJOCO_GL=glfw: no display  -> fix: export MUJOCO_GL=egl",
        "1 of 2 checks failed: rendering",
    ]
    assert format_report(results[:1]).splitlines()[-1] == "all 1 checks passed"
    with pytest.raises(InvalidInputError, match="results: expected a non-empty sequence"):
        format_report([])
    with pytest.raises(InvalidInputError, match="results: expected CheckResult items"):
        format_report(["OK numpy"])


def _fast_checks(monkeypatch, *, rendering_ok=True):
    """The child-process and fitting checks replaced by canned results (the rest run)."""
    rendering = CheckResult("rendering", True, "32x32 offscreen frame, MUJOCO_GL=egl")
    if not rendering_ok:
        rendering = CheckResult(
            "rendering", False, "MUJOCO_GL=glfw: no display", "export MUJOCO_GL=egl"
        )
    monkeypatch.setattr(doctor, "check_rendering", lambda *, timeout: rendering)
    monkeypatch.setattr(
        doctor, "check_states", lambda *, timeout: CheckResult("states", True, "10")
    )
    monkeypatch.setattr(doctor, "check_scorer", lambda: CheckResult("scorer", True, "fitted"))


def test_doctor_exits_0_when_every_check_passes(monkeypatch, capsys):
    _fast_checks(monkeypatch)
    assert main(["doctor"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert all(LINE.match(line) for line in lines[:-1]), lines
    names = [line.split(":")[0].split()[1] for line in lines[:-1]]
    assert names[:2] == ["clothfold", "python"]
    assert names[-4:] == ["rendering", "mesh", "scorer", "states"]
    assert {"mujoco", "scipy", "opencv-python-headless", "trimesh", "potpourri3d"} <= set(names)
    assert "scikit-learn" in names
    assert lines[-1] == f"all {len(names)} checks passed"
    assert f"clothfold: {clothfold.__version__} at " in lines[0]


def test_doctor_exits_1_and_prints_the_fix_when_a_check_fails(monkeypatch, capsys):
    _fast_checks(monkeypatch, rendering_ok=False)
    assert main(["doctor"]) == 1
    lines = capsys.readouterr().out.splitlines()
    failed = [line for line in lines if line.startswith("FAIL")]
    assert failed == ["FAIL  rendering: MUJOCO_GL=glfw: no display  -> fix: export MUJOCO_GL=egl"]
    assert re.fullmatch(r"1 of \d+ checks failed: rendering", lines[-1])


def test_doctor_json(monkeypatch, capsys):
    _fast_checks(monkeypatch, rendering_ok=False)
    assert main(["doctor", "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is False
    by_name = {c["name"]: c for c in report["checks"]}
    assert by_name["rendering"] == {
        "name": "rendering",
        "ok": False,
        "detail": "MUJOCO_GL=glfw: no display",
        "fix": "export MUJOCO_GL=egl",
    }
    assert by_name["mesh"]["ok"] is True and "525 vertices" in by_name["mesh"]["detail"]


def test_doctor_refuses_a_bad_timeout(capsys):
    assert main(["doctor", "--timeout", "0"]) == 2
    assert "timeout: expected a finite value > 0" in capsys.readouterr().err
    with pytest.raises(InvalidInputError, match="timeout"):
        run_checks(timeout=-1)


def test_the_probes_validate_their_arguments():
    pytest.importorskip("mujoco")
    from clothfold.sim import probe

    with pytest.raises(InvalidInputError, match="width: expected an integer >= 8, got 4"):
        probe.probe_rendering(width=4)
    with pytest.raises(InvalidInputError, match="height: expected an integer >= 8"):
        probe.probe_rendering(height=True)
    with pytest.raises(InvalidInputError, match=r"argv: expected one of \['render', 'states'\]"):
        probe.main(["gpu"])
