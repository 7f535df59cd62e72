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


# --- issue 18 -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("rng", "message"),
    [
        (-1, "rng: expected a seed >= 0, got -1"),
        (np.int64(-7), "rng: expected a seed >= 0, got -7"),
        (True, "rng: expected numpy.random.Generator, int or None, got bool"),
        (1.5, "rng: expected numpy.random.Generator, int or None, got float"),
    ],
)
def test_as_rng_rejects_negative_seeds_and_non_seeds(rng, message):
    from clothfold._validation import as_rng

    with pytest.raises(InvalidInputError, match=message):
        as_rng(rng)


def test_as_rng_accepts_seeds_generators_and_none():
    from clothfold._validation import as_rng

    g = np.random.default_rng(5)
    assert as_rng(g) is g
    assert as_rng(0).integers(1000) == np.random.default_rng(0).integers(1000)
    assert as_rng(np.uint8(3)).integers(1000) == np.random.default_rng(3).integers(1000)
    assert isinstance(as_rng(None), np.random.Generator)


def test_a_public_function_reports_a_negative_seed():
    from clothfold.estimation import simulate_hanging_markers

    D = np.abs(np.subtract.outer(np.arange(5), np.arange(5))) * 0.1
    with pytest.raises(InvalidInputError, match="rng: expected a seed >= 0, got -1"):
        simulate_hanging_markers(D, 2, [0, 4], rng=-1)


def test_as_image_squeezes_a_single_channel_axis():
    from clothfold._validation import as_image

    img = np.arange(12, dtype=np.uint8).reshape(3, 4, 1)
    out = as_image(img, "image")
    assert out.shape == (3, 4)
    np.testing.assert_array_equal(out, img[:, :, 0])
    with pytest.raises(
        InvalidInputError, match=r"rgb: expected shape \(H, W, 3\), got \(3, 4, 1\)"
    ):
        as_image(img, "rgb", channels=(3,))
