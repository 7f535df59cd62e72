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

The defaults were measured on the simulator's scans (``benchmarks/bench_sim_perception.py``;
640x480 views, 8 scan stops, head and forearm cameras): cloth-tuned ArUco parameters
(:data:`CLOTH_MARKER_PARAMETERS`), fold detection on a print-colour-equalised grey image
(:func:`print_grey_weights`, :data:`CLOTH_FOLD_OPTIONS`) and a Sec. V noise model calibrated on
the simulated cloth with two consistency checks (:class:`MarkerEstimator`). Each is an extension
of the paper and says so where it is defined.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import (
    as_array,
    as_image,
    as_index,
    as_indices,
    as_vector,
    check_nonnegative,
    check_positive,
)
from .errors import InvalidInputError
from .estimation import (
    DEFAULT_TARGET_SIGMA,
    VertexEstimate,
    estimate_grasped_vertex,
    grasp_target_prior,
)
from .garment import MARKER_DICTIONARY, TshirtMesh
from .geodesic import mesh_geodesics
from .grasping import GraspScorer, GripperModel, default_scorer, sample_grasp_poses
from .interface import Arm, PoseLike, Robot, View
from .perception import (
    MarkerDetections,
    depth_to_points,
    detect_fold_lines,
    detect_markers,
    estimate_normals,
    fuse_marker_observations,
    lift_fold_lines,
    marker_positions_3d,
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
    "CLOTH_FOLD_OPTIONS",
    "SIM_SHRINK",
    "SIM_SIGMA0",
    "SIM_SIGMA_SLOPE",
    "CLOTH_MARKER_PARAMETERS",
    "build_procedure",
    "default_perceiver",
    "markers_nearer_to_holder",
    "print_colours",
    "print_grey_weights",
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


def markers_nearer_to_holder(obs: Observation, other_gripper_pose: ArrayLike) -> Observation:
    """The observation with only the markers nearer to its gripper than to the other gripper.

    Verification (Sec. III-B step 7) sees the shirt hanging from both grippers. The Sec. V
    likelihood models a marker's distance to *the* gripper by the geodesic distance along cloth
    hanging from it, which holds for the markers that hang from this gripper and not for those
    hanging from the other one (their distance to this gripper is much shorter than the
    geodesic). So each gripper's estimate keeps the markers on its side. Measured on the
    simulator (seed 11, both shoulders truly held, 28 markers seen): the right gripper's
    estimate moved from 8.0 to 3.0 cm from its shoulder with its 7 markers; the left one's
    stayed 11.2 cm from its shoulder with its 21 (3.6 cm from a held vertex: the held patch
    spans both layers around the shoulder, and the two-point hang makes the cloth between the
    grippers bunch, so distances look short). One case, not a benchmark. An extension; the
    paper does not say how it estimated the two held points.

    Parameters
    ----------
    obs : Observation
        In the frame of this gripper (``obs.gripper_pose`` is its world pose).
    other_gripper_pose : (4, 4) array_like
        World pose of the other holding gripper.
    """
    T = as_array(other_gripper_pose, "other_gripper_pose", (4, 4))
    G = as_array(obs.gripper_pose, "obs.gripper_pose", (4, 4))
    Gi = _inv(G)
    other = Gi[:3, :3] @ T[:3, 3] + Gi[:3, 3]  # the other gripper in this frame
    X = np.asarray(obs.marker_positions, dtype=float).reshape(-1, 3)
    near = np.linalg.norm(X, axis=1) <= np.linalg.norm(X - other, axis=1)
    info = {**obs.info, "markers_other_side": int(np.count_nonzero(~near))}
    return replace(
        obs,
        marker_ids=np.asarray(obs.marker_ids)[near],
        marker_positions=X[near],
        info=info,
    )


def _inv(T: NDArray[np.float64]) -> NDArray[np.float64]:
    R, t = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ t
    return out


CLOTH_MARKER_PARAMETERS: dict[str, Any] = {
    "minMarkerDistanceRate": 0.01,
    "errorCorrectionRate": 1.0,
    "perspectiveRemovePixelPerCell": 8,
    "perspectiveRemoveIgnoredMarginPerCell": 0.2,
}
"""ArUco detector overrides for markers printed close together on curved cloth (Sec. IV-A).

Measured on simulated scans (``benchmarks/bench_sim_perception.py``): OpenCV's default
``minMarkerDistanceRate`` (0.125 of the perimeter) discards neighbouring candidates of the
shirt's dense marker grid, the full ``errorCorrectionRate`` recovers bits blurred by the cloth's
curvature and a finer, narrower bit sampling (8 px per cell, 20 % margin) reads bent markers;
together they decode about 1.4x as many markers (six scans, 640x480, 8 stops: 661 instead of
460 detections, 35.5 instead of 28.5 fused markers per scan), of which ~5 % are wrong decodes
(31; none with OpenCV's defaults), which :class:`MarkerEstimator`'s checks absorb."""

CLOTH_FOLD_OPTIONS: dict[str, Any] = {"sigma": 2.0, "min_response": 2.0, "min_length": 40.0}
"""Fold-detector settings for MuJoCo's soft shadows (:func:`~clothfold.perception.
detect_fold_lines`), for 640x480 views: a wider filter and a lower threshold than the detector's
defaults, and shorter lines (the hanging shirt is ~250 px tall in the head view). On the
simulator's scans they find 0-2 lines in a shadowed view, along the edges of overlapping layers
(checked visually); MuJoCo's soft shadow maps rarely draw the thin dark shadow lines the paper's
detector is made for, so most views have none. The lengths are in pixels: at 320x240 scale
``min_length`` down with the image."""


def print_grey_weights(colours: Any) -> NDArray[np.float64]:
    """RGB weights of a grey image in which the given print colours are equally bright.

    The fold detector (Sec. VI-A) looks for thin dark shadow lines. A shirt printed with more
    than one light colour (the default texture has white marker borders on a light blue
    background, with thin blue lines between the markers) shows its print as such lines in an
    ordinary grey image. Shading scales a pixel's colour, so with weights ``w`` solving
    ``w · c_k = 255`` for every print colour ``c_k`` (least squares, minimum norm), the grey
    value ``rgb @ w`` is the shading alone on every print colour; black stays black.
    An extension: the paper's shirt needed no such step.

    Parameters
    ----------
    colours : (N, 3) array_like of float
        The light print colours, RGB in [0, 255] (black ink excluded), N >= 1.

    Returns
    -------
    (3,) ndarray of float64
        Weights for ``rgb @ w`` (RGB in [0, 255], result in grey levels).
    """
    C = as_array(colours, "colours", (None, 3), min_len=1)
    if (C < 0).any() or (C > 255).any():
        raise InvalidInputError(f"colours: expected RGB values in [0, 255], got {C.tolist()}")
    if (C.max(axis=1) < 1.0).any():
        raise InvalidInputError("colours: expected light print colours, got black")
    return np.linalg.pinv(C / 255.0) @ np.ones(len(C))


def print_colours(texture: Any, *, min_fraction: float = 0.01) -> NDArray[np.float64]:
    """The light colours of a printed texture: those covering ``min_fraction`` of it.

    Parameters
    ----------
    texture : (H, W, 3) array_like of uint8
        The shirt texture (``TshirtMesh.texture``).
    min_fraction : float
        Least share of the texels a colour must cover, in (0, 1).

    Returns
    -------
    (N, 3) ndarray of float64
        The colours (RGB [0, 255]) brighter than a quarter of white, most frequent first.
    """
    img = as_image(texture, "texture", channels=(3,))
    frac = check_positive(min_fraction, "min_fraction")
    if frac >= 1.0:
        raise InvalidInputError(f"min_fraction: expected a value in (0, 1), got {min_fraction!r}")
    flat = img.reshape(-1, 3).astype(np.int32)
    keys, counts = np.unique(
        (flat[:, 0] << 16) | (flat[:, 1] << 8) | flat[:, 2], return_counts=True
    )
    colours = np.stack([keys >> 16, (keys >> 8) & 255, keys & 255], axis=1)
    keep = (counts >= frac * counts.sum()) & (colours.astype(float) @ _LUMA >= 64.0)
    order = np.argsort(-counts[keep], kind="stable")
    return colours[keep][order].astype(np.float64)


_LUMA = np.array([0.299, 0.587, 0.114])


def _weighted_grey(rgb: NDArray[np.uint8], weights: NDArray[np.float64]) -> NDArray[np.uint8]:
    g = np.asarray(rgb, np.float32) @ np.asarray(weights, np.float32)
    return np.clip(g, 0.0, 255.0).astype(np.uint8)


def _unique_detections(det: MarkerDetections) -> NDArray[np.intp]:
    """Indices of ``det`` with one detection per id (see :meth:`ScanPerceiver.detect`)."""
    ids = det.ids
    if len(np.unique(ids)) == len(ids):
        return np.arange(len(ids))
    sides = det.side_lengths
    c = det.corners
    area = 0.5 * np.abs(
        (c[:, :, 0] * np.roll(c[:, :, 1], -1, axis=1)).sum(1)
        - (c[:, :, 1] * np.roll(c[:, :, 0], -1, axis=1)).sum(1)
    )
    keep = []
    for i in np.unique(ids):
        group = np.flatnonzero(ids == i)
        if len(group) > 1:
            spread = np.linalg.norm(det.centres[group] - det.centres[group].mean(axis=0), axis=1)
            if spread.max() > 0.5 * sides[group].min():
                continue  # far apart: ambiguous
        keep.append(int(group[np.argmax(area[group])]))
    return np.asarray(sorted(keep), dtype=np.intp)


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
    marker_parameters : mapping, optional
        ``cv2.aruco.DetectorParameters`` overrides (:func:`~clothfold.perception.detect_markers`).
    marker_cameras : tuple of str, optional
        Only views from these cameras give markers (``None``: every view).
    min_count : int
        Markers seen in fewer views are dropped (:func:`~clothfold.perception.markers_from_views`).
    fold_options : mapping, optional
        Keyword arguments of :func:`~clothfold.perception.detect_fold_lines`.
    fold_grey_weights : (3,) array_like of float, optional
        RGB weights of the grey image the fold detector sees (:func:`print_grey_weights`);
        ``None``: the detector's own grey conversion.
    split_markers : bool
        When the views show both grippers holding (verification), keep for each gripper only
        the markers nearer to it (:func:`markers_nearer_to_holder`; an extension).
    """

    known_ids: Any
    dictionary: str = MARKER_DICTIONARY
    voxel_size: float = 0.006
    normal_radius: float = 0.02
    cloud_cameras: tuple[str, ...] = ("head",)
    detect_folds: bool = True
    max_range: float = 4.0
    marker_parameters: Mapping[str, Any] | None = field(
        default_factory=lambda: dict(CLOTH_MARKER_PARAMETERS)
    )
    marker_cameras: tuple[str, ...] | None = None
    min_count: int = 1
    fold_options: Mapping[str, Any] | None = field(default_factory=lambda: dict(CLOTH_FOLD_OPTIONS))
    fold_grey_weights: Any = None
    split_markers: bool = True

    def __post_init__(self) -> None:
        self.known_ids = as_indices(np.ravel(np.asarray(self.known_ids)), "known_ids")
        check_positive(self.voxel_size, "voxel_size")
        check_positive(self.normal_radius, "normal_radius")
        check_positive(self.max_range, "max_range")
        m = self.min_count
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 1:
            raise InvalidInputError(f"min_count: expected an integer >= 1, got {m!r}")
        for name in ("marker_parameters", "fold_options"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, Mapping):
                raise InvalidInputError(
                    f"{name}: expected a mapping or None, got {type(value).__name__}"
                )
        if self.fold_grey_weights is not None:
            self.fold_grey_weights = as_vector(self.fold_grey_weights, "fold_grey_weights")

    def detect(self, view: View) -> MarkerDetections:
        """The markers of one view, with this perceiver's dictionary, ids and parameters.

        Each id is printed once, so an id found more than once in a view is reduced to one
        detection (the largest quad) when the duplicates overlap (contours of the same marker
        at different thresholds), and dropped when they do not (at least one is a wrong
        decode).
        """
        det = detect_markers(
            view.rgb,
            dictionary=self.dictionary,
            known_ids=self.known_ids,
            parameters=self.marker_parameters,
        )
        keep = _unique_detections(det)
        if len(keep) == len(det):
            return det
        return MarkerDetections(
            ids=det.ids[keep],
            corners=det.corners[keep],
            centres=det.centres[keep],
            rejected_ids=det.rejected_ids,
            rejected_corners=det.rejected_corners,
        )

    def __call__(self, views: Sequence[View], arm: Arm) -> Observation:
        """Observation in the frame of ``arm``'s gripper (the first view's gripper pose).

        ``info`` holds the timings (``t_markers``, ``t_cloud``, ``t_folds`` [s]), the counts
        (``n_points``, ``n_fold_lines``, ``n_views``) and, per view, ``markers_per_view``
        (detections) and ``fold_lines_per_view`` (2D lines; -1 for views without shadows).
        """
        views = views_for_arm(views, arm)
        if not views:
            return Observation(np.zeros(0, np.int64), np.zeros((0, 3)), np.eye(4))
        t0 = time.perf_counter()
        info: dict[str, Any] = {}
        use = [self.marker_cameras is None or v.camera in self.marker_cameras for v in views]
        dets: dict[int, MarkerDetections] = {}
        ids, pos, valid, index = [], [], [], []
        for i, v in enumerate(views):
            if not use[i]:
                continue
            det = dets[i] = self.detect(v)
            mp = marker_positions_3d(
                det,
                v.depth,
                v.intrinsics,
                v.camera_pose,
                max_range=self.max_range,
                mask=v.mask,
            )
            ids.append(det.ids)
            pos.append(mp.positions)
            valid.append(mp.valid)
            index.append(np.full(len(det), i, dtype=np.int64))
        fused = fuse_marker_observations(
            np.concatenate(ids) if ids else np.zeros(0, np.int64),
            np.concatenate(pos) if pos else np.zeros((0, 3)),
            np.stack([np.asarray(v.gripper_pose, dtype=float) for v in views]),
            view_index=np.concatenate(index) if index else np.zeros(0, np.int64),
            valid=np.concatenate(valid) if valid else np.zeros(0, bool),
            min_count=self.min_count,
        )
        info["markers_per_view"] = [len(dets[i]) if i in dets else -1 for i in range(len(views))]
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
        if self.detect_folds:
            lines, per_view = self._fold_lines(views, dets)
        else:
            lines, per_view = np.zeros((0, 2, 3)), [-1] * len(views)
        info["fold_lines_per_view"] = per_view
        info["t_folds"] = time.perf_counter() - t2
        info.update(n_points=len(points), n_fold_lines=len(lines), n_views=len(views))
        obs = Observation(
            marker_ids=fused.ids,
            marker_positions=fused.positions,
            gripper_pose=views[-1].gripper_pose,  # where the scan leaves the gripper
            points=points,
            normals=normals,
            fold_lines=lines,
            info=info,
        )
        others = [
            p for a, p in (views[-1].gripper_poses or {}).items() if a != arm and p is not None
        ]
        if self.split_markers and others:  # both grippers hold: verification
            obs = markers_nearer_to_holder(obs, others[0])
        return obs

    def _fold_lines(
        self, views: Sequence[View], dets: dict[int, MarkerDetections]
    ) -> tuple[NDArray[np.float64], list[int]]:
        """3D fold lines of the shadowed views, each mapped into its view's gripper frame."""
        out, per_view = [], []
        for i, v in enumerate(views):
            if not v.shadows:
                per_view.append(-1)
                continue
            det = dets[i] if i in dets else self.detect(v)
            image = v.rgb
            if self.fold_grey_weights is not None:
                image = _weighted_grey(
                    as_image(v.rgb, "view.rgb", channels=(3,)), self.fold_grey_weights
                )
            lines2d = detect_fold_lines(
                image, mask=v.mask, marker_corners=det.corners, **(self.fold_options or {})
            )
            per_view.append(len(lines2d))
            if not lines2d:
                continue
            world = depth_to_points(v.depth, v.intrinsics, mask=v.mask, camera_pose=v.camera_pose)
            G_inv = _inv(np.asarray(v.gripper_pose))
            for ln in lift_fold_lines(lines2d, world, v, rng=0):
                a = G_inv[:3, :3] @ ln.a + G_inv[:3, 3]
                b = G_inv[:3, :3] @ ln.b
                out.append((a, b))
        return np.asarray(out, dtype=float).reshape(-1, 2, 3), per_view


SIM_SIGMA0 = 0.01
"""``sigma0`` [m] of the Sec. V likelihood, measured on the simulated hanging shirt.

Calibration (``benchmarks/bench_sim_perception.py`` scans, seeds 1-3, default mesh): for every
marker, the residual ``‖x_i − x_g‖ − d_geod`` to the truly held vertices has a standard deviation
of 1.8 cm below 15 cm geodesic distance, 3.3 cm at 15-30 cm and 5.3 cm at 30-50 cm, i.e.
``σ(d) ≈ 0.01 + 0.1 d``; the Euclidean distance is on average 15 % shorter than the geodesic one
(the simulated cloth bends and bunches more than the paper's model, ``DEFAULT_*`` of
:mod:`clothfold.estimation`). With these values (and the rejection) the estimate hit a truly held
vertex on all scans of the benchmark with the default mesh; with the hanging-model values it
missed by one edge (4 cm) on two of three.
"""

SIM_SIGMA_SLOPE = 0.1
"""``sigma_slope`` [m/m], measured on the simulator (see :data:`SIM_SIGMA0`)."""

SIM_SHRINK = 0.15
"""``shrink``: mean relative shortening of the marker distance on the simulator (see
:data:`SIM_SIGMA0`)."""


@dataclass
class MarkerEstimator:
    """Observation → maximum-likelihood held vertex (paper Sec. V), or None with too few markers.

    Extension (trimmed maximum likelihood): after each estimate the marker with the largest
    normalised residual ``|‖x_i‖ − (1 − shrink) D[i, v*]| / σ_i`` is dropped and the estimate
    repeated while that residual exceeds ``max_residual``, at most ``max_rejected`` of the
    markers and never below ``min_markers``. A wrong decode or a marker located on the wrong
    layer otherwise pulls the least-squares estimate far off. Before that, markers that break
    the paper's own assumption of inextensible cloth are dropped (:meth:`consistent_markers`:
    two markers farther apart than their geodesic distance cannot both be right). The paper's
    plain estimate is ``max_residual=None, stretch_tolerance=None``.

    Parameters
    ----------
    mesh : TshirtMesh
    geodesics : (V, V) array
        Geodesic table of ``mesh`` [m].
    min_markers : int
        Fewer markers than this give no estimate (the paper's tests use at least 4).
    sigma0, sigma_slope, shrink : float
        Noise model of :func:`~clothfold.estimation.estimate_grasped_vertex` ([m], [m/m], -);
        default the simulator-calibrated :data:`SIM_SIGMA0`, :data:`SIM_SIGMA_SLOPE`,
        :data:`SIM_SHRINK` (the module's own defaults, ``clothfold.estimation.DEFAULT_*``,
        are those of the paper's idealised hanging model).
    max_residual : float or None
        Rejection threshold on the normalised residual (``None``: no rejection).
    max_rejected : float
        Largest fraction of the markers that may be rejected, in [0, 1) (both checks
        together).
    stretch_tolerance : float or None
        Slack [m] of the inextensibility check (``None``: no check).
    target_sigma : float or None
        Spread [m] of the prior around the vertex the holding gripper aimed at, when the caller
        passes ``target_vertex`` (:func:`~clothfold.estimation.grasp_target_prior`; an extension:
        maximum a posteriori). ``None`` ignores ``target_vertex`` (the paper's estimate).
    """

    mesh: TshirtMesh
    geodesics: NDArray[np.floating]
    min_markers: int = 4
    sigma0: float = SIM_SIGMA0
    sigma_slope: float = SIM_SIGMA_SLOPE
    shrink: float = SIM_SHRINK
    max_residual: float | None = 3.0
    max_rejected: float = 0.25
    stretch_tolerance: float | None = 0.03
    target_sigma: float | None = DEFAULT_TARGET_SIGMA

    def __post_init__(self) -> None:
        if not isinstance(self.mesh, TshirtMesh):
            raise InvalidInputError(f"mesh: expected a TshirtMesh, got {type(self.mesh).__name__}")
        n = len(self.mesh.vertices)
        D = np.asarray(self.geodesics)
        if D.shape != (n, n):
            raise InvalidInputError(
                f"geodesics: expected shape ({n}, {n}) (the mesh's table), got {D.shape}"
            )
        m = self.min_markers
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 1:
            raise InvalidInputError(f"min_markers: expected an integer >= 1, got {m!r}")
        check_positive(self.sigma0, "sigma0")
        check_nonnegative(self.sigma_slope, "sigma_slope")
        if not 0.0 <= float(self.shrink) < 1.0:
            raise InvalidInputError(f"shrink: expected a value in [0, 1), got {self.shrink!r}")
        if self.max_residual is not None:
            check_positive(self.max_residual, "max_residual")
        if self.stretch_tolerance is not None:
            check_nonnegative(self.stretch_tolerance, "stretch_tolerance")
        if self.target_sigma is not None:
            check_positive(self.target_sigma, "target_sigma")
        if not 0.0 <= float(self.max_rejected) < 1.0:
            raise InvalidInputError(
                f"max_rejected: expected a value in [0, 1), got {self.max_rejected!r}"
            )

    def consistent_markers(
        self, positions: NDArray[np.float64], vertices: NDArray[np.int64]
    ) -> NDArray[np.bool_]:
        """(K,) markers kept by the inextensibility check (see the class notes).

        Cloth bends but does not stretch: two markers are never farther apart than their
        geodesic distance (plus ``stretch_tolerance``). The marker with the most such
        violations is dropped until none is left, at most ``max_rejected`` of them.
        """
        keep = np.ones(len(vertices), bool)
        if self.stretch_tolerance is None or len(vertices) < 3:
            return keep
        E = np.linalg.norm(positions[:, None] - positions[None], axis=2)
        bad = E > self.geodesics[np.ix_(vertices, vertices)] + self.stretch_tolerance
        for _ in range(int(np.floor(self.max_rejected * len(vertices)))):
            counts = (bad & keep[None]).sum(axis=1) * keep
            worst = int(np.argmax(counts))
            if counts[worst] == 0:
                break
            keep[worst] = False
        return keep

    def __call__(self, obs: Observation, target_vertex: int | None = None) -> VertexEstimate | None:
        """The estimate for the gripper at the origin of the observation's frame.

        ``target_vertex`` is the vertex the holding gripper aimed at when it grasped (None after
        a pick-up or when unknown); see ``target_sigma``. ``n_markers`` of the result counts the
        markers kept after the rejection.
        """
        prior = None
        if target_vertex is not None and self.target_sigma is not None:
            v = as_index(target_vertex, "target_vertex", len(self.mesh.vertices))
            prior = grasp_target_prior(self.geodesics[v], self.target_sigma)
        ids = np.asarray(obs.marker_ids, dtype=np.int64).reshape(-1)
        X = np.asarray(obs.marker_positions, dtype=float).reshape(-1, 3)
        if len(X) != len(ids):
            raise InvalidInputError(
                f"obs.marker_positions: expected shape ({len(ids)}, 3), got {X.shape}"
            )
        known = np.isin(ids, np.asarray(self.mesh.marker_ids))
        ids, X = ids[known], X[known]
        if len(ids) < self.min_markers:
            return None
        verts = self.mesh.marker_vertex_array(ids)
        D = self.geodesics[verts]
        keep = self.consistent_markers(X, verts)
        if keep.sum() < self.min_markers:
            return None
        limit = int(np.floor(self.max_rejected * len(ids))) - int((~keep).sum())
        d_eukl = np.linalg.norm(X, axis=1)
        while True:
            est = estimate_grasped_vertex(
                X[keep],
                verts[keep],
                np.zeros(3),
                D[keep],
                sigma0=self.sigma0,
                sigma_slope=self.sigma_slope,
                shrink=self.shrink,
                prior_cost=prior,
            )
            if self.max_residual is None or limit <= 0 or keep.sum() <= self.min_markers:
                return est
            dg = D[:, est.vertex]
            r = np.abs(d_eukl - (1.0 - self.shrink) * dg) / (self.sigma0 + self.sigma_slope * dg)
            r[~keep] = -np.inf
            worst = int(np.argmax(r))
            if r[worst] <= self.max_residual:
                return est
            keep[worst] = False
            limit -= 1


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


def default_perceiver(mesh: TshirtMesh, **options: Any) -> ScanPerceiver:
    """The :class:`ScanPerceiver` that :func:`build_procedure` uses for ``mesh``.

    Its markers are the mesh's (ids, dictionary); the fold detector sees the shading of the
    shirt's print colours (:func:`print_grey_weights` of :func:`print_colours` of the texture).
    ``options`` override any field.
    """
    if not isinstance(mesh, TshirtMesh):
        raise InvalidInputError(f"mesh: expected a TshirtMesh, got {type(mesh).__name__}")
    kw: dict[str, Any] = {
        "dictionary": mesh.marker_dictionary,
        "fold_grey_weights": print_grey_weights(print_colours(mesh.texture)),
    }
    kw.update(options)
    return ScanPerceiver(mesh.marker_ids, **kw)


def build_procedure(
    robot: Robot,
    mesh: TshirtMesh,
    *,
    geodesics: NDArray[np.floating] | None = None,
    scorer: GraspScorer | str | None = "default",
    policy: Any = None,
    config: ProcedureConfig | None = None,
    perceiver: ScanPerceiver | None = None,
    planner: CloudGraspPlanner | None = None,
    truth: Any = None,
) -> FoldingProcedure:
    """A :class:`~clothfold.procedure.FoldingProcedure` with the default components.

    ``policy`` defaults to the paper's :class:`~clothfold.policy.GreedyPolicy`; ``truth``
    (e.g. ``SimRobot.truth``) is recorded for evaluation only. ``scorer`` is a fitted
    :class:`~clothfold.grasping.GraspScorer`, ``"default"`` (the default:
    :func:`~clothfold.grasping.default_scorer`, fitted on the shipped simulator grasps) or
    ``None`` (no scoring: the sampler's order, every valid pose kept). ``planner`` overrides it.
    """
    if not isinstance(mesh, TshirtMesh):
        raise InvalidInputError(f"mesh: expected a TshirtMesh, got {type(mesh).__name__}")
    if isinstance(scorer, str):
        if scorer != "default":
            raise InvalidInputError(
                f"scorer: expected a GraspScorer, 'default' or None, got {scorer!r}"
            )
        scorer = default_scorer() if planner is None else None
    elif scorer is not None and not isinstance(scorer, GraspScorer):
        raise InvalidInputError(
            f"scorer: expected a GraspScorer, 'default' or None, got {type(scorer).__name__}"
        )
    D = mesh_geodesics(mesh) if geodesics is None else np.asarray(geodesics)
    cfg = config or ProcedureConfig()
    return FoldingProcedure(
        robot,
        shoulders=mesh.shoulder_vertices,
        geodesics=D,
        marker_vertices=mesh.marker_vertices,
        perceive=perceiver or default_perceiver(mesh),
        estimate=MarkerEstimator(mesh, D),
        plan=planner or CloudGraspPlanner(scorer=scorer),
        policy=policy or GreedyPolicy(near_tolerance=cfg.shoulder_tolerance),
        config=cfg,
        truth=truth,
    )
