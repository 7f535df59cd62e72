"""Grasp-pose generation with random trees and local adjustment (paper Sec. VI-B).

Given a desired grasp point, the paper samples gripper positions and orientations around it with a
rapidly-exploring random tree (RRT, its ref. [15]) initialised from the closest cloud point and its
normal, and, for points near the cloth's natural border, a second tree whose approach is
orthogonal to the normal. Every sample is adjusted locally: rotated about its roll (approach) axis
so that it is out of collision while the number of points between the fingers is maximal, shifted
laterally so that it is centred between the outermost points in the space box, and its opening set
so that the fingers touch them. A pose is valid when no cloud point lies in a finger or the palm box
and the space box holds points.

Implementation choices (extensions / details the paper leaves open):

* A tree configuration is ``(c, a)``: ``c`` the centre of the space box, ``a`` the approach axis;
  the TCP is ``c + a * finger_length / 2``. Random targets ``c`` are drawn uniformly in a ball of
  ``search_radius`` around the closest cloud point, ``a`` uniformly on the sphere; the nearest node
  (metric ``|Δc| / step_size + angle(Δa) / angle_step``) is extended towards the target by at most
  one step; a new node joins the tree when it is collision-free (the roots join in any case), so
  the trees spread through the free poses around the point. The trees grow in batches of
  ``batch_size`` nodes per iteration (not one Python iteration per node).
* Roots: ``c`` = the closest cloud point; ``a = -normal`` (normal tree), or ``a`` = the in-plane
  direction from the point towards its neighbourhood's centroid (border tree: approach from the
  free side, orthogonal to the normal). Since estimated normals are sign-ambiguous, the normal
  tree's root uses the sign as given; the tree explores all directions from it.
* "Near the border" (paper: "markers close to the natural border") is decided from the cloud: the
  neighbours within ``border_radius`` are one-sided, i.e. their centroid lies more than
  ``border_ratio × border_radius`` from the point in the tangent plane (a half disc gives 0.42, a
  full disc 0), or fewer than 3 neighbours; the ``near_border`` flag overrides it.
* Local adjustment (paper: "moving the simulated gripper pose along its roll axis, such that it
  is not in collision, but the number of points in the space between the fingers is
  maximized"): back-offs ``0 .. max_backoff`` along the approach axis, each combined with
  ``n_roll`` roll angles in ``[0, π)`` (the gripper is symmetric under a half turn; the roll is
  an addition to the paper). Without back-off a tree whose root collides never grows.
  Lateral centring and opening: the outermost points (along the closing axis) of the space box at
  full opening set the centre; the opening is their spread plus ``opening_margin`` on each side
  (at most ``max_opening``).
* Valid: no point in either finger or the palm, at least ``min_space_points`` in the space box,
  the deepest of them at least ``min_depth`` behind the fingertips. The finger and palm boxes
  are grown by ``collision_margin`` (:meth:`GripperModel.box_arrays`), by default the cloud's
  point spacing around the grasp point (:func:`point_spacing`): on a sparse cloud a bare finger
  box (1 × 2 cm in cross-section) fits through the gaps between the points of a sheet and a
  pose "through" the cloth passes the test (an extension; the paper's clouds are dense).
* Ranking (best first), ``heuristic = n_space / opening * align * exp(-(d / search_radius)²)``:
  points between the fingers per metre of opening (how densely the cloth fills the grip, cf.
  GraspNet's count per box volume; the opening is floored at 1 mm here), times ``align``, the mean
  ``|normal · closing axis|`` over the space-box points (1 when the pads press on the cloth
  face-on, the idea of the paper's normal feature), times a Gaussian weight of ``d``, the
  distance from the closest cloud point to the space-box centre. A sheet crossing the space box
  obliquely at full opening thus ranks below a tight pinch.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from clothfold._validation import (
    MAX_COORDINATE,
    as_points,
    as_rng,
    as_vector,
    check_nonnegative,
    check_positive,
    check_same_length,
    row_lengths,
)
from clothfold.errors import InvalidInputError

from .gripper import (
    BOX_NAMES,
    GraspPose,
    GripperModel,
    _check_int,
    _local_coordinates,
)

__all__ = ["GraspSearch", "SamplerOptions", "point_spacing", "sample_grasp_poses"]

MAX_SAMPLES = 10_000
"""Largest ``max_samples`` and ``batch_size`` accepted (larger values are refused, not run).

40 times the default; the cost grows more than linearly beyond the default (each new node is
compared with every node of its tree)."""
MAX_ROLLS = 3600
"""Largest ``n_roll`` accepted."""
MAX_BACKOFFS = 10_000
"""Most back-off offsets (``max_backoff / backoff_step + 1``) accepted."""


def _bounded_int(value: object, name: str, maximum: int) -> int:
    """An integer in ``[1, maximum]`` (the message for too small a value is ``_check_int``'s)."""
    v = _check_int(value, name, 1)
    if v > maximum:
        raise InvalidInputError(f"{name}: expected an integer in [1, {maximum}], got {v}")
    return v


@dataclass(frozen=True)
class SamplerOptions:
    """Settings of the grasp-pose search (:func:`sample_grasp_poses`, paper Sec. VI-B).

    Validated on construction; :func:`sample_grasp_poses` documents each field (its keyword
    arguments of the same names).
    """

    max_samples: int = 256
    batch_size: int = 32
    search_radius: float = 0.03
    step_size: float = 0.01
    angle_step: float = float(np.deg2rad(25.0))
    n_roll: int = 8
    min_space_points: int = 10
    opening_margin: float = 0.005
    near_border: bool | None = None
    border_radius: float = 0.02
    border_ratio: float = 0.2
    max_poses: int | None = None
    max_backoff: float = 0.03
    backoff_step: float = 0.01
    min_depth: float = 0.01
    collision_margin: float | None = None

    def __post_init__(self) -> None:
        checked: dict[str, object] = {
            # Upper bounds keep an absurd setting from allocating without limit.
            "max_samples": _bounded_int(self.max_samples, "max_samples", MAX_SAMPLES),
            "batch_size": _bounded_int(self.batch_size, "batch_size", MAX_SAMPLES),
            "n_roll": _bounded_int(self.n_roll, "n_roll", MAX_ROLLS),
            "min_space_points": _check_int(self.min_space_points, "min_space_points", 1),
            "search_radius": check_nonnegative(self.search_radius, "search_radius"),
            "max_backoff": check_nonnegative(self.max_backoff, "max_backoff"),
            "backoff_step": check_positive(self.backoff_step, "backoff_step"),
            "min_depth": check_nonnegative(self.min_depth, "min_depth"),
            "step_size": check_positive(self.step_size, "step_size"),
            "angle_step": check_positive(self.angle_step, "angle_step"),
            "opening_margin": check_nonnegative(self.opening_margin, "opening_margin"),
            "border_radius": check_positive(self.border_radius, "border_radius"),
            "border_ratio": check_nonnegative(self.border_ratio, "border_ratio"),
            "max_poses": None
            if self.max_poses is None
            else _check_int(self.max_poses, "max_poses", 1),
            "collision_margin": None
            if self.collision_margin is None
            else _bounded_margin(self.collision_margin),
        }
        nb = self.near_border
        if nb is not None and not isinstance(nb, bool | np.bool_):
            raise InvalidInputError(f"near_border: expected bool or None, got {nb!r}")
        for name, value in checked.items():
            object.__setattr__(self, name, value)


@dataclass(frozen=True, eq=False)
class GraspSearch:
    """The result of :func:`sample_grasp_poses`: valid poses (best first) and search statistics."""

    poses: list[GraspPose]
    """Valid, collision-free poses sorted by the sampler heuristic (best first); may be empty."""
    grasp_point: NDArray[np.float64]
    """(3,) the requested grasp point [m]."""
    closest_index: int
    """Index of the cloud point closest to ``grasp_point`` (the trees' root)."""
    closest_point: NDArray[np.float64]
    """(3,) that cloud point [m]."""
    closest_normal: NDArray[np.float64]
    """(3,) its unit normal."""
    near_border: bool
    """Whether the border tree (approach orthogonal to the normal) was grown."""
    n_samples: int
    """Tree samples drawn (roots included); each is adjusted over ``n_roll`` roll angles."""
    n_evaluations: int
    """Box-count evaluations (samples × roll angles)."""
    n_collisions: int
    """Samples with a point in a finger or the palm at every roll angle."""
    n_empty: int
    """Collision-free samples with fewer than ``min_space_points`` in the space box."""
    n_valid: int
    """Valid samples (``len(poses)`` unless capped by ``max_poses``)."""
    tree_sizes: dict[str, int] = field(default_factory=dict)
    """Nodes per tree (``"normal"``, ``"border"``)."""
    time_s: float = 0.0
    """Wall-clock time of the search [s]."""
    collision_margin: float = 0.0
    """The clearance the collision boxes were grown by [m] (``collision_margin`` as used)."""

    @property
    def success(self) -> bool:
        """Whether at least one valid pose was found."""
        return bool(self.poses)

    @property
    def best(self) -> GraspPose | None:
        """The first pose, or ``None`` when none was found."""
        return self.poses[0] if self.poses else None

    def __len__(self) -> int:
        return len(self.poses)


MAX_COLLISION_MARGIN = 0.05
"""Largest ``collision_margin`` [m] (larger boxes than this are no model of a gripper)."""
SPACING_K = 16
"""Neighbours :func:`point_spacing` measures by (``k``); the sampler's automatic margin too."""


def _bounded_margin(value: float) -> float:
    m = check_nonnegative(value, "collision_margin")
    if m > MAX_COLLISION_MARGIN:
        raise InvalidInputError(
            f"collision_margin: expected a value in [0, {MAX_COLLISION_MARGIN}] m, got {m!r}"
        )
    return m


def point_spacing(
    points: ArrayLike, *, tree: cKDTree | None = None, k: int = SPACING_K, max_points: int = 2000
) -> float:
    """The typical distance between neighbouring points of a surface cloud [m].

    ``sqrt(π / k) · r_k``, the median over (up to ``max_points``, evenly strided) points of
    ``r_k``, the distance to their ``k``-th nearest neighbour: for points on a surface at
    density ``ρ`` points per m² this is ``1 / sqrt(ρ)``, the side of the square each point
    covers — a grid's step, and the same for uniformly random points (whose nearest-neighbour
    distance is half of it). :func:`sample_grasp_poses` grows the collision boxes by it.

    Parameters
    ----------
    points : (N, 3) array_like of float
        The cloud [m] (N >= 2).
    tree : scipy.spatial.cKDTree, optional
        A tree built on ``points``.
    k : int
        Neighbours (>= 1; fewer when the cloud has fewer points).
    max_points : int
        Points whose neighbourhoods are measured (>= 1).

    Returns
    -------
    float
        The spacing [m]; 0 for coincident points.
    """
    pts = as_points(points, "points", max_abs=MAX_COORDINATE)
    if pts.shape[0] < 2:
        raise InvalidInputError(f"points: expected at least 2 points, got {pts.shape[0]}")
    k = _check_int(k, "k", 1)
    n = _check_int(max_points, "max_points", 1)
    if tree is None:
        tree = cKDTree(pts)
    elif not isinstance(tree, cKDTree) or tree.n != pts.shape[0]:
        raise InvalidInputError("tree: expected a scipy.spatial.cKDTree built on points")
    k = min(k, pts.shape[0] - 1)
    stride = max(1, pts.shape[0] // n)
    return _spacing(tree, pts[::stride][:n], k)


def _spacing(tree: cKDTree, at: NDArray[np.float64], k: int) -> float:
    """:func:`point_spacing` of ``tree``'s cloud, measured at the points ``at`` (of the cloud)."""
    d, _ = tree.query(at, k=k + 1)
    return float(np.sqrt(np.pi / k) * np.median(d[:, k]))


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _perpendicular(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """(S, 3) unit vectors orthogonal to the unit vectors ``a`` (S, 3), deterministic."""
    helper = np.zeros_like(a)
    helper[np.arange(a.shape[0]), np.argmin(np.abs(a), axis=1)] = 1.0
    return _unit(np.cross(a, helper))


def _slerp(
    a0: NDArray[np.float64], a1: NDArray[np.float64], max_angle: float
) -> NDArray[np.float64]:
    """Rotate unit vectors ``a0`` towards ``a1`` by at most ``max_angle`` [rad]."""
    cos = np.clip(np.einsum("ij,ij->i", a0, a1), -1.0, 1.0)
    omega = np.arccos(cos)
    step = np.minimum(omega, max_angle)
    # direction of motion in the plane of a0, a1 (any perpendicular when antipodal / equal)
    ortho = a1 - cos[:, None] * a0
    norm = np.linalg.norm(ortho, axis=1)
    bad = norm < 1e-9
    if np.any(bad):
        ortho[bad] = _perpendicular(a0[bad])
        norm[bad] = 1.0
    ortho /= norm[:, None]
    return _unit(np.cos(step)[:, None] * a0 + np.sin(step)[:, None] * ortho)


@dataclass(frozen=True)
class _Adjusted:
    position: NDArray[np.float64]  # (S, 3) TCP
    rotation: NDArray[np.float64]  # (S, 3, 3)
    opening: NDArray[np.float64]  # (S,)
    n_space: NDArray[np.int64]  # (S,) points in the space box
    collision: NDArray[np.bool_]  # (S,) a point in a finger or the palm at every adjustment
    centre: NDArray[np.float64]  # (S, 3) adjusted space-box centre


def _adjust(
    crop_t: NDArray[np.float32],
    origin: NDArray[np.float64],
    c: NDArray[np.float64],
    a: NDArray[np.float64],
    g: GripperModel,
    rolls: NDArray[np.float64],
    margin: float,
    backoffs: NDArray[np.float64] | None = None,
    clearance: float = 0.0,
) -> _Adjusted:
    """Roll, back-off, lateral and opening adjustment of samples ``(c, a)`` on the cropped cloud.

    ``backoffs`` (>= 0, first 0) are distances the gripper may move back along its approach
    axis; every (back-off, roll) pair is tried and the collision-free one with the most space
    points wins (the smallest back-off, then the first roll, on ties). ``clearance`` grows the
    finger and palm boxes (``GripperModel.box_arrays(margin=)``).

    ``crop_t`` (3, M) is the cropped cloud relative to ``origin`` (a point near it), in float32:
    the points are transformed once per sample, in float32 about that origin (millimetre-sized
    coordinates keep float32's 1e-7 relative error far below a micrometre); only those that can
    fall in a box at some roll angle (``-finger_length - palm_depth <= x <= 0`` and within the
    boxes' radius about the approach axis) are kept and re-tested for every roll angle and
    back-off. The final poses are re-counted in float64 by the caller.
    """
    S = c.shape[0]
    L, t, h = g.finger_length, g.finger_thickness, g.finger_height
    omax, wp, hp, D = g.max_opening, g.palm_width_m, g.palm_height, g.palm_depth
    y0 = _perpendicular(a)
    z0 = np.cross(a, y0)
    R0 = np.stack([a, y0, z0], axis=2)
    tcp = c + a * (L / 2)
    backs = np.zeros(1) if backoffs is None else np.asarray(backoffs, dtype=np.float64)
    Rt = np.ascontiguousarray(R0.transpose(2, 0, 1), dtype=np.float32).reshape(3 * S, 3)
    local = (Rt @ crop_t).reshape(3, S, -1)  # (3, S, M), float32: coordinate-major
    local -= np.einsum("pk,pkj->jp", tcp - origin, R0).astype(np.float32)[:, :, None]
    x, y, z = local
    m = clearance
    r2 = y * y + z * z
    b_max = backs.max()
    # the points that can meet a finger or the space box, and those that can meet the palm, at
    # some roll and back-off (the two sets overlap where the fingers join the palm); the boxes
    # are centred between the outermost points, up to omax / 2 off the approach axis
    r_f = np.hypot(omax / 2 + margin + t + m, h / 2 + m)
    r_p = np.hypot(omax / 2 + wp / 2 + m, hp / 2 + m)
    fingers_reach = (x >= -L - b_max) & (x <= 0.0) & (r2 <= r_f * r_f)
    palm_reach = (x >= -L - D - m - b_max) & (x <= -L) & (r2 <= r_p * r_p)
    (xs, ys, zs), st_s, rep_s, any_s = _flat_kept(local, fingers_reach)
    (xp, yp, zp), st_p, rep_p, any_p = _flat_kept(local, palm_reach)
    nR, nB = rolls.shape[0], backs.shape[0]
    # per (back-off, roll) pair, back-off major: row b * nR + r, written through (nB, nR, S) views
    K = nB * nR
    n_space = np.zeros((K, S), dtype=np.int64)
    coll = np.zeros((K, S), dtype=bool)
    ctrs = np.zeros((K, S))
    opens = np.zeros((K, S))
    n_space3, coll3 = n_space.reshape(nB, nR, S), coll.reshape(nB, nR, S)
    ctrs3, opens3 = ctrs.reshape(nB, nR, S), opens.reshape(nB, nR, S)
    # The kept points of all samples in one array (one point far outside every box at its end;
    # empty runs masked with any_s / any_p), per-sample results by segment reductions
    # (`reduceat`), all back-offs at once (a leading axis). Masked extrema in arithmetic: a
    # point off the mask is moved `far` away (exact: the others get 0 added); random masks make
    # branching selections slow.
    far = np.float32(1e5)
    tm = np.float32(t + m)
    half_wp = np.float32(wp / 2 + m)
    # moving the gripper back by `back` moves the points forward: the x tests per back-off
    b32 = backs.astype(np.float32)[:, None]
    xband = (xs + b32 >= -L) & (xs + b32 <= 0.0)  # (nB, Ns)
    xoff = np.multiply(~xband, far, dtype=np.float32)
    xpalm = (xp + b32 >= -L - D - np.float32(m)) & (xp + b32 <= -L)  # (nB, Np)
    for r in range(nR):  # what depends on the roll only, once per roll
        cs, sn = np.float32(np.cos(rolls[r])), np.float32(np.sin(rolls[r]))
        yk = cs * ys + sn * zs
        azk = np.abs(cs * zs - sn * ys)
        z_space = azk <= h / 2
        # in the space slab and between the fingers at full opening: `far` off otherwise
        roff = np.multiply(~(z_space & (np.abs(yk) <= omax / 2)), far, dtype=np.float32)
        ymin = np.minimum.reduceat((yk + roff) + xoff, st_s, axis=1).astype(np.float64)
        ymax = np.maximum.reduceat((yk - roff) - xoff, st_s, axis=1).astype(np.float64)
        has = (ymin <= ymax) & any_s  # (nB, S): some point in the space box at full opening
        ymin[~has] = 0.0
        ymax[~has] = 0.0
        ctr = 0.5 * (ymin + ymax)
        o = np.where(has, np.minimum(ymax - ymin + 2 * margin, omax), omax)
        ctr32 = ctr.astype(np.float32)
        ho = np.repeat((o / 2).astype(np.float32), rep_s, axis=1)
        # signed distance of a point from the pad (< 0: between the pads)
        dpad = np.abs(yk - np.repeat(ctr32, rep_s, axis=1)) - ho
        space = xband & z_space & (dpad <= 0.0)
        n_space3[:, r] = np.add.reduceat(space.view(np.uint8), st_s, axis=1, dtype=np.int32)
        n_space3[:, r] *= any_s
        fingers = xband & (azk <= h / 2 + m) & (dpad >= 0.0) & (dpad <= tm)
        ykp = cs * yp + sn * zp
        z_palm = np.abs(cs * zp - sn * yp) <= hp / 2 + m
        palm = xpalm & z_palm & (np.abs(ykp - np.repeat(ctr32, rep_p, axis=1)) <= half_wp)
        coll3[:, r] = (np.logical_or.reduceat(fingers, st_s, axis=1) & any_s) | (
            np.logical_or.reduceat(palm, st_p, axis=1) & any_p
        )
        ctrs3[:, r] = ctr
        opens3[:, r] = o
    key = np.where(coll, -1, n_space)
    best = np.argmax(key, axis=0)  # the most space points; smallest back-off, first roll, on ties
    idx = np.arange(S)
    th = rolls[best % nR]
    back = backs[best // nR][:, None]
    cs2, sn2 = np.cos(th)[:, None], np.sin(th)[:, None]
    ynew = cs2 * y0 + sn2 * z0
    znew = -sn2 * y0 + cs2 * z0
    R = np.stack([a, ynew, znew], axis=2)
    shift = ctrs[best, idx][:, None] * ynew - back * a
    return _Adjusted(
        position=tcp + shift,
        rotation=R,
        opening=opens[best, idx],
        n_space=n_space[best, idx],
        collision=np.asarray(coll.all(axis=0)),
        centre=c + shift,
    )


def _flat_kept(
    local: NDArray[np.float32], keep: NDArray[np.bool_]
) -> tuple[list[NDArray[np.float32]], NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
    """The kept points of all samples in one array, for segment reductions.

    ``local`` (3, S, M): coordinates in each sample's frame, coordinate-major; ``keep`` (S, M).
    Returns the three coordinates, each 1-D: sample 0's kept points, then sample 1's, ..., then
    one point far outside every box (1e3 m); the start of each sample's run (S,), its length
    (S,; the last run includes the far point) and whether it is not empty (S,). An empty run's
    ``np.ufunc.reduceat`` value is its next element's: callers mask it with the last array.
    """
    n = np.count_nonzero(keep, axis=1)
    total = int(n.sum())
    starts = np.concatenate([[0], np.cumsum(n)[:-1]]).astype(np.int64)
    flat_keep = keep.reshape(-1)
    out = []
    for k in range(3):
        v = np.empty(total + 1, dtype=local.dtype)
        np.compress(flat_keep, local[k].reshape(-1), out=v[:total])
        v[total] = 1e3
        out.append(v)
    rep = n.copy()
    rep[-1] += 1
    return out, starts, rep, n > 0


def _kept(
    local: NDArray[np.floating], keep: NDArray[np.bool_]
) -> tuple[list[NDArray[np.floating]], NDArray[np.int64]]:
    """The kept points of each pose or sample, packed to the left.

    ``local`` (S, 3, M): coordinates in each frame; ``keep`` (S, M). Returns the three
    coordinates, each (S, Mk) in ``local``'s dtype with padding far outside every box (1e3 m),
    and the kept points' columns in ``local`` (S, Mk; padding 0).
    """
    S, _, M = local.shape
    n_keep = np.count_nonzero(keep, axis=1)
    Mk = max(int(n_keep.max()) if S else 0, 1)
    src = np.flatnonzero(keep)  # row-major: each row's kept columns in order
    rows = src // M
    at = src + rows * (2 * M)  # the x coordinate's index in local's (S, 3, M) memory
    # each kept point's slot: its rank among its row's kept points
    dst = rows * Mk + (np.arange(src.size) - np.repeat(np.cumsum(n_keep) - n_keep, n_keep))
    flat = np.ascontiguousarray(local).reshape(-1)
    out = []
    for k in range(3):
        packed = np.full(S * Mk, 1e3, dtype=local.dtype)
        packed[dst] = flat[at + k * M]
        out.append(packed.reshape(S, Mk))
    cols = np.zeros(S * Mk, dtype=np.int64)
    cols[dst] = src - rows * M
    return out, cols.reshape(S, Mk)


def _random_ball(rng: np.random.Generator, k: int) -> NDArray[np.float64]:
    d = _unit(rng.standard_normal((k, 3)))
    r = rng.random(k) ** (1.0 / 3.0)
    return d * r[:, None]


def sample_grasp_poses(
    points: ArrayLike,
    normals: ArrayLike,
    grasp_point: ArrayLike,
    *,
    gripper: GripperModel | None = None,
    rng: np.random.Generator | int | None = None,
    max_samples: int = 256,
    batch_size: int = 32,
    search_radius: float = 0.03,
    step_size: float = 0.01,
    angle_step: float = float(np.deg2rad(25.0)),
    n_roll: int = 8,
    min_space_points: int = 10,
    opening_margin: float = 0.005,
    near_border: bool | None = None,
    border_radius: float = 0.02,
    border_ratio: float = 0.2,
    max_poses: int | None = None,
    tree: cKDTree | None = None,
    max_backoff: float = 0.03,
    backoff_step: float = 0.01,
    min_depth: float = 0.01,
    collision_margin: float | None = None,
    options: SamplerOptions | None = None,
) -> GraspSearch:
    """Sample valid gripper poses around a desired grasp point (paper Sec. VI-B).

    Parameters
    ----------
    points : (N, 3) array_like of float
        Cloud of the cloth part to grasp (already segmented, Sec. VI-A) [m], within
        ``±MAX_COORDINATE`` (:data:`clothfold._validation.MAX_COORDINATE`, 1e6 m).
    normals : (N, 3) array_like of float
        Surface normals of ``points`` (any non-zero finite length; the sign may be arbitrary).
    grasp_point : (3,) array_like of float
        The desired grasp point [m], within ``±MAX_COORDINATE``; the search starts at the
        closest cloud point.
    gripper : GripperModel, optional
        Box model; default :class:`GripperModel` ().
    rng : numpy.random.Generator or int or None
        Source of randomness; the same seed gives the same poses.
    max_samples : int
        Tree samples to draw in all trees (roots included), in [1, 10000] (``MAX_SAMPLES``).
    batch_size : int
        Nodes expanded per tree-growing iteration, in [1, 10000] (``MAX_SAMPLES``).
    search_radius : float
        Space-box centres stay within this distance of the closest cloud point [m].
    step_size, angle_step : float
        Largest extension of a tree node per step: position [m] and approach angle [rad].
    n_roll : int
        Roll angles tried per sample, evenly spaced in ``[0, π)``.
    min_space_points : int
        Points the space box must hold for a valid pose.
    opening_margin : float
        Clearance between each finger pad and the outermost point it touches [m].
    near_border : bool or None
        Grow the border tree (approach orthogonal to the normal): ``None`` decides from the cloud.
    border_radius, border_ratio : float
        The one-sidedness test for ``near_border=None`` (see the module docstring).
    max_poses : int or None
        Keep at most this many poses (the best ones); ``None`` keeps all.
    tree : scipy.spatial.cKDTree, optional
        A tree built on ``points``, to reuse across calls.
    max_backoff, backoff_step : float
        The paper's local adjustment "along its roll axis": each sample may also move back along
        its approach axis by ``0, backoff_step, 2 backoff_step, ...`` up to ``max_backoff`` [m],
        keeping the collision-free offset with the most space points. ``0`` adjusts roll,
        centre and opening only. Without back-off a tree whose root collides never grows.
    min_depth : float
        A valid pose holds cloth at least this far behind the fingertips [m] (its deepest
        space-box point); rejects poses whose fingertips only skim a surface, which back-offs
        would otherwise produce on a flat sheet.
    collision_margin : float or None
        Clearance around the finger and palm boxes [m], in [0, 0.05]
        (:meth:`GripperModel.box_arrays`); ``None``: the cloud's point spacing near the grasp
        point (:func:`point_spacing` of the points within the search's reach), so that a
        finger cannot pass between the points of a sparse cloud. ``0``: the bare boxes.
    options : SamplerOptions, optional
        All the settings above in one object (e.g. a planner's); when given, the individual
        keywords must be left at their defaults.

    Returns
    -------
    GraspSearch
        ``poses`` (best first; an empty list when no valid pose exists) and search statistics.
    """
    t_start = time.perf_counter()
    pts = as_points(points, "points", max_abs=MAX_COORDINATE)
    nrm = as_points(normals, "normals")
    check_same_length(points=pts, normals=nrm)
    lengths = row_lengths(nrm)
    if np.any(lengths < 1e-12):
        raise InvalidInputError(
            f"normals: expected non-zero vectors, got {int(np.sum(lengths < 1e-12))} zero row(s)"
        )
    gp = as_vector(grasp_point, "grasp_point", max_abs=MAX_COORDINATE)
    g = GripperModel() if gripper is None else gripper
    if not isinstance(g, GripperModel):
        raise InvalidInputError(f"gripper: expected a GripperModel, got {type(g).__name__}")
    rng = as_rng(rng)
    keywords = SamplerOptions(
        max_samples=max_samples,
        batch_size=batch_size,
        search_radius=search_radius,
        step_size=step_size,
        angle_step=angle_step,
        n_roll=n_roll,
        min_space_points=min_space_points,
        opening_margin=opening_margin,
        near_border=near_border,
        border_radius=border_radius,
        border_ratio=border_ratio,
        max_poses=max_poses,
        max_backoff=max_backoff,
        backoff_step=backoff_step,
        min_depth=min_depth,
        collision_margin=collision_margin,
    )
    if options is None:
        opts = keywords
    elif not isinstance(options, SamplerOptions):
        raise InvalidInputError(
            f"options: expected a SamplerOptions or None, got {type(options).__name__}"
        )
    elif keywords != SamplerOptions():
        raise InvalidInputError(
            "options: expected either options or the individual keywords, got both"
        )
    else:
        opts = options
    n_max = opts.max_samples
    batch = opts.batch_size
    K = opts.n_roll
    min_space = opts.min_space_points
    radius = opts.search_radius
    b_max = opts.max_backoff
    b_step = opts.backoff_step
    depth_min = opts.min_depth
    n_backs = np.floor(b_max / b_step + 1e-9) + 1
    if not n_backs <= MAX_BACKOFFS:
        raise InvalidInputError(
            f"max_backoff: expected at most {MAX_BACKOFFS} back-off steps of backoff_step, "
            f"got max_backoff={b_max!r}, backoff_step={b_step!r}"
        )
    backs = np.arange(int(n_backs), dtype=np.float64) * b_step
    step = opts.step_size
    astep = opts.angle_step
    margin = opts.opening_margin
    b_radius = opts.border_radius
    b_ratio = opts.border_ratio
    cap = opts.max_poses
    near_border = opts.near_border
    if tree is None:
        tree = cKDTree(pts)
    elif not isinstance(tree, cKDTree) or tree.n != pts.shape[0]:
        raise InvalidInputError("tree: expected a scipy.spatial.cKDTree built on points")

    _, i0 = tree.query(gp)
    i0 = int(i0)
    p0 = pts[i0]
    n0 = nrm[i0] / lengths[i0]

    # Border test: one-sided neighbourhood in the tangent plane.
    nb = np.asarray(tree.query_ball_point(p0, b_radius), dtype=np.int64)
    off = pts[nb].mean(axis=0) - p0
    tang = off - (off @ n0) * n0
    tlen = float(np.linalg.norm(tang))
    auto_border = nb.size < 3 or tlen > b_ratio * b_radius
    is_border = auto_border if near_border is None else bool(near_border)

    root_c = [p0]
    root_a = [-n0]
    names = ["normal"]
    if is_border:
        a_b = tang / tlen if tlen > 1e-12 else _perpendicular(n0[None])[0]
        root_c.append(p0)
        root_a.append(a_b)
        names.append("border")
    n_trees = len(names)

    centre_local = np.array([-g.finger_length / 2, 0.0, 0.0])
    # every point any box can reach: the space-box centre within `radius` of p0, the boxes
    # centred between the outermost points up to max_opening / 2 sideways, backed off b_max
    reach = radius + g.max_opening / 2 + margin + b_max
    clearance = opts.collision_margin
    if clearance is None:  # the spacing of the cloud the boxes will meet, at 500 points near p0
        near = np.asarray(
            tree.query_ball_point(p0, reach + g.bounding_radius(centre_local)), dtype=np.int64
        )
        if near.size >= 2 and pts.shape[0] > SPACING_K:
            at = pts[np.sort(near)[:: max(1, near.size // 500)][:500]]
            clearance = min(_spacing(tree, at, SPACING_K), MAX_COLLISION_MARGIN)
        else:
            clearance = 0.0
    crop_r = reach + g.bounding_radius(centre_local, margin=clearance)
    crop_idx = np.sort(np.asarray(tree.query_ball_point(p0, crop_r), dtype=np.int64))
    crop = pts[crop_idx]
    crop_t = np.ascontiguousarray((crop - p0).T, dtype=np.float32)
    rolls = np.arange(K, dtype=np.float64) * (np.pi / K)

    node_c = np.array(root_c)
    node_a = np.array(root_a)
    node_tree = np.arange(n_trees)
    results: list[tuple[_Adjusted, NDArray[np.int64]]] = []

    res = _adjust(crop_t, p0, node_c, node_a, g, rolls, margin, backs, clearance)
    results.append((res, node_tree.copy()))
    free = ~res.collision
    node_c = np.where(free[:, None], res.centre, node_c)  # roots stay in the trees
    n_drawn = n_trees
    while n_drawn < n_max:
        k = min(batch, n_max - n_drawn)
        tid = np.arange(n_drawn, n_drawn + k) % n_trees
        qc = p0 + radius * _random_ball(rng, k)
        qa = _unit(rng.standard_normal((k, 3)))
        dpos = np.linalg.norm(qc[:, None] - node_c[None], axis=2) / step
        dang = np.arccos(np.clip(qa @ node_a.T, -1.0, 1.0)) / astep
        dist = np.where(tid[:, None] == node_tree[None], dpos + dang, np.inf)
        j = np.argmin(dist, axis=1)
        dc = qc - node_c[j]
        dl = np.linalg.norm(dc, axis=1, keepdims=True)
        new_c = node_c[j] + dc * np.minimum(1.0, step / np.maximum(dl, 1e-12))
        off_c = new_c - p0
        r_c = np.linalg.norm(off_c, axis=1, keepdims=True)
        new_c = np.where(r_c > radius, p0 + off_c * (radius / np.maximum(r_c, 1e-12)), new_c)
        new_a = _slerp(node_a[j], qa, astep)
        res = _adjust(crop_t, p0, new_c, new_a, g, rolls, margin, backs, clearance)
        results.append((res, tid))
        free = ~res.collision
        node_c = np.concatenate([node_c, res.centre[free]])
        node_a = np.concatenate([node_a, new_a[free]])
        node_tree = np.concatenate([node_tree, tid[free]])
        n_drawn += k

    position = np.concatenate([r.position for r, _ in results])
    rotation = np.concatenate([r.rotation for r, _ in results])
    opening = np.concatenate([r.opening for r, _ in results])
    n_space = np.concatenate([r.n_space for r, _ in results])
    collision = np.concatenate([r.collision for r, _ in results])
    centre = np.concatenate([r.centre for r, _ in results])
    origin = np.concatenate([t for _, t in results])
    valid = ~collision & (n_space >= min_space)
    n_empty = int(np.count_nonzero(~collision & ~valid))
    n_collisions = int(np.count_nonzero(collision))

    vi = np.flatnonzero(valid)
    poses: list[GraspPose] = []
    if vi.size:
        # Independent re-count with the generic box test (guards the fused roll arithmetic).
        C, H = g.box_arrays(opening[vi], margin=clearance)
        recount = np.zeros((vi.size, len(BOX_NAMES)), dtype=np.int64)
        align = np.zeros(vi.size)
        depth = np.zeros(vi.size)
        crop_n = nrm[crop_idx] / lengths[crop_idx, None]
        crop_c = crop - p0  # pose frames about p0, as adjusted
        for s in range(0, vi.size, 64):
            sl = slice(s, s + 64)
            rot = rotation[vi[sl]]
            local = _local_coordinates(crop_c, position[vi[sl]] - p0, rot)
            # every box lies in the boxes' common bounding box: test the points there only
            lo, hi = (C[sl] - H[sl]).min(axis=1), (C[sl] + H[sl]).max(axis=1)  # (Pc, 3)
            bound = np.ones(local.shape[::2], dtype=bool)
            for k in range(3):
                bound &= (local[:, k] >= lo[:, k : k + 1]) & (local[:, k] <= hi[:, k : k + 1])
            xyz, cols = _kept(local, bound)
            inside = np.zeros(cols.shape, dtype=bool)
            for b in range(len(BOX_NAMES)):
                q = np.abs(xyz[0] - C[sl, b, 0:1]) <= H[sl, b, 0:1]
                q &= np.abs(xyz[1] - C[sl, b, 1:2]) <= H[sl, b, 1:2]
                q &= np.abs(xyz[2] - C[sl, b, 2:3]) <= H[sl, b, 2:3]
                recount[sl, b] = np.count_nonzero(q, axis=1)
                if BOX_NAMES[b] == "space":
                    inside = q
            # |normal · closing axis| of the points in the space box
            n_close = np.abs(np.einsum("pmk,pk->pm", crop_n[cols], rot[:, :, 1]))
            align[sl] = (n_close * inside).sum(axis=1) / np.maximum(inside.sum(axis=1), 1)
            depth[sl] = np.where(inside, -xyz[0], -np.inf).max(axis=1)
        re_coll = recount[:, :3].sum(axis=1) > 0
        keep = ~re_coll & (recount[:, 3] >= min_space) & (depth >= depth_min)
        n_collisions += int(np.count_nonzero(re_coll))  # float32 boundary cases, re-classified
        n_empty += int(np.count_nonzero(~re_coll & ~keep))
        vi, recount, align = vi[keep], recount[keep], align[keep]
        d = np.linalg.norm(centre[vi] - p0, axis=1)
        scale = radius if radius > 0 else 1.0
        density = recount[:, 3] / np.maximum(opening[vi], 1e-3)
        heur = density * align * np.exp(-((d / scale) ** 2))
        order = np.argsort(-heur, kind="stable")
        if cap is not None:
            order = order[:cap]
        for o in order:
            s = vi[o]
            poses.append(
                GraspPose._computed(
                    position[s],
                    rotation[s],
                    float(opening[s]),
                    dict(zip(BOX_NAMES, recount[o].tolist(), strict=True)),
                    float(heur[o]),
                    names[int(origin[s])],
                )
            )
    tree_sizes = {nm: int(np.count_nonzero(node_tree == i)) for i, nm in enumerate(names)}
    return GraspSearch(
        poses=poses,
        grasp_point=gp,
        closest_index=i0,
        closest_point=p0.copy(),
        closest_normal=n0.copy(),
        near_border=is_border,
        n_samples=n_drawn,
        n_evaluations=n_drawn * K * len(backs),
        n_collisions=n_collisions,
        n_empty=n_empty,
        n_valid=int(vi.size),
        tree_sizes=tree_sizes,
        collision_margin=float(clearance),
        time_s=time.perf_counter() - t_start,
    )
