"""The folding procedure of the paper's Fig. 1 / Sec. III-B, over the robot protocol.

1. pick up the shirt at its highest point;
2. scan it (turn the holding gripper 360°, capture views);
3. estimate the held vertex from the markers (Sec. V);
4. rank the observed points greedily by geodesic distance to the shoulders (Sec. III-B step 4);
5. for each candidate point, best first: segment the cloud at the folds, sample gripper poses,
   score them, keep those the free arm can reach — turning the held shirt if that helps (step 6);
6. execute the best; on success the other gripper releases, unless the two grippers now believe to
   hold the two shoulders;
7. verify (both held vertices estimated while the shirt hangs between the grippers); on failure go
   back to scanning;
8. fold.

The procedure only decides; seeing, estimating and planning are pluggable (:class:`Perceiver`,
:class:`HeldVertexEstimator`, :class:`GraspPlanner`, a policy with a ``rank`` method), so it runs
on the simulator, on a real robot and on a scripted fake in the tests. Every step is recorded in
an :class:`EpisodeRecord`. :func:`build_procedure` assembles one with the default components.

Modules: :mod:`.config` (:class:`ProcedureConfig`), :mod:`.protocols` (the seams),
:mod:`.records` (:class:`StepRecord`, :class:`EpisodeRecord`, :class:`StepRecorder`),
:mod:`.reach` (:func:`first_reachable_pose`), :mod:`.loop` (:class:`FoldingProcedure`),
:mod:`.factory` (:func:`build_procedure`).

Extensions beyond the paper (stated here, as the paper leaves them open): a grasp budget and time
limits per episode; a rescan after a failed grasp (the failed approach may have moved the cloth);
a dropped shirt is picked up again; a robot fault ends the episode with its reason;
``ProcedureConfig.reobserve``, ``keep_shoulder`` and ``target_tolerance`` (``docs/procedure.md``).
"""

from __future__ import annotations

from clothfold.perception.scan import Observation

from .config import ProcedureConfig
from .factory import build_procedure
from .loop import EpisodeState, FoldingProcedure
from .protocols import GraspPlanner, HeldVertexEstimator, Perceiver
from .reach import WorldPose, first_reachable_pose, rotate_pose_about_z
from .records import EpisodeRecord, StepRecord, StepRecorder

__all__ = [
    "Observation",
    "Perceiver",
    "HeldVertexEstimator",
    "GraspPlanner",
    "ProcedureConfig",
    "StepRecord",
    "StepRecorder",
    "EpisodeRecord",
    "EpisodeState",
    "FoldingProcedure",
    "WorldPose",
    "build_procedure",
    "rotate_pose_about_z",
    "first_reachable_pose",
]
