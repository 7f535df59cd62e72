"""Box model of a parallel-jaw gripper and vectorised point-in-box counts (paper Sec. VI-B).

The paper models the gripper by three collision boxes, one per finger and one for the palm, plus
a fourth box, the *space box* between the fingers that must contain cloud points. Everything is
expressed in the gripper frame of :mod:`clothfold.interface`:

* origin (TCP) at the midpoint between the two fingertips,
* ``x`` the approach axis (from the palm towards the fingertips),
* ``y`` the closing axis; the *left* finger lies at ``+y``, the *right* finger at ``-y``,
* ``z = x × y`` the finger-height axis.

The fingers extend from ``x = -finger_length`` to ``x = 0``; the palm box lies behind them
(``-finger_length - palm_depth <= x <= -finger_length``); the space box fills the gap between the
finger pads (``|y| <= opening / 2``) over the fingers' length and height.

Boxes are closed sets: a point on a face counts as inside (so a point on a finger pad counts for
both that finger and the space box).

Counting the points in every box for many poses at once (as GPG / GPD count points in their hand
model): crop the cloud with a :class:`scipy.spatial.cKDTree` ball query around each chunk of poses,
transform the crop into every pose frame of the chunk with one matrix product (``p_gripper =
R.T @ (p - t)`` for ``T_cloud_gripper = (R, t)``) and count with axis-aligned interval tests.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from clothfold._validation import (
    MAX_COORDINATE,
    as_array,
    as_int,
    as_points,
    as_rotation,
    as_transform,
    as_vector,
    check_nonnegative,
    check_positive,
)
from clothfold.errors import InvalidInputError
from clothfold.transforms import make_pose

__all__ = [
    "BOX_NAMES",
    "GripperModel",
    "GraspPose",
    "count_points_in_boxes",
]

BOX_NAMES: tuple[str, str, str, str] = ("left_finger", "right_finger", "palm", "space")
"""Order of the boxes in :meth:`GripperModel.box_arrays` and in the columns of box counts."""

COLLISION_BOXES: tuple[str, str, str] = ("left_finger", "right_finger", "palm")


@dataclass(frozen=True)
class GripperModel:
    """Dimensions of the box gripper model (paper Sec. VI-B), in metres.

    The defaults describe a PR2-like parallel-jaw gripper. They are the project-wide defaults that
    the MuJoCo gripper (:mod:`clothfold.sim`) is built from, so change them only together:

    * ``max_opening`` 0.09 m — the project's PR2-like opening (the PR2 gripper opens to roughly
      this; not checked against a data sheet). For comparison agile_grasp's
      ``HAND_OUTER_DIAMETER`` is 0.09 m (outer width) and GPD's ``max_aperture`` 0.085 m.
    * ``finger_length`` 0.045 m, ``finger_thickness`` 0.01 m, ``finger_height`` 0.02 m — project
      defaults of the order of GPG/GPD's ``hand_depth`` 0.06, ``finger_width`` 0.01 and
      ``hand_height`` 0.02; the length is shorter, as a PR2 fingertip pad.
    * ``palm_depth`` 0.04 m, ``palm_height`` 0.04 m — a coarse box for the palm (project choice,
      no published number).
    * ``palm_width`` — ``max_opening + 2 * finger_thickness`` when not given, so the palm covers
      both fingers at full opening.

    Parameters
    ----------
    max_opening, finger_length, finger_thickness, finger_height, palm_depth, palm_height : float
        Positive dimensions [m] (see above).
    palm_width : float or None
        Palm extent along the closing axis [m]; ``None`` means
        ``max_opening + 2 * finger_thickness``.
    """

    max_opening: float = 0.09
    finger_length: float = 0.045
    finger_thickness: float = 0.01
    finger_height: float = 0.02
    palm_depth: float = 0.04
    palm_height: float = 0.04
    palm_width: float | None = None

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "palm_width" and value is None:
                value = self.max_opening + 2.0 * self.finger_thickness
            object.__setattr__(self, f.name, check_positive(value, f"gripper.{f.name}"))

    @property
    def palm_width_m(self) -> float:
        """Palm width [m] as a float (``palm_width`` after defaulting)."""
        return float(self.palm_width if self.palm_width is not None else self.outer_width)

    @property
    def outer_width(self) -> float:
        """Width over both fingers at full opening, ``max_opening + 2 * finger_thickness`` [m]."""
        return self.max_opening + 2.0 * self.finger_thickness

    def check_opening(self, opening: ArrayLike, name: str = "opening") -> NDArray[np.float64]:
        """Validate openings: finite, in ``[0, max_opening]``; returns a float64 array."""
        o = as_array(opening, name)
        if o.size and (o.min() < 0 or o.max() > self.max_opening * (1 + 1e-9)):
            bad = o.min() if o.min() < 0 else o.max()
            raise InvalidInputError(
                f"{name}: expected values in [0, {self.max_opening}] m, got {float(bad)!r}"
            )
        return o

    def box_arrays(
        self, openings: ArrayLike | None = None, *, margin: float = 0.0
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Centres and half extents of the four boxes for one or many openings.

        Parameters
        ----------
        openings : (P,) array_like of float or float, optional
            Gripper openings [m]; default ``max_opening``.
        margin : float, optional
            Clearance added around the collision boxes [m] (``>= 0``): each finger grows
            outwards (away from the space box) and above and below, the palm sideways, above,
            below and at its back; the faces towards the space box and the fingertips stay put,
            so the space box is unchanged. :func:`~clothfold.grasping.sample_grasp_poses` ties
            it to the cloud's point spacing (an extension of Sec. VI-B: a sparse cloud leaves
            gaps a bare finger box fits through).

        Returns
        -------
        centres, half_extents : (P, 4, 3) ndarray of float64
            In the gripper frame, boxes in :data:`BOX_NAMES` order. A scalar opening gives P = 1.
        """
        o = self.check_opening(self.max_opening if openings is None else openings, "openings")
        m = check_nonnegative(margin, "margin")
        o = np.atleast_1d(o).reshape(-1)
        L, t, h = self.finger_length, self.finger_thickness, self.finger_height
        D = self.palm_depth
        P = o.shape[0]
        centres = np.zeros((P, 4, 3))
        half = np.zeros((P, 4, 3))
        centres[:, 0] = np.stack([np.full(P, -L / 2), o / 2 + (t + m) / 2, np.zeros(P)], axis=1)
        centres[:, 1] = centres[:, 0] * np.array([1.0, -1.0, 1.0])
        centres[:, 2] = [-L - (D + m) / 2, 0.0, 0.0]
        centres[:, 3] = [-L / 2, 0.0, 0.0]
        half[:, 0] = half[:, 1] = [L / 2, (t + m) / 2, h / 2 + m]
        half[:, 2] = [(D + m) / 2, self.palm_width_m / 2 + m, self.palm_height / 2 + m]
        half[:, 3] = np.stack([np.full(P, L / 2), o / 2, np.full(P, h / 2)], axis=1)
        return centres, half

    def boxes(
        self, opening: float | None = None
    ) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """The four boxes at one opening, in the gripper frame.

        Parameters
        ----------
        opening : float, optional
            Distance between the finger pads [m], in ``[0, max_opening]``; default ``max_opening``.

        Returns
        -------
        dict
            ``{"left_finger", "right_finger", "palm", "space"}`` → ``(centre (3,), half_extents
            (3,))`` [m].
        """
        if opening is not None and np.ndim(opening) != 0:
            raise InvalidInputError(f"opening: expected a scalar, got shape {np.shape(opening)}")
        c, h = self.box_arrays(opening)
        return {name: (c[0, i].copy(), h[0, i].copy()) for i, name in enumerate(BOX_NAMES)}

    def bounding_radius(self, center: ArrayLike | None = None, *, margin: float = 0.0) -> float:
        """Radius of a ball around ``center`` (gripper frame, default the TCP) holding every box.

        ``margin`` grows the collision boxes as in :meth:`box_arrays`.
        """
        ctr = np.zeros(3) if center is None else as_vector(center, "center")
        c, h = self.box_arrays(margin=margin)
        corners = np.abs(c[0] - ctr) + h[0]
        return float(np.linalg.norm(corners, axis=1).max())


def _readonly(a: NDArray[Any]) -> NDArray[Any]:
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class GraspPose:
    """A gripper pose for a grasp (paper Sec. VI-B); a :class:`clothfold.interface.PoseLike`.

    Parameters
    ----------
    position : (3,) array_like of float
        TCP position [m] (midpoint between the fingertips), in the frame of the cloud it was
        computed from (world unless said otherwise).
    rotation : (3, 3) array_like of float
        Columns: approach (x), closing (y) and finger-height (z) axes, same frame.
    opening : float
        Distance between the finger pads before closing [m].
    counts : mapping of str to int, optional
        Cloud points inside each box of :data:`BOX_NAMES` as found by the sampler.
    score : float, optional
        SVM decision value (Sec. VI-C) once scored; ``nan`` until then.
    heuristic : float, optional
        The sampler's ranking value (see :func:`clothfold.grasping.sample_grasp_poses`).
    tree : str, optional
        Which random tree produced it: ``"normal"`` (approach against the surface normal) or
        ``"border"`` (approach orthogonal to the normal); empty if not from the sampler.
    """

    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    opening: float
    counts: Mapping[str, int] = field(default_factory=dict)
    score: float = float("nan")
    heuristic: float = float("nan")
    tree: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _readonly(as_vector(self.position, "position")))
        object.__setattr__(self, "rotation", _readonly(as_rotation(self.rotation, "rotation")))
        object.__setattr__(self, "opening", check_nonnegative(self.opening, "opening"))
        if not isinstance(self.counts, Mapping):
            raise InvalidInputError(
                f"counts: expected a mapping of box name to int, got {type(self.counts).__name__}"
            )
        object.__setattr__(self, "counts", {str(k): int(v) for k, v in self.counts.items()})
        object.__setattr__(self, "score", float(self.score))
        object.__setattr__(self, "heuristic", float(self.heuristic))

    @classmethod
    def _computed(
        cls,
        position: NDArray[np.float64],
        rotation: NDArray[np.float64],
        opening: float,
        counts: dict[str, int],
        heuristic: float,
        tree: str,
        score: float = float("nan"),
    ) -> GraspPose:
        """A pose from values clothfold computed itself (finite, orthonormal): not re-checked.

        The sampler makes hundreds of poses per plan; validating each rotation again cost a
        tenth of a plan.
        """
        self = object.__new__(cls)
        values = {
            "position": _readonly(np.array(position, dtype=np.float64)),
            "rotation": _readonly(np.array(rotation, dtype=np.float64)),
            "opening": float(opening),
            "counts": counts,
            "score": float(score),
            "heuristic": float(heuristic),
            "tree": tree,
        }
        for k, v in values.items():
            object.__setattr__(self, k, v)
        return self

    @property
    def approach(self) -> NDArray[np.float64]:
        """(3,) approach axis (palm → fingertips)."""
        return self.rotation[:, 0]

    @property
    def closing(self) -> NDArray[np.float64]:
        """(3,) closing axis (right finger → left finger)."""
        return self.rotation[:, 1]

    @property
    def height_axis(self) -> NDArray[np.float64]:
        """(3,) finger-height axis, ``approach × closing``."""
        return self.rotation[:, 2]

    @property
    def collision_free(self) -> bool:
        """Whether the recorded counts have no point in a finger or the palm."""
        return all(self.counts.get(k, 0) == 0 for k in COLLISION_BOXES)

    def as_matrix(self) -> NDArray[np.float64]:
        """(4, 4) homogeneous TCP pose ``T_cloud_gripper`` (gripper frame → cloud frame)."""
        return make_pose(self.rotation, self.position)

    def transform(self, T: ArrayLike) -> GraspPose:
        """The same pose expressed in another frame: ``T`` maps this frame to the new one.

        Parameters
        ----------
        T : (4, 4) array_like of float
            ``T_new_cloud``, e.g. the holding gripper's pose ``T_world_holder`` to move a pose
            computed in that gripper's frame into the world frame.

        Returns
        -------
        GraspPose
            The pose ``T_new_cloud @ T_cloud_gripper``, other fields unchanged.
        """
        T_new_cloud = as_transform(T, "T")
        R, t = T_new_cloud[:3, :3], T_new_cloud[:3, 3]
        return dataclasses.replace(self, position=R @ self.position + t, rotation=R @ self.rotation)

    def with_score(self, score: float) -> GraspPose:
        """A copy with ``score`` set."""
        score = float(score)
        if type(self) is not GraspPose:  # a subclass: its own fields and checks
            return dataclasses.replace(self, score=score)
        return GraspPose._computed(
            self.position,
            self.rotation,
            self.opening,
            dict(self.counts),
            self.heuristic,
            self.tree,
            score=score,
        )


def _spatial_order(positions: NDArray[np.float64], cell: float) -> NDArray[np.int64]:
    """Order of ``positions`` along a Morton (Z-order) curve over cells of size ``cell``."""
    q = np.floor((positions - positions.min(axis=0)) / cell).astype(np.int64)
    q = np.clip(q, 0, 1023)
    code = np.zeros(positions.shape[0], dtype=np.int64)
    for b in range(10):
        for k in range(3):
            code |= ((q[:, k] >> b) & 1) << (3 * b + k)
    return np.argsort(code, kind="stable")


def _chunk_local_coordinates(
    points: NDArray[np.float64],
    tree: cKDTree,
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
    radius: float,
    chunk_size: int,
) -> Iterator[tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]]:
    """Yield ``(pose indices (Pc,), crop indices (M,), local (Pc, 3, M))`` chunk by chunk.

    ``local[p, k, m]`` is coordinate ``k`` of crop point ``m`` in the frame of pose ``sel[p]``.
    Poses are grouped along a space-filling curve so that each chunk is compact; its crop is one
    ball query around the chunk's mean position holding every box of every pose in it.
    """
    P = positions.shape[0]
    order = _spatial_order(positions, max(radius / 4, 1e-6)) if P > chunk_size else np.arange(P)
    for start in range(0, P, chunk_size):
        sel = order[start : start + chunk_size]
        pos = positions[sel]
        centre = pos.mean(axis=0)
        r = float(np.linalg.norm(pos - centre, axis=1).max()) + radius
        idx = np.asarray(tree.query_ball_point(centre, r), dtype=np.int64)
        idx.sort()
        yield sel, idx, _local_coordinates(points[idx], pos, rotations[sel])


def _local_coordinates(
    crop: NDArray[np.float64], positions: NDArray[np.float64], rotations: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(Pc, 3, M) coordinates of ``crop`` (M, 3) in each pose frame, by one matrix product."""
    Pc = positions.shape[0]
    Rt = np.ascontiguousarray(rotations.transpose(0, 2, 1)).reshape(Pc * 3, 3)
    # einsum: for a 3-long inner dimension several times faster than matmul's float64 path
    local = np.einsum("ik,km->im", Rt, np.ascontiguousarray(crop.T)).reshape(Pc, 3, -1)
    offset = np.einsum("pk,pkj->pj", positions, rotations)  # t · R[:, j]
    local -= offset[:, :, None]
    return local


def _count_local(
    local: NDArray[np.float64], centres: NDArray[np.float64], half: NDArray[np.float64]
) -> NDArray[np.int64]:
    """(Pc, B) counts of points (local (Pc, 3, M)) in boxes (Pc or 1, B, 3)."""
    Pc, _, M = local.shape
    B = centres.shape[1]
    out = np.zeros((Pc, B), dtype=np.int64)
    if M == 0:
        return out
    for b in range(B):
        inside = np.abs(local[:, 0] - centres[:, b, 0:1]) <= half[:, b, 0:1]
        inside &= np.abs(local[:, 1] - centres[:, b, 1:2]) <= half[:, b, 1:2]
        inside &= np.abs(local[:, 2] - centres[:, b, 2:3]) <= half[:, b, 2:3]
        out[:, b] = np.count_nonzero(inside, axis=1)
    return out


def _check_int(value: Any, name: str, minimum: int) -> int:
    """``as_int(value, name, min=minimum)``; kept for ``sampling.py`` until it imports as_int."""
    return as_int(value, name, min=minimum)


def _check_boxes(x: ArrayLike, name: str, P: int) -> NDArray[np.float64]:
    arr = as_array(x, name, max_abs=MAX_COORDINATE)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[0] not in (1, P) or arr.shape[1] < 1:
        raise InvalidInputError(
            f"{name}: expected shape ({P} or 1, B, 3) with B >= 1, got {tuple(arr.shape)}"
        )
    return arr


def count_points_in_boxes(
    points: ArrayLike,
    positions: ArrayLike,
    rotations: ArrayLike,
    centres: ArrayLike,
    half_extents: ArrayLike,
    *,
    tree: cKDTree | None = None,
    chunk_size: int = 64,
) -> NDArray[np.int64]:
    """Count the cloud points inside every box for many gripper poses at once (Sec. VI-B).

    Parameters
    ----------
    points : (N, 3) array_like of float
        Point cloud [m]. Like ``positions``, ``centres`` and ``half_extents``, within
        ``±MAX_COORDINATE`` (:data:`clothfold._validation.MAX_COORDINATE`, 1e6 m).
    positions : (P, 3) array_like of float
        TCP positions [m], same frame as ``points``.
    rotations : (P, 3, 3) array_like of float
        Gripper orientations (columns: approach, closing, finger-height axes).
    centres : (P or 1, B, 3) array_like of float
        Box centres in the gripper frame [m] (e.g. from :meth:`GripperModel.box_arrays`).
    half_extents : (P or 1, B, 3) array_like of float
        Box half extents [m], ``>= 0``, same layout.
    tree : scipy.spatial.cKDTree, optional
        A tree built on ``points`` (reuse it when counting repeatedly on one cloud).
    chunk_size : int, optional
        Poses transformed together (memory ~ ``chunk_size × crop × 24`` bytes).

    Returns
    -------
    (P, B) ndarray of int64
        Points inside each box (closed boxes: a point on a face counts).
    """
    pts = as_points(points, "points", max_abs=MAX_COORDINATE)
    pos = as_points(positions, "positions", min_len=0, max_abs=MAX_COORDINATE)
    P = pos.shape[0]
    rot = as_array(rotations, "rotations", (P, 3, 3))
    # entries beyond 1 are no rotation: refused before R^T R can overflow
    if P and np.abs(rot).max() > 2.0:
        raise InvalidInputError("rotations: expected rotation matrices (orthonormal, det +1)")
    if P and not np.allclose(np.einsum("pji,pjk->pik", rot, rot), np.eye(3), atol=1e-6):
        raise InvalidInputError("rotations: expected rotation matrices (orthonormal, det +1)")
    if P and np.any(np.linalg.det(rot) < 0):
        raise InvalidInputError("rotations: expected rotation matrices (orthonormal, det +1)")
    C = _check_boxes(centres, "centres", P)
    H = _check_boxes(half_extents, "half_extents", P)
    if C.shape[1] != H.shape[1]:
        raise InvalidInputError(
            f"half_extents: expected {C.shape[1]} boxes like centres, got {H.shape[1]}"
        )
    if np.any(H < 0):
        raise InvalidInputError("half_extents: expected values >= 0")
    chunk = as_int(chunk_size, "chunk_size", min=1)
    B = C.shape[1]
    if P == 0:
        return np.zeros((0, B), dtype=np.int64)
    if tree is None:
        tree = cKDTree(pts)
    elif not isinstance(tree, cKDTree) or tree.n != pts.shape[0]:
        raise InvalidInputError("tree: expected a scipy.spatial.cKDTree built on points")
    # Ball around the TCP holding every box of every pose: max corner distance.
    corners = np.linalg.norm(np.abs(C) + H, axis=2).max()
    C = np.broadcast_to(C, (P, B, 3))
    H = np.broadcast_to(H, (P, B, 3))
    out = np.zeros((P, B), dtype=np.int64)
    for sl, _idx, local in _chunk_local_coordinates(pts, tree, pos, rot, float(corners), chunk):
        out[sl] = _count_local(local, C[sl], H[sl])
    return out
