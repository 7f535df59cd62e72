"""Exceptions raised by clothfold."""

from __future__ import annotations

__all__ = ["ClothfoldError", "InvalidInputError", "SimulationError"]


class ClothfoldError(Exception):
    """Base class of every error that clothfold raises on purpose."""


class InvalidInputError(ClothfoldError, ValueError):
    """An argument has the wrong type, shape, dtype or value.

    The message names the argument, what was expected and what was given, e.g.
    ``points: expected shape (N, 3), got (10, 2)``.
    """


class SimulationError(ClothfoldError, RuntimeError):
    """The simulator reached an invalid state (NaN, blow-up, time limit)."""
