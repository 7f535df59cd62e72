"""Shared pieces of the property-based tests (``tests/test_properties_*.py``).

Each test calls a public function with one argument replaced by an arbitrary value and checks
the contract of issue 18: the call either returns a documented result or raises
:class:`~clothfold.errors.InvalidInputError` whose message names the argument. Any other
exception (TypeError, a plain ValueError, IndexError, an OpenCV / scipy error, a warning turned
into an error by the pytest configuration, ...) fails the test.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from clothfold.errors import InvalidInputError

DTYPES = [
    np.bool_,
    np.int8,
    np.uint8,
    np.uint16,
    np.int32,
    np.int64,
    np.uint64,
    np.float16,
    np.float32,
    np.float64,
    np.complex128,
]
"""Numeric dtypes the array strategies draw from (strings and objects are drawn separately)."""

FLOATS = st.floats(allow_nan=True, allow_infinity=True)
"""Any float64: NaN, ±inf, huge, tiny, negative, -0.0."""

SPECIAL_FLOATS = st.sampled_from(
    [0.0, -0.0, -1.0, 1e-300, -1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf, 2.0**63]
)


def any_array(max_dims: int = 4, max_side: int = 4) -> st.SearchStrategy[np.ndarray]:
    """Arrays of any numeric dtype, rank 0..``max_dims`` (sizes 0..``max_side``)."""
    return st.sampled_from(DTYPES).flatmap(
        lambda dt: hnp.arrays(
            dt, hnp.array_shapes(min_dims=0, max_dims=max_dims, min_side=0, max_side=max_side)
        )
    )


def text_arrays() -> st.SearchStrategy[np.ndarray]:
    """Small string and object arrays."""
    return st.one_of(
        hnp.arrays(np.dtype("U3"), hnp.array_shapes(max_dims=2, max_side=3)),
        hnp.arrays(object, hnp.array_shapes(max_dims=2, max_side=3), elements=st.none()),
    )


def wrong_python() -> st.SearchStrategy[Any]:
    """Values of the wrong Python type: None, str, bool, complex, ragged lists, dicts, objects."""
    return st.one_of(
        st.none(),
        st.text(max_size=4),
        st.booleans(),
        st.complex_numbers(allow_nan=True, allow_infinity=True),
        st.lists(st.lists(st.integers(-3, 3), max_size=3), max_size=3),  # often ragged
        st.lists(st.one_of(st.none(), st.text(max_size=2), FLOATS), max_size=4),
        st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
        st.just(object()),
        st.just(b"\x00\x01"),
    )


def scalars() -> st.SearchStrategy[Any]:
    """Numbers of any kind: ints (huge and negative), floats (NaN, ±inf), numpy scalars."""
    return st.one_of(
        st.integers(-(2**70), 2**70),
        st.integers(-3, 3),
        FLOATS,
        SPECIAL_FLOATS,
        st.sampled_from([np.float32(np.nan), np.int64(-1), np.uint8(255), np.float16(1e4)]),
    )


def garbage() -> st.SearchStrategy[Any]:
    """Anything: wrong Python types, numbers, arrays of every dtype and rank."""
    return st.one_of(wrong_python(), scalars(), any_array(), text_arrays())


def like(value: Any, *, integer: bool = False) -> st.SearchStrategy[np.ndarray]:
    """Arrays of the shape of ``value`` with arbitrary values (NaN, inf, huge, negative)."""
    shape = np.shape(value)
    if integer:
        return hnp.arrays(np.int64, shape, elements=st.integers(-(2**40), 2**40))
    return hnp.arrays(np.float64, shape, elements=st.one_of(FLOATS, SPECIAL_FLOATS))


def perturbations(value: Any, *, integer: bool = False) -> st.SearchStrategy[Any]:
    """Garbage, plus arrays shaped like ``value`` holding arbitrary values."""
    return st.one_of(garbage(), like(value, integer=integer))


def check_call(
    fn: Callable[..., Any],
    args: Iterable[Any] = (),
    kwargs: Mapping[str, Any] | None = None,
    *,
    names: Iterable[str],
    check: Callable[[Any], None] | None = None,
) -> Any:
    """Call ``fn``; it must return (and pass ``check``) or raise InvalidInputError naming one of
    ``names`` (the perturbed argument, or one it is checked against).

    Returns the result, or None when the call was refused.
    """
    names = list(names)
    try:
        out = fn(*args, **(kwargs or {}))
    except InvalidInputError as exc:
        msg = str(exc)
        assert any(n in msg for n in names), f"message {msg!r} names none of {names}"
        return None
    if check is not None:
        check(out)
    return out


def finite_array(shape: tuple[int | None, ...] | None = None) -> Callable[[Any], None]:
    """A result check: an ndarray of float (of ``shape``, ``None`` = any size) without NaN/inf."""

    def _check(out: Any) -> None:
        assert isinstance(out, np.ndarray), type(out)
        if shape is not None:
            assert out.ndim == len(shape), out.shape
            for a, e in zip(out.shape, shape, strict=True):
                assert e is None or a == e, out.shape
        assert np.all(np.isfinite(out)), out

    return _check


@dataclass
class Case:
    """A public function, a valid baseline call, and how to judge perturbed calls."""

    fn: Any
    kwargs: dict[str, Any]
    check: Any = None
    related: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Per argument, the other argument names an error may name instead."""
    integer: tuple[str, ...] = ()
    """Arguments whose shape-like perturbations are integer arrays."""
    skip: tuple[str, ...] = ()
    """Arguments not perturbed."""


def run_case(case: Case, arg: str, data: Any) -> None:
    """Draw a perturbation of ``arg`` and check the call (the body of each property test)."""
    value = data.draw(perturbations(case.kwargs[arg], integer=arg in case.integer), label=arg)
    kwargs = {**case.kwargs, arg: value}
    check_call(case.fn, kwargs=kwargs, names=(arg, *case.related.get(arg, ())), check=case.check)
