from __future__ import annotations

import numpy as np
import pytest

from clothfold._validation import as_int
from clothfold.errors import InvalidInputError


def test_as_int_returns_a_python_int_for_ints_and_numpy_integers():
    assert as_int(3, "n") == 3
    out = as_int(np.int32(4), "n", min=1, max=4)
    assert out == 4
    assert type(out) is int


@pytest.mark.parametrize(
    ("value", "kwargs", "message"),
    [
        (0, {"min": 1}, "n: expected an integer >= 1, got 0"),
        (np.int64(0), {"min": 1}, "n: expected an integer >= 1, got 0"),
        (4, {"min": 0, "max": 3}, r"n: expected an integer in \[0, 3\], got 4"),
        (5, {"max": 3}, "n: expected an integer <= 3, got 5"),
        (True, {"min": 1}, "n: expected an integer >= 1, got True"),
        (np.bool_(True), {}, "n: expected an integer, got np.True_"),
        (2.0, {"min": 1}, "n: expected an integer >= 1, got 2.0"),
        ("3", {}, "n: expected an integer, got '3'"),
        (None, {"min": 1}, "n: expected an integer >= 1, got None"),
    ],
)
def test_as_int_rejects_bools_floats_and_out_of_range_values(value, kwargs, message):
    with pytest.raises(InvalidInputError, match=message):
        as_int(value, "n", **kwargs)
