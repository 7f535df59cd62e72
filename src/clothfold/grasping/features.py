"""Geometric grasp features for the SVM score function (paper Sec. VI-C).

The paper computes the features from the positions and normals of the cloud points inside the
space box of the gripper model. :data:`FEATURE_NAMES` fixes their order:

``space_points``
    Total number of points in the space box.
``left_margin_points``, ``right_margin_points``
    Space-box points within ``margin`` of the left (``+y``) / right (``-y``) finger's pad, i.e.
    ``y >= opening/2 - margin`` / ``y <= -opening/2 + margin`` in the gripper frame. When
    ``opening < 2 * margin`` the two regions overlap and a point may count for both.
``left_normal_alignment``, ``right_normal_alignment``
    Mean dot product between the unit surface normals in that region and the direction from the
    space box towards the finger pad (``+y`` for the left finger, ``-y`` for the right one): a
    normal pointing at the pad scores +1. **Deviation:** estimated cloth normals are
    sign-ambiguous (both sides of a sheet are visible), so by default the absolute value
    ``|n · d|`` is averaged (range [0, 1]); ``signed_normals=True`` gives the paper's signed mean
    (range [-1, 1]) for consistently oriented normals. An empty region gives 0.
``palm_gap``
    Distance [m] along the approach axis from the fingertips (``x = 0``) to the space-box point
    closest to the palm, ``-min(x)`` over the space box, in ``[0, finger_length]``: how deep the
    cloth reaches into the gripper. 0 for an empty space box.
``opening``
    The opening width [m].

An extension (clothfold's, not the paper's), recorded beside the paper's features by the grasp
collection (:mod:`clothfold.sim.collect`) and not part of :data:`FEATURE_NAMES`:
:func:`pad_cover` — the share of the pad area (approach × finger height) under which the cloud
has points between the pads. The simulator's pinch holds when the cloth covers enough of the pad
area (``clothfold.sim.hands``); a grazed edge fills the space box with a few points deep inside
one corner, which the paper's counts do not tell from a pinch.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from clothfold._validation import (
    MAX_COORDINATE,
    as_array,
    as_int,
    as_points,
    check_bool,
    check_nonnegative,
    check_same_length,
    row_lengths,
)
from clothfold.errors import InvalidInputError
from clothfold.interface import PoseLike

from .gripper import GraspPose, GripperModel, _chunk_local_coordinates

__all__ = ["FEATURE_NAMES", "PAD_COVER_CELLS", "grasp_features", "pad_cover"]

FEATURE_NAMES: tuple[str, ...] = (
    "space_points",
    "left_margin_points",
    "right_margin_points",
    "left_normal_alignment",
    "right_normal_alignment",
    "palm_gap",
    "opening",
)
"""The grasp features in column order (paper Sec. VI-C; see the module docstring)."""


def _pose_arrays(
    poses: Sequence[PoseLike], gripper: GripperModel, name: str = "poses"
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Stack ``poses`` into positions (P, 3), rotations (P, 3, 3), openings (P,), validated."""
    if isinstance(poses, PoseLike | str | bytes) or not isinstance(poses, Sequence):
        raise InvalidInputError(f"{name}: expected a sequence of poses, got {type(poses).__name__}")
    P = len(poses)
    pos = np.zeros((P, 3))
    rot = np.zeros((P, 3, 3))
    opening = np.zeros(P)
    for i, p in enumerate(poses):
        # a GraspPose is a PoseLike; the Protocol check is slow (it inspects the attributes)
        if type(p) is not GraspPose and not isinstance(p, PoseLike):
            raise InvalidInputError(
                f"{name}[{i}]: expected a pose with position, rotation and opening, "
                f"got {type(p).__name__}"
            )
        try:
            pos[i] = np.asarray(p.position, dtype=np.float64)
            rot[i] = np.asarray(p.rotation, dtype=np.float64)
            opening[i] = float(p.opening)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"{name}[{i}]: malformed pose ({exc})") from None
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(rot)) and np.all(np.isfinite(opening))):
        raise InvalidInputError(f"{name}: contains NaN or infinite values")
    as_array(pos, f"{name} positions", max_abs=MAX_COORDINATE)
    if P and np.abs(rot).max() > 2.0:  # no rotation; R^T R could overflow
        raise InvalidInputError(f"{name}: rotations must be rotation matrices (orthonormal)")
    if P and not np.allclose(np.einsum("pji,pjk->pik", rot, rot), np.eye(3), atol=1e-6):
        raise InvalidInputError(f"{name}: rotations must be rotation matrices (orthonormal)")
    if P and np.any(np.linalg.det(rot) < 0):
        raise InvalidInputError(f"{name}: rotations must have determinant +1")
    gripper.check_opening(opening, f"{name}.opening")
    return pos, rot, opening


def _space_chunks(
    pts: NDArray[np.float64],
    tree: cKDTree | None,
    g: GripperModel,
    pos: NDArray[np.float64],
    rot: NDArray[np.float64],
    opening: NDArray[np.float64],
    chunk: int,
) -> Iterator[tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]]:
    """``(poses, crop, local (Pc, 3, M), in the space box (Pc, M))`` chunk by chunk."""
    if tree is None:
        tree = cKDTree(pts)
    elif not isinstance(tree, cKDTree) or tree.n != pts.shape[0]:
        raise InvalidInputError("tree: expected a scipy.spatial.cKDTree built on points")
    L, h = g.finger_length, g.finger_height
    radius = float(np.linalg.norm([L, g.max_opening / 2, h / 2]))
    for sl, idx, local in _chunk_local_coordinates(pts, tree, pos, rot, radius, chunk):
        x, y, z = local[:, 0], local[:, 1], local[:, 2]
        ho = (opening[sl] / 2)[:, None]
        yield sl, idx, local, (x >= -L) & (x <= 0.0) & (np.abs(y) <= ho) & (np.abs(z) <= h / 2)


def grasp_features(
    points: ArrayLike,
    normals: ArrayLike,
    poses: Sequence[PoseLike],
    *,
    gripper: GripperModel | None = None,
    margin: float = 0.01,
    signed_normals: bool = False,
    tree: cKDTree | None = None,
    chunk_size: int = 64,
) -> NDArray[np.float64]:
    """The paper's grasp features (Sec. VI-C) of many poses, vectorised.

    Parameters
    ----------
    points : (N, 3) array_like of float
        Point cloud [m] (the segmented cloth part the poses were sampled on), within
        ``±MAX_COORDINATE`` (:data:`clothfold._validation.MAX_COORDINATE`, 1e6 m).
    normals : (N, 3) array_like of float
        Non-zero surface normals of any finite length (normalised here).
    poses : sequence of PoseLike
        Gripper poses (``position``, ``rotation``, ``opening``) in the frame of ``points``,
        positions within ``±MAX_COORDINATE``; an empty sequence gives a (0, F) array.
    gripper : GripperModel, optional
        Box model; default :class:`~clothfold.grasping.GripperModel` ().
    margin : float
        Width of the region next to each finger pad [m].
    signed_normals : bool
        Average the signed dot products instead of their absolute values (see module docstring).
    tree : scipy.spatial.cKDTree, optional
        A tree built on ``points``.
    chunk_size : int
        Poses processed together.

    Returns
    -------
    (P, F) ndarray of float64
        Columns in :data:`FEATURE_NAMES` order.
    """
    pts = as_points(points, "points", max_abs=MAX_COORDINATE)
    nrm = as_points(normals, "normals")
    check_same_length(points=pts, normals=nrm)
    lengths = row_lengths(nrm)
    if np.any(lengths < 1e-12):
        raise InvalidInputError(
            f"normals: expected non-zero vectors, got {int(np.sum(lengths < 1e-12))} zero row(s)"
        )
    nrm = nrm / lengths[:, None]
    g = GripperModel() if gripper is None else gripper
    if not isinstance(g, GripperModel):
        raise InvalidInputError(f"gripper: expected a GripperModel, got {type(g).__name__}")
    m = check_nonnegative(margin, "margin")
    chunk = as_int(chunk_size, "chunk_size", min=1)
    signed_normals = check_bool(signed_normals, "signed_normals")
    pos, rot, opening = _pose_arrays(poses, g)
    P = pos.shape[0]
    out = np.zeros((P, len(FEATURE_NAMES)))
    if P == 0:
        return out
    for sl, idx, local, space in _space_chunks(pts, tree, g, pos, rot, opening, chunk):
        x, y = local[:, 0], local[:, 1]
        ho = (opening[sl] / 2)[:, None]
        left = space & (y >= ho - m)
        right = space & (y <= -ho + m)
        n_y = rot[sl, :, 1] @ nrm[idx].T  # (Pc, M) normal component along the closing axis
        d_left, d_right = (n_y, -n_y) if signed_normals else (np.abs(n_y), np.abs(n_y))
        n_space = np.count_nonzero(space, axis=1)
        n_left = np.count_nonzero(left, axis=1)
        n_right = np.count_nonzero(right, axis=1)
        out[sl, 0] = n_space
        out[sl, 1] = n_left
        out[sl, 2] = n_right
        out[sl, 3] = np.where(left, d_left, 0.0).sum(axis=1) / np.maximum(n_left, 1)
        out[sl, 4] = np.where(right, d_right, 0.0).sum(axis=1) / np.maximum(n_right, 1)
        xmin = np.where(space, x, 0.0).min(axis=1) if x.shape[1] else np.zeros(x.shape[0])
        out[sl, 5] = -xmin
        out[sl, 6] = opening[sl]
    return out


PAD_COVER_CELLS = (5, 2)
""":func:`pad_cover`'s grid over the pad area: cells along the approach axis and along the finger
height (9 × 10 mm on the default 45 × 20 mm fingers, about two to four points of a 5 mm cloud
each)."""


def pad_cover(
    points: ArrayLike,
    poses: Sequence[PoseLike],
    *,
    gripper: GripperModel | None = None,
    cells: tuple[int, int] = PAD_COVER_CELLS,
    tree: cKDTree | None = None,
    chunk_size: int = 64,
) -> NDArray[np.float64]:
    """Share of the pad area with cloud points between the pads, per pose (an extension).

    The pad rectangle (``-finger_length <= x <= 0`` along the approach axis, ``|z| <=
    finger_height / 2``) is cut into ``cells`` and a cell counts as covered when a space-box
    point projects into it (module docstring).

    Parameters
    ----------
    points : (N, 3) array_like of float
        Point cloud [m], within ``±MAX_COORDINATE``.
    poses : sequence of PoseLike
        Gripper poses in the frame of ``points``.
    gripper : GripperModel, optional
        Box model; default :class:`~clothfold.grasping.GripperModel` ().
    cells : (int, int)
        Cells along the approach axis and along the finger height, each in [1, 100].
    tree : scipy.spatial.cKDTree, optional
        A tree built on ``points``.
    chunk_size : int
        Poses processed together.

    Returns
    -------
    (P,) ndarray of float64
        Covered share of the cells, in [0, 1]; 0 for an empty space box.
    """
    pts = as_points(points, "points", max_abs=MAX_COORDINATE)
    g = GripperModel() if gripper is None else gripper
    if not isinstance(g, GripperModel):
        raise InvalidInputError(f"gripper: expected a GripperModel, got {type(g).__name__}")
    if not isinstance(cells, tuple | list) or len(cells) != 2:
        raise InvalidInputError(f"cells: expected two integers, got {cells!r}")
    n_x = as_int(cells[0], "cells[0]", min=1)
    n_z = as_int(cells[1], "cells[1]", min=1)
    if n_x > 100 or n_z > 100:
        raise InvalidInputError(f"cells: expected values in [1, 100], got {tuple(cells)}")
    chunk = as_int(chunk_size, "chunk_size", min=1)
    pos, rot, opening = _pose_arrays(poses, g)
    P = pos.shape[0]
    out = np.zeros(P)
    if P == 0:
        return out
    L, h = g.finger_length, g.finger_height
    for sl, _idx, local, space in _space_chunks(pts, tree, g, pos, rot, opening, chunk):
        x, z = local[:, 0], local[:, 2]
        ix = np.clip(((x + L) / L * n_x).astype(np.int64), 0, n_x - 1)
        iz = np.clip(((z + h / 2) / h * n_z).astype(np.int64), 0, n_z - 1)
        cell = np.where(space, ix * n_z + iz, n_x * n_z)  # the last bin: outside
        Pc = x.shape[0]
        flat = (np.arange(Pc)[:, None] * (n_x * n_z + 1) + cell).ravel()
        hist = np.bincount(flat, minlength=Pc * (n_x * n_z + 1)).reshape(Pc, -1)
        out[sl] = np.count_nonzero(hist[:, : n_x * n_z], axis=1) / (n_x * n_z)
    return out
