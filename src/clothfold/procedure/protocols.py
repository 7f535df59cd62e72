"""The seams of the folding procedure: what it asks of perception, estimation and planning.

Each is a :class:`typing.Protocol`; any callable with the signature fits. The defaults are
:class:`~clothfold.perception.ScanPerceiver`, :class:`~clothfold.estimation.MarkerEstimator` and
:class:`~clothfold.grasping.CloudGraspPlanner` (assembled by
:func:`~clothfold.procedure.build_procedure`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from clothfold.estimation import VertexEstimate
from clothfold.interface import Arm, PoseLike, View
from clothfold.perception.scan import Observation

__all__ = ["Perceiver", "HeldVertexEstimator", "GraspPlanner"]


class Perceiver(Protocol):
    """Turns the views of a scan into an :class:`Observation` (paper Sec. IV, VI-A)."""

    def __call__(self, views: Sequence[View], arm: Arm) -> Observation:
        """Observation in the frame of the gripper of ``arm``."""
        ...


class HeldVertexEstimator(Protocol):
    """Estimates the mesh vertex the observing gripper holds (paper Sec. V).

    The procedure calls ``estimate(obs, target_vertex=v)`` with ``v`` the vertex the holding
    gripper aimed at when it grasped the shirt, or ``None`` after a pick-up (nothing aimed at).
    An estimator may use ``v`` as a prior or ignore it. A plain function of the observation
    alone fits once wrapped::

        estimate = lambda obs, target_vertex=None: my_estimate(obs)
    """

    def __call__(self, obs: Observation, target_vertex: int | None = None) -> VertexEstimate | None:
        """The estimate (its ``vertex`` is the held vertex), or ``None`` with too few markers."""
        ...


class GraspPlanner(Protocol):
    """Valid, scored gripper poses near a point (paper Sec. VI-A..C), best first."""

    def __call__(
        self, observation: Observation, grasp_point: NDArray[np.float64], rng: np.random.Generator
    ) -> list[PoseLike]:
        """Poses in the holding gripper's frame, best first (may be empty)."""
        ...
