"""Input conversion and checking shared by every public function.

Each helper converts its argument with :func:`numpy.asarray`, checks it and returns the
converted array, or raises :class:`~clothfold.errors.InvalidInputError` whose message names
the argument, the expected shape or value and what it got::

    points: expected shape (N, 3), got (10, 2)

Shapes are written as tuples whose entries are ints (fixed size) or ``None`` (any size).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidInputError

__all__ = [
    "MAX_COORDINATE",
    "as_array",
    "as_points",
    "as_vector",
    "as_indices",
    "as_index",
    "as_int",
    "as_rotation",
    "as_transform",
    "as_image",
    "as_mask",
    "as_rng",
    "check_int",
    "check_bool",
    "check_real",
    "check_finite",
    "check_positive",
    "check_nonnegative",
    "check_same_length",
    "check_choice",
    "format_shape",
    "row_lengths",
]

_LETTERS = "NMKLPQRST"


MAX_COORDINATE = 1e6
"""Largest |coordinate| [m] of a point, position, fold line or box that the perception and grasping
functions accept (1000 km: beyond any scene, small enough that squared distances, cross products
and float32 copies of such coordinates cannot overflow). Larger values are refused with
:class:`~clothfold.errors.InvalidInputError` (``docs/conventions.md``)."""


def format_shape(shape: Sequence[int | None]) -> str:
    """Write an expected shape, naming free sizes ``N``, ``M``, ... in order."""
    parts = []
    free = iter(_LETTERS)
    for s in shape:
        parts.append(next(free) if s is None else str(s))
    if len(parts) == 1:
        return f"({parts[0]},)"
    return "(" + ", ".join(parts) + ")"


def _shape_matches(actual: tuple[int, ...], expected: Sequence[int | None]) -> bool:
    if len(actual) != len(expected):
        return False
    return all(e is None or a == e for a, e in zip(actual, expected, strict=True))


def as_array(
    x: ArrayLike,
    name: str,
    shape: Sequence[int | None] | None = None,
    *,
    dtype: Any = np.float64,
    finite: bool = True,
    min_len: int = 0,
    max_abs: float | None = None,
) -> NDArray[Any]:
    """Convert ``x`` to an array of ``dtype`` and check its shape and values.

    Parameters
    ----------
    x : array_like
        The argument.
    name : str
        The argument's name, used in the error message.
    shape : sequence of int or None, optional
        Expected shape; ``None`` entries accept any size.
    dtype : numpy dtype, optional
        Target dtype (default float64). Integer targets reject non-integral values.
    finite : bool, optional
        Reject NaN and infinity (floating targets only).
    min_len : int, optional
        Minimum size of the first axis.
    max_abs : float, optional
        Reject values whose absolute value exceeds this (checked after NaN / infinity), e.g.
        :data:`MAX_COORDINATE` for coordinates.
    """
    try:
        raw = np.asarray(x)
    except Exception as exc:  # ragged lists and such
        raise InvalidInputError(f"{name}: cannot be converted to an array ({exc})") from None
    if raw.dtype == object:
        raise InvalidInputError(f"{name}: expected a numeric array, got dtype object")
    target = np.dtype(dtype)
    if target.kind in "iu":
        if raw.dtype.kind == "b" or raw.dtype.kind not in "iuf":
            raise InvalidInputError(f"{name}: expected integer indices, got dtype {raw.dtype}")
        if raw.dtype.kind == "f":
            if raw.size and (not np.all(np.isfinite(raw)) or np.any(raw != np.round(raw))):
                raise InvalidInputError(
                    f"{name}: expected integer indices, got non-integral values"
                )
        if raw.size and raw.dtype.kind in "uf":  # values that the cast would wrap or garble
            info = np.iinfo(target)
            big = float(np.max(raw)) >= 2.0**63 if raw.dtype.kind == "u" else False
            if raw.dtype.kind == "f":
                big = float(np.max(np.abs(raw))) >= min(float(info.max), 2.0**63)
            if big:
                raise InvalidInputError(
                    f"{name}: expected integer indices, got values outside the {target} range"
                )
        arr = raw.astype(target)
    elif target.kind == "f":
        if raw.dtype.kind not in "iufb":
            raise InvalidInputError(f"{name}: expected a real-valued array, got dtype {raw.dtype}")
        arr = raw.astype(target, copy=False)
    else:
        arr = raw.astype(target, copy=False)
    if shape is not None and not _shape_matches(arr.shape, shape):
        raise InvalidInputError(
            f"{name}: expected shape {format_shape(shape)}, got {tuple(arr.shape)}"
        )
    if finite and arr.dtype.kind == "f" and arr.size and not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise InvalidInputError(f"{name}: contains {bad} NaN or infinite value(s)")
    if max_abs is not None and arr.size:
        with np.errstate(invalid="ignore"):  # NaN, where finite=False, is not "too large"
            too_big = np.abs(arr) > max_abs
        if np.any(too_big):
            worst = arr[too_big].flat[int(np.argmax(np.abs(arr[too_big])))]
            raise InvalidInputError(
                f"{name}: expected values in [-{max_abs:g}, {max_abs:g}], got {worst.item()!r}"
            )
    if min_len and (arr.ndim == 0 or arr.shape[0] < min_len):
        got = 0 if arr.ndim == 0 else arr.shape[0]
        raise InvalidInputError(f"{name}: expected at least {min_len} row(s), got {got}")
    return arr


def as_points(
    x: ArrayLike, name: str, *, dim: int = 3, min_len: int = 1, max_abs: float | None = None
) -> NDArray[np.float64]:
    """(N, dim) finite float64 array with at least ``min_len`` rows (values <= ``max_abs``)."""
    return as_array(x, name, (None, dim), min_len=min_len, max_abs=max_abs)


def as_vector(
    x: ArrayLike, name: str, size: int = 3, *, max_abs: float | None = None
) -> NDArray[np.float64]:
    """(size,) finite float64 vector (values <= ``max_abs`` when given)."""
    return as_array(x, name, (size,), max_abs=max_abs)


def as_indices(
    x: ArrayLike, name: str, upper: int | None = None, *, min_len: int = 0
) -> NDArray[np.int64]:
    """(N,) int64 array of indices in ``[0, upper)``."""
    arr = as_array(x, name, (None,), dtype=np.int64, min_len=min_len)
    if arr.size and arr.min() < 0:
        raise InvalidInputError(f"{name}: expected indices >= 0, got {int(arr.min())}")
    if upper is not None and arr.size and arr.max() >= upper:
        raise InvalidInputError(f"{name}: expected indices in [0, {upper}), got {int(arr.max())}")
    return arr


def as_index(x: Any, name: str, upper: int | None = None) -> int:
    """A single integer index in ``[0, upper)``."""
    if isinstance(x, bool | np.bool_):
        raise InvalidInputError(f"{name}: expected an integer index, got bool")
    arr = as_array(x, name, (), dtype=np.int64)
    return int(as_indices(arr.reshape(1), name, upper)[0])


def as_int(value: Any, name: str, *, min: int | None = None, max: int | None = None) -> int:
    """A Python ``int`` from an ``int`` or numpy integer in ``[min, max]`` (bounds optional).

    Booleans, floats (even integral ones) and strings are rejected; the message names the range,
    e.g. ``chunk_size: expected an integer >= 1, got 0`` or ``refine: expected an integer in
    [0, 3], got 4``.
    """
    if min is not None and max is not None:
        want = f"an integer in [{min}, {max}]"
    elif min is not None:
        want = f"an integer >= {min}"
    elif max is not None:
        want = f"an integer <= {max}"
    else:
        want = "an integer"
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise InvalidInputError(f"{name}: expected {want}, got {value!r}")
    if (min is not None and value < min) or (max is not None and value > max):
        raise InvalidInputError(f"{name}: expected {want}, got {int(value)}")
    return int(value)


def as_rotation(x: ArrayLike, name: str, *, atol: float = 1e-6) -> NDArray[np.float64]:
    """(3, 3) proper rotation matrix (orthonormal, determinant +1)."""
    R = as_array(x, name, (3, 3))
    # A rotation's entries are in [-1, 1]: larger ones are refused before R.T @ R can overflow.
    if (
        np.abs(R).max() > 2.0 + atol
        or not np.allclose(R.T @ R, np.eye(3), atol=atol)
        or np.linalg.det(R) < 0
    ):
        raise InvalidInputError(f"{name}: expected a rotation matrix (orthonormal, det +1)")
    return R


def as_transform(
    x: ArrayLike, name: str, *, max_translation: float | None = None
) -> NDArray[np.float64]:
    """(4, 4) homogeneous rigid transform (translation entries <= ``max_translation``)."""
    T = as_array(x, name, (4, 4))
    as_rotation(T[:3, :3], f"{name}[:3, :3]")
    if max_translation is not None:
        as_array(T[:3, 3], f"{name}[:3, 3]", max_abs=max_translation)
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
        raise InvalidInputError(f"{name}: expected last row (0, 0, 0, 1), got {T[3].tolist()}")
    return T


def as_image(x: ArrayLike, name: str, *, channels: Sequence[int] = (1, 3)) -> NDArray[np.uint8]:
    """(H, W) grey or (H, W, 3) RGB uint8 image (given ``channels``).

    Where a grey image is accepted, an (H, W, 1) image is one too and is returned as (H, W).
    """
    try:
        img = np.asarray(x)
    except Exception as exc:  # ragged lists and such
        raise InvalidInputError(f"{name}: cannot be converted to an array ({exc})") from None
    if img.dtype != np.uint8:
        raise InvalidInputError(f"{name}: expected dtype uint8, got {img.dtype}")
    if img.ndim == 3 and img.shape[2] == 1 and 1 in channels:
        img = img[:, :, 0]
    ok = (img.ndim == 2 and 1 in channels) or (img.ndim == 3 and img.shape[2] in channels)
    if not ok:
        want = " or ".join("(H, W)" if c == 1 else f"(H, W, {c})" for c in channels)
        raise InvalidInputError(f"{name}: expected shape {want}, got {tuple(img.shape)}")
    if img.shape[0] == 0 or img.shape[1] == 0:
        raise InvalidInputError(f"{name}: image is empty, shape {tuple(img.shape)}")
    return img


def as_mask(x: ArrayLike, name: str, shape: Sequence[int] | None = None) -> NDArray[np.bool_]:
    """Boolean mask, optionally of an exact shape."""
    try:
        m = np.asarray(x)
    except Exception as exc:  # ragged lists and such
        raise InvalidInputError(f"{name}: cannot be converted to an array ({exc})") from None
    if m.dtype != np.bool_:
        raise InvalidInputError(f"{name}: expected dtype bool, got {m.dtype}")
    if shape is not None and tuple(m.shape) != tuple(shape):
        raise InvalidInputError(f"{name}: expected shape {tuple(shape)}, got {tuple(m.shape)}")
    return m


def as_rng(rng: np.random.Generator | int | None, name: str = "rng") -> np.random.Generator:
    """``np.random.default_rng(rng)`` with a clear error for anything else.

    A seed is an integer >= 0 (not a bool); a ``Generator`` is returned as it is.
    """
    if isinstance(rng, bool | np.bool_) or (
        rng is not None and not isinstance(rng, np.random.Generator | int | np.integer)
    ):
        raise InvalidInputError(
            f"{name}: expected numpy.random.Generator, int or None, got {type(rng).__name__}"
        )
    if isinstance(rng, int | np.integer) and rng < 0:
        raise InvalidInputError(f"{name}: expected a seed >= 0, got {int(rng)}")
    return np.random.default_rng(rng)


def check_int(value: Any, name: str, minimum: int | None = None) -> int:
    """An integer (not a bool, not a float), at least ``minimum`` when given."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        low = "" if minimum is None else f" >= {minimum}"
        raise InvalidInputError(f"{name}: expected an integer{low}, got {value!r}")
    if minimum is not None and value < minimum:
        raise InvalidInputError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return int(value)


def check_bool(value: Any, name: str) -> bool:
    """A ``bool`` or ``numpy.bool_`` (not an int, a string or an array), as a Python ``bool``."""
    if not isinstance(value, bool | np.bool_):
        raise InvalidInputError(f"{name}: expected True or False, got {_short_repr(value)}")
    return bool(value)


def _short_repr(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_real(value: Any, name: str, want: str = "a real number") -> float:
    """A real number (int, float, numpy integer or floating scalar, or a 0-d array of one).

    Booleans, strings, complex numbers, ``None`` and arrays with more than one element are
    rejected; NaN and infinity are not (see :func:`check_finite`). An integer too large for a
    float becomes ``inf``.
    """
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value[()]
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        raise InvalidInputError(f"{name}: expected {want}, got {_short_repr(value)}")
    try:
        return float(value)
    except OverflowError:  # a Python int beyond the float range
        return float(np.inf) if value > 0 else float(-np.inf)


def check_finite(value: Any, name: str) -> float:
    """A finite real number (see :func:`check_real` for what counts as one)."""
    v = check_real(value, name, "a finite real number")
    if not np.isfinite(v):
        raise InvalidInputError(f"{name}: expected a finite real number, got {value!r}")
    return v


def check_positive(value: float, name: str) -> float:
    """A finite number > 0 (see :func:`check_real` for what counts as a number)."""
    v = check_real(value, name, "a finite value > 0")
    if not np.isfinite(v) or v <= 0:
        raise InvalidInputError(f"{name}: expected a finite value > 0, got {value!r}")
    return v


def check_nonnegative(value: float, name: str) -> float:
    """A finite number >= 0 (see :func:`check_real` for what counts as a number)."""
    v = check_real(value, name, "a finite value >= 0")
    if not np.isfinite(v) or v < 0:
        raise InvalidInputError(f"{name}: expected a finite value >= 0, got {value!r}")
    return v + 0.0  # -0.0 becomes 0.0 (numpy refuses a scale of -0.0)


def check_same_length(**arrays: Any) -> int:
    """All arguments have the same first-axis length; return it."""
    lengths = {k: len(v) for k, v in arrays.items()}
    if len(set(lengths.values())) > 1:
        desc = ", ".join(f"{k} has {n}" for k, n in lengths.items())
        raise InvalidInputError(f"mismatched lengths: {desc}")
    return next(iter(lengths.values())) if lengths else 0


def check_choice(value: Any, name: str, choices: Sequence[Any]) -> Any:
    """``value`` is one of ``choices`` (an array or other unhashable value never is)."""
    try:
        found = not isinstance(value, np.ndarray) and any(
            value is c or ((type(value) is type(c) or isinstance(value, type(c))) and value == c)
            for c in choices
        )
    except Exception:  # comparisons that fail or return something without a truth value
        found = False
    if not found:
        raise InvalidInputError(
            f"{name}: expected one of {list(choices)}, got {_short_repr(value)}"
        )
    return value


def row_lengths(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Euclidean lengths of the rows of a finite (N, k) array, without overflow.

    ``np.linalg.norm(x, axis=1)`` where that is finite (the same values); rows whose squares
    overflow (components beyond ~1e154) are scaled by their largest component first.
    """
    with np.errstate(over="ignore"):
        n = np.linalg.norm(x, axis=1)
    big = ~np.isfinite(n)
    if big.any():
        s = np.abs(x[big]).max(axis=1)
        n[big] = s * np.linalg.norm(x[big] / s[:, None], axis=1)
    return n
