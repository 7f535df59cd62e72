"""Synthetic point clouds and feature tables with known ground truth, for tests and examples.

These are not a cloth simulation: they are exact geometric shapes (a folded "hairpin" of two
sheets joined by a rounded ridge, a flat sheet with a free edge) sampled on a regular grid, with
analytic normals, optional Gaussian noise and an optional rigid transform, and labelled feature
tables for the SVM (separable clusters or pure noise). They give the grasp tests of the paper's
Sec. VI-B / VI-C a known answer.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import as_int, as_rng, as_transform, check_nonnegative, check_positive
from clothfold.errors import InvalidInputError
from clothfold.transforms import transform_points

from .features import FEATURE_NAMES

__all__ = [
    "SyntheticCloud",
    "hairpin_fold_cloud",
    "flat_sheet_cloud",
    "synthetic_feature_table",
]


@dataclass(frozen=True, eq=False)
class SyntheticCloud:
    """A sampled synthetic surface with ground truth."""

    points: NDArray[np.float64]
    """(N, 3) points [m] (noisy if noise > 0)."""
    normals: NDArray[np.float64]
    """(N, 3) analytic unit normals (outward; not perturbed by the noise)."""
    grasp_point: NDArray[np.float64]
    """(3,) the natural grasp point: the fold apex (hairpin) or the sheet centre (flat) [m]."""
    transform: NDArray[np.float64]
    """(4, 4) the rigid transform applied to the canonical shape."""
    truth: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    """Shape-specific ground truth in the output frame (axes, edge point...)."""


def hairpin_fold_cloud(
    *,
    depth: float = 0.12,
    height: float = 0.16,
    ridge_radius: float = 0.004,
    opening_angle: float = float(np.deg2rad(6.0)),
    spacing: float = 0.003,
    noise: float = 0.0,
    transform: ArrayLike | None = None,
    rng: np.random.Generator | int | None = None,
) -> SyntheticCloud:
    """A fold: two sheets meeting at a rounded ridge, a thin hanging "V" / hairpin.

    Canonical frame (before ``transform``): the ridge runs along ``z`` through the origin; the
    cross-section is a half circle of radius ``ridge_radius`` with its apex at the origin and the
    outward normal ``+x`` there; the two sheets leave it towards ``-x`` at ``y = ±ridge_radius``,
    diverging by ``opening_angle`` each, over ``depth``; ``z`` spans ``±height / 2``.
    A grasp pinching the fold approaches along ``-x`` and closes along ``y``.

    Parameters
    ----------
    depth, height, ridge_radius, spacing : float
        Sheet length from the ridge, ridge length, ridge radius and grid spacing [m], > 0.
    opening_angle : float
        Half angle between the sheets [rad], in ``[0, π/4]``.
    noise : float
        Standard deviation of isotropic Gaussian noise added to the points [m].
    transform : (4, 4) array_like, optional
        Rigid transform applied to points, normals and ground truth.
    rng : numpy.random.Generator or int or None
        For the noise.

    Returns
    -------
    SyntheticCloud
        ``truth`` has ``"apex"`` (3,), ``"ridge_axis"`` (3,), ``"approach"`` (3,) = the pinching
        approach (canonical ``-x``) and ``"closing"`` (3,) = canonical ``y``.
    """
    depth = check_positive(depth, "depth")
    height = check_positive(height, "height")
    r = check_positive(ridge_radius, "ridge_radius")
    ds = check_positive(spacing, "spacing")
    alpha = check_nonnegative(opening_angle, "opening_angle")
    if alpha > np.pi / 4:
        raise InvalidInputError(f"opening_angle: expected a value in [0, π/4], got {alpha!r}")
    sigma = check_nonnegative(noise, "noise")
    T = np.eye(4) if transform is None else as_transform(transform, "transform")
    rng = as_rng(rng)

    # Cross-section curve, sampled by arc length: sheet(-) → half circle → sheet(+).
    n_arc = max(int(np.ceil(np.pi * r / ds)), 2)
    phi = np.linspace(-np.pi / 2, np.pi / 2, n_arc + 1)
    arc_xy = np.stack([-r + r * np.cos(phi), r * np.sin(phi)], axis=1)
    arc_n = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    s = np.arange(1, int(np.floor(depth / ds)) + 1) * ds
    d_up = np.array([-np.cos(alpha), np.sin(alpha)])
    n_up = np.array([np.sin(alpha), np.cos(alpha)])
    up_xy = np.array([-r, r]) + s[:, None] * d_up
    lo_xy = up_xy * np.array([1.0, -1.0])
    xy = np.concatenate([arc_xy, up_xy, lo_xy])
    nxy = np.concatenate(
        [arc_n, np.repeat(n_up[None], s.size, 0), np.repeat((n_up * [1, -1])[None], s.size, 0)]
    )
    zs = np.arange(-height / 2, height / 2 + 1e-12, ds)
    pts = np.concatenate([np.column_stack([xy, np.full(len(xy), zz)]) for zz in zs])
    nrm = np.concatenate([np.column_stack([nxy, np.zeros(len(xy))]) for _ in zs])
    if sigma > 0:
        pts = pts + rng.normal(0.0, sigma, pts.shape)
    R = T[:3, :3]
    truth = {
        "apex": transform_points(T, np.zeros((1, 3)))[0],
        "ridge_axis": R @ np.array([0.0, 0.0, 1.0]),
        "approach": R @ np.array([-1.0, 0.0, 0.0]),
        "closing": R @ np.array([0.0, 1.0, 0.0]),
    }
    return SyntheticCloud(
        points=transform_points(T, pts),
        normals=nrm @ R.T,
        grasp_point=truth["apex"].copy(),
        transform=T,
        truth=truth,
    )


def flat_sheet_cloud(
    *,
    size: float = 0.3,
    spacing: float = 0.003,
    noise: float = 0.0,
    transform: ArrayLike | None = None,
    rng: np.random.Generator | int | None = None,
) -> SyntheticCloud:
    """A flat square sheet in the canonical ``z = 0`` plane, normal ``+z``.

    The sheet spans ``x, y`` in ``[-size/2, size/2]``. ``grasp_point`` is its centre (no valid
    grasp exists there for a rigid flat sheet); ``truth["edge_point"]`` is the midpoint of the free
    edge ``x = +size/2`` and ``truth["edge_inward"]`` the in-plane direction into the sheet from it
    (canonical ``-x``).

    Parameters
    ----------
    size, spacing : float
        Side length and grid spacing [m], > 0.
    noise : float
        Standard deviation of Gaussian noise on the points [m].
    transform : (4, 4) array_like, optional
        Rigid transform applied to everything.
    rng : numpy.random.Generator or int or None
        For the noise.
    """
    size = check_positive(size, "size")
    ds = check_positive(spacing, "spacing")
    sigma = check_nonnegative(noise, "noise")
    T = np.eye(4) if transform is None else as_transform(transform, "transform")
    rng = as_rng(rng)
    n = int(np.floor(size / ds)) + 1
    u = np.linspace(-size / 2, size / 2, n)
    X, Y = np.meshgrid(u, u, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    if sigma > 0:
        pts = pts + rng.normal(0.0, sigma, pts.shape)
    R = T[:3, :3]
    nrm = np.repeat((R @ np.array([0.0, 0.0, 1.0]))[None], pts.shape[0], 0)
    truth = {
        "normal": R @ np.array([0.0, 0.0, 1.0]),
        "edge_point": transform_points(T, np.array([[size / 2, 0.0, 0.0]]))[0],
        "edge_inward": R @ np.array([-1.0, 0.0, 0.0]),
    }
    return SyntheticCloud(
        points=transform_points(T, pts),
        normals=nrm,
        grasp_point=transform_points(T, np.zeros((1, 3)))[0],
        transform=T,
        truth=truth,
    )


def synthetic_feature_table(
    n_samples: int,
    *,
    informative: bool = True,
    positive_fraction: float = 0.55,
    separation: float = 4.0,
    rng: np.random.Generator | int | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """A labelled table of grasp features (:data:`FEATURE_NAMES` order) at natural scales.

    With ``informative=True`` the classes are Gaussian clusters whose means differ by
    ``separation`` standard deviations along a fixed direction of the standardised feature space
    (well separated for ``separation >= 4``); with ``informative=False`` the labels are drawn
    independently of the features (any classifier is at chance: AUC ≈ 0.5).

    Parameters
    ----------
    n_samples : int
        Rows, >= 2.
    informative : bool
        Whether labels depend on the features.
    positive_fraction : float
        Fraction of label 1, in (0, 1).
    separation : float
        Distance between class means in standard deviations (informative only).
    rng : numpy.random.Generator or int or None
        Randomness.

    Returns
    -------
    X : (n_samples, F) ndarray of float64
        Features: counts (non-negative), normal alignments (in [0, 1]), palm gap and opening [m].
    y : (n_samples,) ndarray of int64
        Labels 0 / 1.
    """
    n_samples = as_int(n_samples, "n_samples", min=2)
    frac = float(positive_fraction)
    if not 0.0 < frac < 1.0:
        raise InvalidInputError(f"positive_fraction: expected a value in (0, 1), got {frac!r}")
    sep = check_nonnegative(separation, "separation")
    rng = as_rng(rng)
    F = len(FEATURE_NAMES)
    y = (rng.random(n_samples) < frac).astype(np.int64)
    Z = rng.standard_normal((n_samples, F))
    if informative:
        direction = np.ones(F) / np.sqrt(F)
        Z += np.where(y[:, None] == 1, sep / 2, -sep / 2) * direction
    # natural scales: mean, std per feature
    mean = np.array([60.0, 15.0, 15.0, 0.6, 0.6, 0.02, 0.03])
    std = np.array([15.0, 4.0, 4.0, 0.1, 0.1, 0.005, 0.008])
    X = mean + std * Z
    X[:, :3] = np.maximum(np.round(X[:, :3]), 0.0)
    X[:, 3:5] = np.clip(X[:, 3:5], 0.0, 1.0)
    X[:, 5:] = np.maximum(X[:, 5:], 0.0)
    return X, y
