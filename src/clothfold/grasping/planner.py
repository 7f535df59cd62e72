"""Observation + grasp point → scored valid gripper poses, best first (paper Sec. VI-A..C).

:class:`CloudGraspPlanner` is the grasp planner the folding procedure plugs in
(:class:`clothfold.procedure.GraspPlanner`): it cuts the observed cloud at the fold lines around
the grasp point (Sec. VI-A), samples poses with the random trees and the box gripper (Sec. VI-B),
ranks them with the SVM score function and keeps those predicted to succeed at its operating
point (Sec. VI-C; the paper executes only those).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from clothfold._validation import check_positive
from clothfold.errors import InvalidInputError
from clothfold.interface import PoseLike
from clothfold.perception.segmentation import segment_by_fold_lines

from .gripper import GripperModel
from .sampling import SamplerOptions, sample_grasp_poses
from .scoring import GraspScorer

if TYPE_CHECKING:
    from clothfold.perception.scan import Observation

__all__ = ["CloudGraspPlanner", "PLANNER_OPENING_MARGIN"]

PLANNER_OPENING_MARGIN = 0.025
"""``opening_margin`` [m] of the planner's sampler: each pad 2.5 cm clear of the cloth it is to
close on, not the sampler's 5 mm (the opening is capped at the gripper's 9 cm). Fingers that brush
hanging cloth on the approach push it out of the jaw before the pads close (an extension: the
paper does not give the opening; measured on the loop's regrasps replayed from saved states,
``benchmarks/bench_grasp_states.py``, and on Table I, ``docs/procedure.md``)."""


@dataclass
class CloudGraspPlanner:
    """Observation + grasp point → scored valid poses, best first (paper Sec. VI-A..C).

    Parameters
    ----------
    scorer : GraspScorer, optional
        The SVM score function. Without one the sampler's own order is kept (a documented
        fallback; the paper always scored).
    gripper : GripperModel, optional
        Box model of the gripper; default :class:`GripperModel` ().
    radius : float
        Search radius of the segmentation around the grasp point [m].
    only_predicted_successes : bool
        Drop poses the scorer predicts to fail at its operating point (the paper executes only
        predicted successes).
    sampler_options : SamplerOptions
        Settings of :func:`~clothfold.grasping.sample_grasp_poses`; default its defaults with
        ``opening_margin=``:data:`PLANNER_OPENING_MARGIN`.
    """

    scorer: GraspScorer | None = None
    gripper: GripperModel | None = None
    radius: float = 0.15
    only_predicted_successes: bool = True
    sampler_options: SamplerOptions = field(
        default_factory=lambda: SamplerOptions(opening_margin=PLANNER_OPENING_MARGIN)
    )

    def __post_init__(self) -> None:
        if self.scorer is not None and not isinstance(self.scorer, GraspScorer):
            raise InvalidInputError(
                f"scorer: expected a GraspScorer or None, got {type(self.scorer).__name__}"
            )
        if self.gripper is not None and not isinstance(self.gripper, GripperModel):
            raise InvalidInputError(
                f"gripper: expected a GripperModel or None, got {type(self.gripper).__name__}"
            )
        check_positive(self.radius, "radius")
        if not isinstance(self.sampler_options, SamplerOptions):
            raise InvalidInputError(
                "sampler_options: expected a SamplerOptions, got "
                f"{type(self.sampler_options).__name__}"
            )

    def __call__(
        self, observation: Observation, grasp_point: NDArray[np.float64], rng: np.random.Generator
    ) -> list[PoseLike]:
        """Poses in the holding gripper's frame (the observation's), best first.

        Parameters
        ----------
        observation : Observation
            The cloud, its normals and the fold lines, holding gripper frame.
        grasp_point : (3,) ndarray of float
            The desired grasp point, same frame [m].
        rng : numpy.random.Generator
            Randomness of the sampler.

        Returns
        -------
        list of GraspPose
            Empty when the cloud near the point has fewer than 10 points or no pose is valid
            (or, with ``only_predicted_successes``, none is predicted to succeed).
        """
        obs = observation
        if len(obs.points) < 10:
            return []
        keep = segment_by_fold_lines(obs.points, grasp_point, obs.fold_lines, radius=self.radius)
        if np.count_nonzero(keep) < 10:
            return []
        pts, nrm = obs.points[keep], obs.normals[keep]
        search = sample_grasp_poses(
            pts, nrm, grasp_point, gripper=self.gripper, rng=rng, options=self.sampler_options
        )
        poses: list[PoseLike] = list(search.poses)
        if self.scorer is None or not poses:
            return poses
        scored = self.scorer.score_poses(pts, nrm, poses, gripper=self.gripper)
        if self.only_predicted_successes:
            scored = [
                p for p in scored if p.score is not None and p.score >= self.scorer.threshold_
            ]
        return list(scored)
