"""Fixtures of the garment tests: the default mesh and a fine one, built once."""

import pytest

from clothfold.garment import TshirtMesh, build_tshirt_mesh


@pytest.fixture(scope="session")
def mesh() -> TshirtMesh:
    return build_tshirt_mesh()


@pytest.fixture(scope="session")
def fine() -> TshirtMesh:
    return build_tshirt_mesh("M", 0.02)
