"""The examples in the docstrings of the pure modules run and give what they show."""

import doctest
import importlib
import pkgutil

import pytest

import clothfold

MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(clothfold.__path__, prefix="clothfold.")
    if not m.name.startswith("clothfold.sim")
)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert result.failed == 0


def test_modules_were_found():
    assert "clothfold.estimation" in MODULES and "clothfold.perception.folds" in MODULES
