"""What an episode of the folding procedure records: its steps and its outcome."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from clothfold.interface import Robot

__all__ = ["StepRecord", "EpisodeRecord", "StepRecorder", "jsonable"]


@dataclass
class StepRecord:
    """One step of an episode."""

    kind: str
    """"pickup", "scan", "estimate", "plan", "turn", "look", "grasp", "release", "verify",
    "fold"."""
    robot_time: float
    """Robot time the step took [s]."""
    wall_time: float
    """Compute wall time the step took [s]."""
    info: dict[str, Any] = field(default_factory=dict)


@dataclass
class EpisodeRecord:
    """Everything that happened in one episode."""

    success: bool = False
    """The shirt was folded after a positive verification."""
    reason: str = ""
    """Why the episode ended ("folded", "grasp budget exhausted", "robot fault: ...", ...)."""
    steps: list[StepRecord] = field(default_factory=list)
    grasps: int = 0
    """Grasps executed (pick-ups not counted, as the paper's Table I counts regrasps)."""
    failed_grasps: int = 0
    pickups: int = 0
    robot_time: float = 0.0
    wall_time: float = 0.0
    estimates: list[dict[str, Any]] = field(default_factory=list)
    """Held-vertex estimates: arm, vertex and, where the robot has ground truth, the true ones."""
    seed: int | None = None
    """The episode's seed, when run by :mod:`clothfold.experiments`."""
    fold_quality: dict[str, float] = field(default_factory=dict)
    """Coverage / IoU of the folded shirt against the ideal outline (simulator only)."""

    @property
    def failed_grasp_share(self) -> float:
        """Failed / executed grasps (0 when none were executed)."""
        return self.failed_grasps / self.grasps if self.grasps else 0.0

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly copy."""
        d = asdict(self)
        d["failed_grasp_share"] = self.failed_grasp_share
        out: dict[str, Any] = jsonable(d)
        return out


def jsonable(x: Any) -> Any:
    """``x`` with numpy arrays and scalars as lists and Python numbers, recursively.

    Dicts get string keys, tuples become lists.
    """
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


class StepRecorder:
    """Books the steps of one episode into its :class:`EpisodeRecord`.

    Parameters
    ----------
    robot : Robot
        Its :attr:`~clothfold.interface.Robot.time` is the robot time of the steps.
    record : EpisodeRecord
        The steps are appended to ``record.steps``.
    on_step : callable, optional
        Called with each :class:`StepRecord` as soon as it is booked.

    Examples
    --------
    >>> class Clock:
    ...     time = 0.0
    >>> rec = EpisodeRecord()
    >>> recorder = StepRecorder(Clock(), rec)
    >>> with recorder.step("scan", arm="left") as info:
    ...     info["n_views"] = 8
    >>> rec.steps[0].kind, rec.steps[0].info
    ('scan', {'arm': 'left', 'n_views': 8})
    """

    def __init__(
        self,
        robot: Robot,
        record: EpisodeRecord,
        on_step: Callable[[StepRecord], None] | None = None,
    ) -> None:
        self.robot = robot
        self.record = record
        self.on_step = on_step

    @contextmanager
    def step(self, kind: str, *, compute: bool = False, **info: Any) -> Iterator[dict[str, Any]]:
        """Time the body of a ``with`` block and book it as one step of kind ``kind``.

        Yields the step's ``info`` dict (first the keywords given here); the body adds to it.
        When the block ends the step is booked with the robot time and the wall time it took
        and handed to ``on_step``; a block left by an exception books nothing.

        Parameters
        ----------
        kind : str
            The step's kind (:attr:`StepRecord.kind`).
        compute : bool
            A computation that does not move the robot: its robot time is 0.
        **info
            The first entries of the step's ``info``.
        """
        t0 = self.robot.time
        w0 = time.perf_counter()
        yield info
        robot_time = 0.0 if compute else self.robot.time - t0
        step = StepRecord(kind, robot_time, time.perf_counter() - w0, jsonable(info))
        self.record.steps.append(step)
        if self.on_step is not None:
            self.on_step(step)
