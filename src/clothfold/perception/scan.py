"""A scan's views → one :class:`Observation` of the held shirt (paper Sec. IV, VI-A).

:class:`ScanPerceiver` is the perception the folding procedure plugs in
(:class:`clothfold.procedure.Perceiver`), on any robot whose views follow
:class:`clothfold.interface.View`: markers detected in every view (Sec. IV-A), located with depth
and fused in the holding gripper's frame (Sec. IV-B); the depth of the head-camera views
registered into one cloud (voxel grid, outlier removal, normals from a least-squares plane, the
paper's ref. [16]); fold lines found in the shadowed views and lifted to 3D on RANSAC tangent
planes (Sec. VI-A).

Extensions of the paper, each stated where it is defined: ArUco parameters for markers printed
close together on curved cloth (:data:`CLOTH_MARKER_PARAMETERS`), one detection per printed id
(:func:`unique_detections`), fold detection on a print-colour-equalised grey image
(:mod:`clothfold.perception.print_colours`, :data:`CLOTH_FOLD_OPTIONS`) and, during verification,
each gripper's markers kept apart (:func:`markers_nearer_to_holder`). ``docs/procedure.md`` says
how these defaults were chosen.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any, TypedDict, Unpack

import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import (
    as_array,
    as_image,
    as_indices,
    as_vector,
    check_bool,
    check_positive,
)
from clothfold.errors import InvalidInputError
from clothfold.garment import MARKER_DICTIONARY, TshirtMesh
from clothfold.interface import Arm, View
from clothfold.transforms import invert

from .cloud import depth_to_points, estimate_normals, register_views, remove_outliers
from .folds import FoldLine2D, detect_fold_lines, lift_fold_lines
from .markers import (
    MarkerDetections,
    detect_markers,
    fuse_marker_observations,
    marker_corners_3d,
    marker_positions_3d,
)
from .print_colours import print_colours, print_grey_weights, weighted_grey

__all__ = [
    "Observation",
    "CLOTH_MARKER_PARAMETERS",
    "FoldDetectorOptions",
    "CLOTH_FOLD_OPTIONS",
    "ScanPerceiver",
    "ScanPerceiverOptions",
    "default_perceiver",
    "markers_nearer_to_holder",
    "unique_detections",
    "views_for_arm",
]


@dataclass(frozen=True, eq=False)
class Observation:
    """What one scan tells about the hanging shirt, in the holding gripper's frame."""

    marker_ids: NDArray[np.int64]
    """(K,) ids of the markers seen."""
    marker_positions: NDArray[np.float64]
    """(K, 3) fused marker positions, holding gripper frame [m]."""
    gripper_pose: NDArray[np.float64]
    """(4, 4) world pose of the holding gripper the frame refers to (at the end of the scan)."""
    points: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    """(N, 3) registered cloth points, holding gripper frame [m]."""
    normals: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    """(N, 3) unit normals of ``points``."""
    fold_lines: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2, 3)))
    """(L, 2, 3) 3D fold lines ``(a_j, b_j)``, holding gripper frame."""
    info: dict[str, Any] = field(default_factory=dict)
    """Timings and counts of the perception steps."""
    marker_corners: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 4, 3)))
    """(K, 4, 3) fused corners of each marker's square, holding gripper frame [m], OpenCV order
    (:func:`~clothfold.perception.marker_corners_3d`; an extension: the marker's orientation);
    NaN rows where unknown; empty (0, 4, 3) when the perceiver does not measure them."""


def views_for_arm(views: Sequence[View], arm: Arm) -> list[View]:
    """The views read in the frame of ``arm``'s gripper (``View.arm`` set to ``arm``).

    During a scan ``View.gripper_pose`` already is the holding gripper's; during verification both
    grippers hold and ``View.gripper_poses`` has each one's pose. Views without a pose for ``arm``
    are returned unchanged.
    """
    out = []
    for v in views:
        has_pose = arm in v.gripper_poses
        out.append(v if not has_pose or v.arm == arm else replace(v, arm=arm))
    return out


def markers_nearer_to_holder(obs: Observation, other_gripper_pose: ArrayLike) -> Observation:
    """The observation with only the markers nearer to its gripper than to the other gripper.

    Verification (Sec. III-B step 7) sees the shirt hanging from both grippers. The Sec. V
    likelihood models a marker's distance to *the* gripper by the geodesic distance along cloth
    hanging from it, which holds for the markers that hang from this gripper and not for those
    hanging from the other one (their distance to this gripper is much shorter than the
    geodesic). So each gripper's estimate keeps the markers on its side. An extension; the paper
    does not say how it estimated the two held points.

    Parameters
    ----------
    obs : Observation
        In the frame of this gripper (``obs.gripper_pose`` is its world pose).
    other_gripper_pose : (4, 4) array_like
        World pose of the other holding gripper.

    Returns
    -------
    Observation
        ``obs`` with the kept markers; ``info["markers_other_side"]`` counts the dropped ones.
    """
    T_world_other = as_array(other_gripper_pose, "other_gripper_pose", (4, 4))
    T_world_gripper = as_array(obs.gripper_pose, "obs.gripper_pose", (4, 4))
    T_gripper_world = invert(T_world_gripper)
    # the other gripper in this gripper's frame
    other = T_gripper_world[:3, :3] @ T_world_other[:3, 3] + T_gripper_world[:3, 3]
    X = np.asarray(obs.marker_positions, dtype=float).reshape(-1, 3)
    near = np.linalg.norm(X, axis=1) <= np.linalg.norm(X - other, axis=1)
    info = {**obs.info, "markers_other_side": int(np.count_nonzero(~near))}
    corners = np.asarray(obs.marker_corners, dtype=float)
    return replace(
        obs,
        marker_ids=np.asarray(obs.marker_ids)[near],
        marker_positions=X[near],
        marker_corners=corners[near] if len(corners) == len(X) else corners,
        info=info,
    )


CLOTH_MARKER_PARAMETERS: dict[str, float] = {
    "minMarkerDistanceRate": 0.0,
    "minMarkerPerimeterRate": 0.05,
    "errorCorrectionRate": 1.0,
    "perspectiveRemovePixelPerCell": 8,
    "perspectiveRemoveIgnoredMarginPerCell": 0.2,
}
"""ArUco detector overrides for markers printed close together on curved cloth (Sec. IV-A).

OpenCV keeps only one of candidate quads closer than ``minMarkerDistanceRate`` of the perimeter,
before decoding: on the shirt's dense grid with quiet zones the contours of one marker at several
thresholds (and of its neighbours) compete, and when the kept one fails to decode the marker is
lost. Every candidate is decoded instead (rate 0) and :func:`unique_detections` keeps one per id.
Quads with a perimeter under 5 % of the image size (5 px sides at 640 px) are too small to
decode and only add wrong decodes. The full ``errorCorrectionRate`` recovers bits blurred by the
cloth's curvature; a finer, narrower bit sampling (8 px per cell, 20 % margin) reads bent markers.
The price is an occasional wrong decode, which the estimator's consistency checks absorb
(:class:`clothfold.estimation.MarkerEstimator`). An extension of the paper; the measurement is in
``docs/perception.md``."""


@dataclass(frozen=True)
class FoldDetectorOptions:
    """Settings of :func:`~clothfold.perception.detect_fold_lines` (Sec. VI-A).

    The fields are that function's keyword arguments of the same names, with its defaults; see
    it for their meaning. Lengths and distances are in pixels.
    """

    sigma: float = 1.5
    min_response: float = 6.0
    min_length: float = 60.0
    marker_spacing: float | None = None
    mask_erosion: int | None = None
    marker_margin: float = 0.3
    hough_threshold: int = 12
    min_piece_length: float = 12.0
    max_piece_gap: float = 4.0
    max_gap: float = 80.0
    angle_tolerance: float = 3.0
    distance_tolerance: float = 3.0
    gap_period_tolerance: float = 0.3
    ray_origin: tuple[float, float] | None = None
    max_ray_offset: float | None = None
    max_lines: int | None = None

    @classmethod
    def from_mapping(cls, options: Mapping[str, Any], name: str = "options") -> FoldDetectorOptions:
        """The options of a mapping of keyword arguments; unknown keys are an error."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise InvalidInputError(
                f"{name}: expected keywords among {sorted(known)}, got unknown {unknown}"
            )
        return cls(**dict(options))

    def detect(
        self, image: ArrayLike, *, mask: ArrayLike | None = None, marker_corners: ArrayLike | None
    ) -> list[FoldLine2D]:
        """:func:`~clothfold.perception.detect_fold_lines` of ``image`` with these settings."""
        return detect_fold_lines(
            image,
            mask=mask,
            marker_corners=marker_corners,
            marker_spacing=self.marker_spacing,
            sigma=self.sigma,
            min_response=self.min_response,
            mask_erosion=self.mask_erosion,
            marker_margin=self.marker_margin,
            min_length=self.min_length,
            hough_threshold=self.hough_threshold,
            min_piece_length=self.min_piece_length,
            max_piece_gap=self.max_piece_gap,
            max_gap=self.max_gap,
            angle_tolerance=self.angle_tolerance,
            distance_tolerance=self.distance_tolerance,
            gap_period_tolerance=self.gap_period_tolerance,
            ray_origin=self.ray_origin,
            max_ray_offset=self.max_ray_offset,
            max_lines=self.max_lines,
        )


CLOTH_FOLD_OPTIONS = FoldDetectorOptions(sigma=2.0, min_response=2.0, min_length=40.0)
"""Fold-detector settings for MuJoCo's soft shadows, for 640x480 views.

A wider filter and a lower threshold than the detector's defaults, and shorter lines (the
hanging shirt is about 250 px tall in the head view). MuJoCo's soft shadow maps rarely draw the
thin dark shadow lines the paper's detector is made for, so most views have none; the lines
found run along the edges of overlapping layers. The lengths are in pixels: at 320x240 scale
``min_length`` down with the image."""


def unique_detections(det: MarkerDetections) -> NDArray[np.intp]:
    """Indices of ``det`` that leave one detection per id (Sec. IV-A; an extension).

    Each id is printed once on the shirt, so an id found more than once in a view is reduced to
    one detection, the largest quad, when the duplicates overlap (contours of the same marker at
    different thresholds: their centres within half the smallest side of each other), and
    dropped when they do not (at least one is a wrong decode).

    Parameters
    ----------
    det : MarkerDetections
        The detections of one view.

    Returns
    -------
    (M,) ndarray of intp
        Sorted indices into ``det``.
    """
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
    """Views of a scan → :class:`Observation` (paper Sec. IV, VI-A).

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
        ``cv2.aruco.DetectorParameters`` overrides (:func:`~clothfold.perception.detect_markers`);
        default :data:`CLOTH_MARKER_PARAMETERS`.
    marker_cameras : tuple of str, optional
        Only views from these cameras give markers (``None``: every view).
    min_count : int
        Markers seen in fewer views are dropped (:func:`~clothfold.perception.markers_from_views`).
    fold_options : FoldDetectorOptions or mapping, optional
        Settings of the fold detector (a mapping of its keyword arguments is converted);
        default :data:`CLOTH_FOLD_OPTIONS`; ``None``: the detector's defaults.
    fold_grey_weights : (3,) array_like of float, optional
        RGB weights of the grey image the fold detector sees
        (:func:`~clothfold.perception.print_colours.print_grey_weights`); ``None``: the
        detector's own grey conversion.
    split_markers : bool
        When the views show both grippers holding (verification), keep for each gripper only
        the markers nearer to it (:func:`markers_nearer_to_holder`; an extension).
    bent_markers : bool
        Also read markers bent on the cloth (:func:`~clothfold.perception.detect_markers` with
        ``bent=True``; an extension, default on; ``False``: ArUco alone).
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
    fold_options: FoldDetectorOptions | Mapping[str, Any] | None = CLOTH_FOLD_OPTIONS
    fold_grey_weights: Any = None
    split_markers: bool = True
    bent_markers: bool = True

    def __post_init__(self) -> None:
        self.known_ids = as_indices(np.ravel(np.asarray(self.known_ids)), "known_ids")
        check_positive(self.voxel_size, "voxel_size")
        check_positive(self.normal_radius, "normal_radius")
        check_positive(self.max_range, "max_range")
        m = self.min_count
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 1:
            raise InvalidInputError(f"min_count: expected an integer >= 1, got {m!r}")
        if self.marker_parameters is not None and not isinstance(self.marker_parameters, Mapping):
            raise InvalidInputError(
                "marker_parameters: expected a mapping or None, got "
                f"{type(self.marker_parameters).__name__}"
            )
        opts = self.fold_options
        if isinstance(opts, Mapping):
            self.fold_options = FoldDetectorOptions.from_mapping(opts, "fold_options")
        elif opts is not None and not isinstance(opts, FoldDetectorOptions):
            raise InvalidInputError(
                "fold_options: expected a mapping, a FoldDetectorOptions or None, got "
                f"{type(opts).__name__}"
            )
        if self.fold_grey_weights is not None:
            self.fold_grey_weights = as_vector(self.fold_grey_weights, "fold_grey_weights")
        self.split_markers = check_bool(self.split_markers, "split_markers")
        self.bent_markers = check_bool(self.bent_markers, "bent_markers")

    def detect(self, view: View) -> MarkerDetections:
        """The markers of one view, with this perceiver's dictionary, ids and parameters.

        An id found more than once in the view is reduced to one detection or dropped
        (:func:`unique_detections`).
        """
        det = detect_markers(
            view.rgb,
            dictionary=self.dictionary,
            known_ids=self.known_ids,
            parameters=self.marker_parameters,
            bent=self.bent_markers,
        )
        keep = unique_detections(det)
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
        """Observation in the frame of ``arm``'s gripper (the last view's gripper pose).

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
        ids, pos, valid, index, corners = [], [], [], [], []
        for i, v in enumerate(views):
            if not use[i]:
                continue
            det = dets[i] = self.detect(v)
            seen = (det, v.depth, v.intrinsics, v.camera_pose)
            mp = marker_positions_3d(*seen, max_range=self.max_range, mask=v.mask)
            corners.append(marker_corners_3d(*seen, max_range=self.max_range, mask=v.mask))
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
            corners=np.concatenate(corners) if corners else np.zeros((0, 4, 3)),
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
            marker_corners=fused.corners,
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
        detector = self.fold_options
        if not isinstance(detector, FoldDetectorOptions):  # None: the detector's defaults
            detector = FoldDetectorOptions()
        out, per_view = [], []
        for i, v in enumerate(views):
            if not v.shadows:
                per_view.append(-1)
                continue
            det = dets[i] if i in dets else self.detect(v)
            image = v.rgb
            if self.fold_grey_weights is not None:
                rgb = as_image(v.rgb, "view.rgb", channels=(3,))
                image = weighted_grey(rgb, self.fold_grey_weights)
            lines2d = detector.detect(image, mask=v.mask, marker_corners=det.corners)
            per_view.append(len(lines2d))
            if not lines2d:
                continue
            world = depth_to_points(v.depth, v.intrinsics, mask=v.mask, camera_pose=v.camera_pose)
            T_gripper_world = invert(v.gripper_pose)
            for ln in lift_fold_lines(lines2d, world, v, rng=0):
                a = T_gripper_world[:3, :3] @ ln.a + T_gripper_world[:3, 3]
                b = T_gripper_world[:3, :3] @ ln.b
                out.append((a, b))
        return np.asarray(out, dtype=float).reshape(-1, 2, 3), per_view


class ScanPerceiverOptions(TypedDict, total=False):
    """Keyword overrides of :func:`default_perceiver`: the fields of :class:`ScanPerceiver`."""

    dictionary: str
    voxel_size: float
    normal_radius: float
    cloud_cameras: tuple[str, ...]
    detect_folds: bool
    max_range: float
    marker_parameters: Mapping[str, Any] | None
    marker_cameras: tuple[str, ...] | None
    min_count: int
    fold_options: FoldDetectorOptions | Mapping[str, Any] | None
    fold_grey_weights: Any
    split_markers: bool
    bent_markers: bool


def default_perceiver(mesh: TshirtMesh, **options: Unpack[ScanPerceiverOptions]) -> ScanPerceiver:
    """The :class:`ScanPerceiver` that :func:`clothfold.build_procedure` uses for ``mesh``.

    Its markers are the mesh's (ids, dictionary); the fold detector sees the shading of the
    shirt's print colours (:func:`~clothfold.perception.print_colours.print_grey_weights` of the
    texture's :func:`~clothfold.perception.print_colours.print_colours`). ``options`` override
    any other field (:class:`ScanPerceiverOptions`).
    """
    if not isinstance(mesh, TshirtMesh):
        raise InvalidInputError(f"mesh: expected a TshirtMesh, got {type(mesh).__name__}")
    kw: dict[str, Any] = {
        "dictionary": mesh.marker_dictionary,
        "fold_grey_weights": print_grey_weights(print_colours(mesh.texture)),
    }
    kw.update(options)
    return ScanPerceiver(mesh.marker_ids, **kw)
