"""Where clothfold's shipped data lives (the packaged mesh, the grasp attempts)."""

from __future__ import annotations

import importlib.resources
from pathlib import Path

__all__ = ["data_dirs"]


def data_dirs() -> list[Path]:
    """Candidate data directories, in lookup order.

    The wheel's package data ``clothfold/data`` first, then the repository's ``data/`` (editable
    install or source checkout). Neither needs to exist; callers check for their file.
    """
    dirs: list[Path] = []
    try:
        dirs.append(Path(str(importlib.resources.files("clothfold") / "data")))
    except (ModuleNotFoundError, TypeError):  # pragma: no cover - clothfold is importable here
        pass
    dirs.append(Path(__file__).resolve().parents[2] / "data")
    return dirs
