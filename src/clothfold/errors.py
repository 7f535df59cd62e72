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


class EpisodesFailed(ClothfoldError, RuntimeError):
    """Some episodes of a run raised; the others finished (and were handed to ``on_result``).

    Attributes
    ----------
    errors : dict of int to str
        The traceback text of each failed episode, by seed.
    """

    def __init__(self, errors: dict[int, str], finished: int) -> None:
        self.errors = dict(errors)
        self.finished = finished
        seeds = ", ".join(str(s) for s in sorted(errors))
        last = {s: t.strip().splitlines()[-1] for s, t in errors.items() if t.strip()}
        first = min(errors)
        super().__init__(
            f"{len(errors)} episode(s) failed (seeds {seeds}); {finished} finished and were kept. "
            f"Seed {first}: {last.get(first, '?')}"
        )
