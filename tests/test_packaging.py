"""The packaging matches the code: one version source, the licence files, the citation."""

import importlib.metadata
import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import clothfold

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_the_version_has_one_source():
    project = PYPROJECT["project"]
    assert "version" not in project and "version" in project["dynamic"]
    source = ROOT / PYPROJECT["tool"]["hatch"]["version"]["path"]
    # the file hatchling reads (the tests may import an installed copy of it, not this one)
    assert source.is_file() and source.name == "__init__.py" and source.parent.name == "clothfold"
    # hatchling's default pattern reads exactly one assignment from that file
    found = re.findall(r"(?m)^__version__ *= *([\"'])v?(.+?)\1", source.read_text())
    assert [v for _, v in found] == [clothfold.__version__]
    texts = [p.read_text() for p in (ROOT / "src").rglob("*.py")]
    assert sum(f'"{clothfold.__version__}"' in t for t in texts) == 1
    assert not re.search(r"(?m)^version:", (ROOT / "CITATION.cff").read_text())


def test_clothfold_version_prints_the_package_version():
    env = {**os.environ, "PYTHONPATH": str(Path(clothfold.__file__).parents[1])}
    out = subprocess.run(
        [sys.executable, "-m", "clothfold.cli", "--version"],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    assert out.stdout.strip() == f"clothfold {clothfold.__version__}"


def test_the_installed_metadata_has_the_package_version():
    try:
        dist = importlib.metadata.distribution("clothfold")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("clothfold is not installed")
    origin = json.loads(dist.read_text("direct_url.json") or "{}")
    if origin.get("url") != ROOT.as_uri():
        pytest.skip(f"the installed clothfold is not this checkout ({origin.get('url')})")
    assert dist.version == clothfold.__version__


def test_the_licence_file_is_the_apache_2_text_and_ships():
    assert PYPROJECT["project"]["license"] == "Apache-2.0"
    assert PYPROJECT["project"]["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.split("\n")[1:3] == [
        " " * 33 + "Apache License",
        " " * 27 + "Version 2.0, January 2004",
    ]
    sections = re.findall(r"(?m)^   (\d)\. [A-Z]", text)
    assert sections == [str(i) for i in range(1, 10)]
    assert "END OF TERMS AND CONDITIONS" in text and len(text.split()) > 1500
    sdist = PYPROJECT["tool"]["hatch"]["build"]["targets"]["sdist"]["include"]
    assert {"LICENSE", "CITATION.cff", "data"} <= set(sdist)


def test_the_data_licence_note_lists_everything_in_data():
    note = (ROOT / "data" / "LICENSE.md").read_text()
    assert "Apache License 2.0" in note and "No third-party data" in note
    for entry in sorted((ROOT / "data").iterdir()):
        if entry.name == "LICENSE.md":
            continue
        shown = f"`{entry.name}/`" if entry.is_dir() else f"`{entry.name}`"
        assert shown in note, f"data/LICENSE.md does not say where {entry.name} comes from"


def test_the_citation_cites_the_paper_and_the_software():
    text = (ROOT / "CITATION.cff").read_text()
    assert text.count("cff-version: 1.2.0") == 1 and "\ntype: software\n" in text
    assert "\nlicense: Apache-2.0\n" in text
    paper = text.split("preferred-citation:", 1)[1]
    assert "type: conference-paper" in paper
    assert "title: Bimanual Robotic Cloth Manipulation for Laundry Folding" in paper
    names = re.findall(r"given-names: (.+)\n\s+family-names: (.+)\n", paper)
    assert names == [("Christian", "Bersch"), ("Benjamin", "Pitzer"), ("Sören", "Kammel")]
    assert "IEEE/RSJ International Conference on Intelligent Robots and Systems (IROS)" in paper
    for field in ("year: 2011", "start: 1413", "end: 1419"):
        assert f"  {field}\n" in paper


def test_the_classifiers_and_urls_are_declared():
    project = PYPROJECT["project"]
    classifiers = project["classifiers"]
    assert "Programming Language :: Python :: 3.11" in classifiers
    assert "Typing :: Typed" in classifiers and (ROOT / "src/clothfold/py.typed").is_file()
    assert not [c for c in classifiers if c.startswith("License ::")]  # PEP 639: the expression
    assert set(project["urls"]) == {"Homepage", "Documentation", "Repository", "Issues"}
    assert all(u.startswith("https://") for u in project["urls"].values())
