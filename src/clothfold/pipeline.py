"""The default perception, estimation and grasp planning that the folding procedure plugs in.

These glue the pure algorithm modules into the three callables :class:`~clothfold.procedure.
FoldingProcedure` asks for, on any robot whose views follow :class:`clothfold.interface.View`:

* :class:`ScanPerceiver` — Sec. IV: markers detected in every view, located with depth and fused
  in the holding gripper's frame; the depth of the head-camera views registered into one cloud
  (voxel grid, outlier removal, normals from a least-squares plane, ref. [16]); fold lines found
  in the shadowed views and lifted to 3D on RANSAC tangent planes (Sec. VI-A).
* :class:`MarkerEstimator` — Sec. V: the maximum-likelihood held vertex.
* :class:`CloudGraspPlanner` — Sec. VI-A..C: cut the cloud at the folds around the grasp point,
  sample poses with the random tree and the box gripper, rank them with the SVM scorer and keep
  those predicted to succeed at its operating point (the paper executes only those).

:func:`build_procedure` assembles a ready :class:`~clothfold.procedure.FoldingProcedure`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validation import check_positive
from .errors import InvalidInputError
from .estimation import VertexEstimate, estimate_grasped_vertex
from .garment import TshirtMesh
from .geodesic import mesh_geodesics
from .grasping import GraspScorer, GripperModel, sample_grasp_poses
from .interface import Arm, PoseLike, Robot, View
from .perception import (
    depth_to_points,
    detect_fold_lines,
    detect_markers,
    estimate_normals,
    lift_fold_lines,
    markers_from_views,
    register_views,
    remove_outliers,
    segment_by_fold_lines,
)
from .policy import GreedyPolicy
from .procedure import FoldingProcedure, Observation, ProcedureConfig

__all__ = [
    "ScanPerceiver",
    "MarkerEstimator",
    "CloudGraspPlanner",
    "build_procedure",
    "views_for_arm",
]


def views_for_arm(views: Sequence[View], arm: Arm) -> list[View]:
    """The views with ``gripper_pose`` set to the TCP pose of ``arm``'s gripper.

    During a scan ``gripper_pose`` already is the holding gripper's; during verification both
    grippers hold and ``View.gripper_poses`` has each one's pose.
    """
    out = []
    for v in views:
        pose = v.gripper_poses.get(arm) if v.gripper_poses else None
        out.append(v if pose is None or v.arm == arm else replace(v, gripper_pose=pose, arm=arm))
    return out


def _inv(T: NDArray[np.float64]) -> NDArray[np.float64]:
    R, t = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ t
    return out


@dataclass
class ScanPerceiver:
    """Views of a scan → :class:`~clothfold.procedure.Observation` (paper Sec. IV, VI-A).

    Parameters
    ----------
    known_ids : (K,) array_like of int
        Marker ids printed on the shirt (``TshirtMesh.marker_ids``); others are ignored.
    dictionary : str
        ArUco dictionary of the shirt (``TshirtMesh.marker_dictionary``).
    voxel_size : float
        Voxel grid of the registered cloud [m].
    normal_radius : float
        Neighbourhood radius of the normal estimate [m].
    cloud_cameras : tuple of str
        Views from these cameras make the cloud (the head camera; forearm views are for markers).
    detect_folds : bool
        Detect fold lines in the views rendered with shadows (Sec. VI-A).
    max_range : float
        Depth beyond this is background [m].
    """

    known_ids: Any
    dictionary: str = "DICT_4X4_100"
    voxel_size: float = 0.006
    normal_radius: float = 0.02
    cloud_cameras: tuple[str, ...] = ("head",)
    detect_folds: bool = True
    max_range: float = 4.0

    def __post_init__(self) -> None:
        self.known_ids = np.asarray(self.known_ids, dtype=np.int64)
        check_positive(self.voxel_size, "voxel_size")
        check_positive(self.normal_radius, "normal_radius")

    def __call__(self, views: Sequence[View], arm: Arm) -> Observation:
        """Observation in the frame of ``arm``'s gripper (the first view's gripper pose)."""
        views = views_for_arm(views, arm)
        if not views:
            return Observation(np.zeros(0, np.int64), np.zeros((0, 3)), np.eye(4))
        t0 = time.perf_counter()
        info: dict[str, Any] = {}
        fused = markers_from_views(
            views,
            dictionary=self.dictionary,
            known_ids=self.known_ids,
            max_range=self.max_range,
            use_mask=True,
        )
        info["t_markers"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        cloud_views = [v for v in views if v.camera in self.cloud_cameras] or views
        cloud = register_views(cloud_views, max_range=self.max_range, voxel_size=self.voxel_size)
        points, viewpoints = cloud.points, cloud.viewpoints
        if len(points) >= 20:
            keep = remove_outliers(points)
            points, viewpoints = points[keep], viewpoints[keep]
        if len(points) >= 3:
            normals = estimate_normals(points, radius=self.normal_radius, viewpoints=viewpoints)
            ok = np.isfinite(normals).all(axis=1)  # isolated points have no normal
            points, normals = points[ok], normals[ok]
        else:
            points, normals = np.zeros((0, 3)), np.zeros((0, 3))
        info["t_cloud"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        lines = self._fold_lines(views) if self.detect_folds else np.zeros((0, 2, 3))
        info["t_folds"] = time.perf_counter() - t2
        info.update(n_points=len(points), n_fold_lines=len(lines), n_views=len(views))
        return Observation(
            marker_ids=fused.ids,
            marker_positions=fused.positions,
            gripper_pose=views[0].gripper_pose,
            points=points,
            normals=normals,
            fold_lines=lines,
            info=info,
        )

    def _fold_lines(self, views: Sequence[View]) -> NDArray[np.float64]:
        """3D fold lines of the shadowed views, each mapped into its view's gripper frame."""
        out = []
        for v in views:
            if not v.shadows:
                continue
            det = detect_markers(v.rgb, dictionary=self.dictionary, known_ids=self.known_ids)
            lines2d = detect_fold_lines(v.rgb, mask=v.mask, marker_corners=det.corners)
            if not lines2d:
                continue
            world = depth_to_points(v.depth, v.intrinsics, mask=v.mask, camera_pose=v.camera_pose)
            G_inv = _inv(np.asarray(v.gripper_pose))
            for ln in lift_fold_lines(lines2d, world, v, rng=0):
                a = G_inv[:3, :3] @ ln.a + G_inv[:3, 3]
                b = G_inv[:3, :3] @ ln.b
                out.append((a, b))
        return np.asarray(out, dtype=float).reshape(-1, 2, 3)


@dataclass
class MarkerEstimator:
    """Observation → maximum-likelihood held vertex (paper Sec. V), or None with too few markers.

    Parameters
    ----------
    mesh : TshirtMesh
    geodesics : (V, V) array
        Geodesic table of ``mesh``.
    min_markers : int
        Fewer markers than this give no estimate (the paper's tests use at least 4).
    """

    mesh: TshirtMesh
    geodesics: NDArray[np.floating]
    min_markers: int = 3

    def __call__(self, obs: Observation) -> VertexEstimate | None:
        """The estimate for the gripper at the origin of the observation's frame."""
        ids = np.asarray(obs.marker_ids, dtype=np.int64)
        if len(ids) < self.min_markers:
            return None
        verts = self.mesh.marker_vertex_array(ids)
        return estimate_grasped_vertex(
            obs.marker_positions, verts, np.zeros(3), self.geodesics[verts]
        )


@dataclass
class CloudGraspPlanner:
    """Observation + grasp point → scored valid poses, best first (paper Sec. VI-A..C).

    Parameters
    ----------
    scorer : GraspScorer, optional
        The SVM score function. Without one the sampler's own order is kept (a documented
        fallback; the paper always scored).
    gripper : GripperModel, optional
    radius : float
        Search radius of the segmentation around the grasp point [m].
    only_predicted_successes : bool
        Drop poses the scorer predicts to fail at its operating point (the paper executes only
        predicted successes).
    sampler_options : dict
        Passed to :func:`clothfold.grasping.sample_grasp_poses`.
    """

    scorer: GraspScorer | None = None
    gripper: GripperModel | None = None
    radius: float = 0.15
    only_predicted_successes: bool = True
    sampler_options: dict[str, Any] | None = None

    def __call__(
        self, obs: Observation, grasp_point: NDArray[np.float64], rng: np.random.Generator
    ) -> list[PoseLike]:
        """Poses in the holding gripper's frame (the observation's), best first."""
        if len(obs.points) < 10:
            return []
        keep = segment_by_fold_lines(obs.points, grasp_point, obs.fold_lines, radius=self.radius)
        if np.count_nonzero(keep) < 10:
            return []
        pts, nrm = obs.points[keep], obs.normals[keep]
        search = sample_grasp_poses(
            pts, nrm, grasp_point, gripper=self.gripper, rng=rng, **(self.sampler_options or {})
        )
        poses = list(search.poses)
        if self.scorer is None or not poses:
            return poses
        scored = self.scorer.score_poses(pts, nrm, poses, gripper=self.gripper)
        if self.only_predicted_successes:
            scored = [
                p for p in scored if p.score is not None and p.score >= self.scorer.threshold_
            ]
        return scored


def build_procedure(
    robot: Robot,
    mesh: TshirtMesh,
    *,
    geodesics: NDArray[np.floating] | None = None,
    scorer: GraspScorer | None = None,
    policy: Any = None,
    config: ProcedureConfig | None = None,
    perceiver: ScanPerceiver | None = None,
    planner: CloudGraspPlanner | None = None,
    truth: Any = None,
) -> FoldingProcedure:
    """A :class:`~clothfold.procedure.FoldingProcedure` with the default components.

    ``policy`` defaults to the paper's :class:`~clothfold.policy.GreedyPolicy`; ``truth``
    (e.g. ``SimRobot.truth``) is recorded for evaluation only.
    """
    if not isinstance(mesh, TshirtMesh):
        raise InvalidInputError(f"mesh: expected a TshirtMesh, got {type(mesh).__name__}")
    D = mesh_geodesics(mesh) if geodesics is None else np.asarray(geodesics)
    cfg = config or ProcedureConfig()
    return FoldingProcedure(
        robot,
        shoulders=mesh.shoulder_vertices,
        geodesics=D,
        marker_vertices=mesh.marker_vertices,
        perceive=perceiver or ScanPerceiver(mesh.marker_ids, dictionary=mesh.marker_dictionary),
        estimate=MarkerEstimator(mesh, D),
        plan=planner or CloudGraspPlanner(scorer=scorer),
        policy=policy or GreedyPolicy(near_tolerance=cfg.shoulder_tolerance),
        config=cfg,
        truth=truth,
    )
