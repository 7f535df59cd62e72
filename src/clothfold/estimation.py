"""Estimation of the grasped mesh vertex from observed markers (paper Sec. V).

While the held shirt is scanned, the 3D positions ``x_i`` of the detected markers and the position
``x_g`` of the holding gripper's fingertips (the TCP) are recorded. Assuming infinitely flexible,
inextensible cloth that hangs straight down, the Euclidean distance ``d_eukl,i = ‖x_i − x_g‖``
equals the geodesic distance ``d_geod,i(v) = geodesicDistance(v_i, v)`` between the marker's mesh
vertex ``v_i`` and the held vertex ``v``. With a Gaussian likelihood of mean ``d_geod,i`` and a
standard deviation growing linearly with it, ``σ(d) = sigma0 + sigma_slope · d``, and the
naive-Bayes assumption, the maximum-likelihood held vertex is (paper, Sec. V)::

    v* = argmin_v  Σ_i (d_eukl,i − d_geod,i(v))² / σ(d_geod,i(v))²

Deviations / extensions, each a keyword of :func:`estimate_grasped_vertex`:

* ``shrink`` (the paper's model is 0): the Gaussian's mean is ``(1 − shrink) · d_geod``. The
  paper notes that the Euclidean distance is *at most* the geodesic one, so a zero-mean residual
  pulls the estimate towards the markers. By default (:data:`DEFAULT_SHRINK_RANGE`) the shrink is
  a nuisance parameter shared by the scan's markers, uniform on a range and marginalised, so the
  estimate holds for garments that hang with more or less slack; a float fixes it.
* ``log_sigma_term`` (default False, as the paper's equation): add ``Σ_i log σ_i``, which makes
  the cost the exact Gaussian negative log-likelihood (it favours vertices near the markers,
  where σ is small).
* ``prior_cost``: a prior over the vertices, e.g. around the vertex a grasp aimed at
  (:func:`grasp_target_prior`; maximum a posteriori instead of maximum likelihood).
* The whole (V,) cost is returned, not only the arg-min, with the posterior it implies
  (:meth:`VertexEstimate.top`, :attr:`VertexEstimate.entropy`,
  :meth:`VertexEstimate.mass_within`): the loop can tell a sure estimate from a guess.

The same estimate, made for both grippers while the shirt hangs between them, verifies that both
shoulders are held (Sec. III-B step 7, :func:`verify_shoulder_grasp`). :class:`MarkerEstimator`
applies it to a scan's :class:`~clothfold.perception.Observation`, with consistency checks
against wrong markers; it is the estimator of the folding procedure.

This module also holds :func:`simulate_hanging_markers`, the paper's own observation model turned
into a simulator (markers straight below the gripper, within a narrow vertical cone, at a distance
equal to or a little less than the geodesic one, plus noise); the tests, the example and the
benchmark use it. ``docs/procedure.md`` lists how the defaults were chosen.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import (
    as_array,
    as_index,
    as_indices,
    as_points,
    as_rng,
    as_vector,
    check_bool,
    check_nonnegative,
    check_positive,
    check_real,
    check_same_length,
)
from .errors import InvalidInputError
from .garment import TshirtMesh
from .geodesic import geodesic_table

if TYPE_CHECKING:
    from .perception.scan import Observation

__all__ = [
    "MIN_MARKERS",
    "DEFAULT_SIGMA0",
    "DEFAULT_SIGMA_SLOPE",
    "DEFAULT_SHRINK",
    "DEFAULT_SHRINK_RANGE",
    "MIN_SHRINK",
    "DEFAULT_SHOULDER_TOLERANCE",
    "DEFAULT_TARGET_SIGMA",
    "DEFAULT_TARGET_MISS_RATE",
    "grasp_target_prior",
    "shrink_grid",
    "VertexEstimate",
    "estimate_grasped_vertex",
    "ShoulderGraspCheck",
    "verify_shoulder_grasp",
    "HangingObservation",
    "simulate_hanging_markers",
    "MarkerEstimator",
    "PAIR_OUTLIER_COST",
    "PAIR_MODEL_KEYS",
    "PairEstimate",
    "estimate_held_pair",
]

MIN_MARKERS = 3
"""Fewest markers a maximum-likelihood estimate accepts (:func:`estimate_grasped_vertex` without a
prior, :class:`MarkerEstimator`'s ``min_markers``): on a surface one distance leaves a ring of
equally likely vertices and two leave a pair of mirror images; three fix a point."""

DEFAULT_SIGMA0 = 0.005
"""Default ``sigma0`` [m]: the standard deviation of a marker at geodesic distance 0.

Matched to the hanging model's defaults (:func:`simulate_hanging_markers`: 5 mm marker noise)."""

DEFAULT_SIGMA_SLOPE = 0.05
"""Default ``sigma_slope`` [m/m]: growth of σ per metre of geodesic distance, matched to the
hanging model (the slack ``U(0, 0.15)`` has a standard deviation of 0.043 · d)."""

DEFAULT_SHRINK = 0.075
"""A fixed ``shrink`` for the default slack model: the mean of the slack range ``U(0, 0.15)`` of
:func:`simulate_hanging_markers` (the default of ``shrink`` before it became a range).

An extension of the paper (whose model is ``shrink = 0``): hanging cloth bends but does not
stretch, so ``‖x_i − x_g‖`` is at most, and on average a little less than, the geodesic distance;
a zero-mean residual biases the estimate towards the markers. Fixed, it is right only for cloth
that hangs with that slack; :data:`DEFAULT_SHRINK_RANGE` is the default.
"""

DEFAULT_SHRINK_RANGE = (0.0, 0.15)
"""Default ``shrink`` of :func:`estimate_grasped_vertex`: the shortening as a nuisance parameter,
uniform on this range and marginalised, instead of one fixed value. The shortening depends on the
garment, its fabric and how it hangs (0–5 % on a light, straight-hanging sheet; about 9 % on the
simulated shirt); the range covers them without being tuned to one."""

MIN_SHRINK = -0.5
"""Smallest ``shrink`` accepted: a stretch of 50 %. Negative values model elastic fabric whose
markers hang farther from the gripper than their geodesic distance on the unstretched mesh
(an extension of the paper, whose cloth is inextensible)."""

SHRINK_GRID = 16
"""Grid points on which a ``shrink`` range is marginalised (the cost varies smoothly with it)."""

DEFAULT_TARGET_SIGMA = 0.05
"""Default spread [m] of :func:`grasp_target_prior`: about one edge of the default mesh plus the
error of a marker's position."""

DEFAULT_TARGET_MISS_RATE = 0.2
"""Default share of successful grasps that hold the shirt far from the aimed vertex (another
layer caught)."""

DEFAULT_SHOULDER_TOLERANCE = 0.10
"""Default geodesic tolerance [m] for "the gripper holds the shoulder". The paper gives no
figure. The estimate cannot be finer than a vertex (4.3 cm edges on the default mesh), the
shoulder markers, the nearest identifiable points, snap to vertices a few centimetres from the
shoulder vertices (``garment.SHOULDER_MARKER_IDS``), and a gripper holds a patch of cloth, not a
point."""


@dataclass(frozen=True, eq=False)
class VertexEstimate:
    """Maximum-likelihood estimate of the mesh vertex held by a gripper (paper Sec. V).

    The paper keeps only the arg-min; the whole cost field is kept here as well (an extension),
    so callers can see the uncertainty (:meth:`best`, :meth:`posterior`).
    """

    vertex: int
    """The estimated held vertex ``v*`` (index into the mesh's vertices)."""
    cost: NDArray[np.float64]
    """(V,) float64 negative log-likelihood of every vertex, up to a constant (read-only):
    ``½ Σ_i r_i²/σ_i²`` — half the paper's objective — plus ``Σ_i log σ_i`` when the estimate was
    made with ``log_sigma_term=True``."""
    n_markers: int
    """Number of observed markers ``K`` the estimate used."""
    shrink: float = 0.0
    """The shrink at the estimate: the fixed value, or the posterior mean of the nuisance shrink
    given the estimated vertex when a range was marginalised."""

    def best(self, k: int = 5) -> NDArray[np.int64]:
        """The ``k`` most likely vertices, best first.

        Parameters
        ----------
        k : int, optional
            How many; at most ``V``.

        Returns
        -------
        (k,) ndarray of int64
            Vertex ids in ascending cost (ties broken by the lower vertex id); the first is
            :attr:`vertex`.
        """
        n = self.cost.shape[0]
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 1 <= k <= n:
            raise InvalidInputError(f"k: expected an integer in [1, {n}], got {k!r}")
        return np.argsort(self.cost, kind="stable")[: int(k)].astype(np.int64)

    def posterior(self) -> NDArray[np.float64]:
        """Normalised posterior over the vertices (an extension).

        Returns
        -------
        (V,) ndarray of float64
            ``exp(−(cost − min cost))`` normalised to sum to 1: the posterior under the cost's
            likelihood and prior (a uniform prior without ``prior_cost``).
        """
        w = np.exp(-(self.cost - self.cost.min()))
        return w / w.sum()

    def top(self, k: int = 5) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """The ``k`` most likely vertices and their posterior probabilities, best first.

        Parameters
        ----------
        k : int, optional
            How many; at most ``V``.

        Returns
        -------
        vertices : (k,) ndarray of int64
            As :meth:`best`.
        probabilities : (k,) ndarray of float64
            Their :meth:`posterior` probabilities.
        """
        v = self.best(k)
        return v, self.posterior()[v]

    @property
    def entropy(self) -> float:
        """Entropy of the :meth:`posterior` [nats].

        0 when one vertex takes all the mass, ``log V`` when the markers tell nothing.
        """
        p = self.posterior()
        p = p[p > 0]
        return float(-(p * np.log(p)).sum())

    def mass_within(self, geodesics: ArrayLike, radius: float) -> float:
        """Posterior probability that the held vertex is within ``radius`` of :attr:`vertex`.

        The loop's confidence in the estimate at the scale that matters (e.g. the shoulder
        tolerance): vertices a few centimetres apart share the mass of one held patch.

        Parameters
        ----------
        geodesics : (V,) or (V, V) array_like of float
            Geodesic distances [m] from :attr:`vertex` to every vertex, or the full table.
        radius : float
            Geodesic radius [m], >= 0.
        """
        n = self.cost.shape[0]
        G = as_array(geodesics, "geodesics")
        if G.shape == (n, n):
            G = G[self.vertex]
        if G.shape != (n,):
            raise InvalidInputError(
                f"geodesics: expected shape ({n},) or ({n}, {n}), got {G.shape}"
            )
        r = check_nonnegative(radius, "radius")
        return float(self.posterior()[G <= r].sum())


def estimate_grasped_vertex(
    marker_positions: ArrayLike,
    marker_vertices: ArrayLike,
    gripper_position: ArrayLike,
    geodesics: ArrayLike,
    *,
    sigma0: float = DEFAULT_SIGMA0,
    sigma_slope: float = DEFAULT_SIGMA_SLOPE,
    shrink: float | tuple[float, float] = DEFAULT_SHRINK_RANGE,
    log_sigma_term: bool = False,
    prior_cost: ArrayLike | None = None,
) -> VertexEstimate:
    """Maximum-likelihood estimate of the held mesh vertex from observed markers (paper Sec. V).

    Evaluates, for every vertex ``v`` at once,
    ``cost(v) = ½ Σ_i (‖x_i − x_g‖ − (1 − shrink) · D[i, v])² / σ(D[i, v])²`` with
    ``σ(d) = sigma0 + sigma_slope · d`` and returns its arg-min. With ``shrink = 0`` this is
    the paper's objective exactly (halved). With a range ``shrink = (lo, hi)`` (the default) the
    shrink ``c`` is a nuisance parameter, one per scan, uniform on the range:
    ``cost(v) = −log mean_c exp(−cost_c(v))`` over :data:`SHRINK_GRID` values of ``c``.

    Parameters
    ----------
    marker_positions : (K, 3) array_like of float
        Observed marker positions ``x_i`` [m], any frame (the same as ``gripper_position``).
        At least :data:`MIN_MARKERS` of them, or one with a ``prior_cost``.
    marker_vertices : (K,) array_like of int
        Mesh vertex ``v_i`` of each observed marker (``TshirtMesh.marker_vertex_array(ids)``).
        Repeated vertices are allowed.
    gripper_position : (3,) array_like of float
        Position ``x_g`` of the holding gripper's TCP [m].
    geodesics : (K, V) array_like of float
        ``geodesics[i, v]`` = geodesic distance [m] from marker ``i``'s vertex to vertex ``v``:
        one row per observed marker, in the order of ``marker_vertices``. From a full (V, V)
        table ``D`` (:func:`clothfold.geodesic.mesh_geodesics`) pass ``D[marker_vertices]``; a
        full table itself is refused unless ``K == V`` (it would be ambiguous). Each row must be
        zero (≤ 1 % of its maximum) at its own marker vertex — this catches misaligned rows.
    sigma0 : float, optional
        σ at geodesic distance 0 [m], > 0. Default :data:`DEFAULT_SIGMA0`.
    sigma_slope : float, optional
        Growth of σ with geodesic distance [m/m], >= 0. Default :data:`DEFAULT_SIGMA_SLOPE`.
    shrink : float or (2,) tuple of float, optional
        Relative shortening of the Euclidean distance, in ``[0, 1)``: the Gaussian's mean is
        ``(1 − shrink) · d_geod``. The paper uses ``0`` (mean ``d_geod``). Hanging cloth bends
        but does not stretch, so its markers are a little closer than ``d_geod`` (without a
        shrink the estimate is biased towards the markers), by an amount that depends on the
        garment: a pair ``(lo, hi)`` marginalises it as a nuisance (default
        :data:`DEFAULT_SHRINK_RANGE`, an extension); a float fixes it (e.g.
        :data:`DEFAULT_SHRINK`, the earlier default, or a calibrated value).
    log_sigma_term : bool, optional
        Add the Gaussian normalisation ``Σ_i log σ(D[i, v])`` to the cost. The paper's equation
        drops it (default False, faithful); True is the exact negative log-likelihood.
    prior_cost : (V,) array_like of float, optional
        Extension (maximum a posteriori): a negative log prior over the vertices, added to the
        cost, finite and >= 0 — e.g. :func:`grasp_target_prior` around the vertex the gripper
        aimed at. ``None`` (default) is the paper's maximum likelihood.

    Returns
    -------
    VertexEstimate
        The arg-min vertex, the (V,) cost, ``K`` and the shrink at the estimate.

    Raises
    ------
    InvalidInputError
        On NaN / infinite values, wrong shapes, mismatched lengths, fewer than
        :data:`MIN_MARKERS` markers without a prior (none with one), marker vertices outside
        ``[0, V)``, negative distances, misaligned rows, non-positive ``sigma0``, or a cost that
        is infinite at every vertex (overflow: no vertex is more likely than another).

    Examples
    --------
    A straight strip of vertices 0.1 m apart, held at vertex 2; markers at vertices 0 and 4 hang
    0.2 m below the gripper, the one at vertex 1 0.1 m:

    >>> D = np.abs(np.subtract.outer(np.arange(5), np.arange(5))) * 0.1
    >>> X = [[0, 0, -0.2], [0, 0, -0.1], [0, 0, -0.2]]
    >>> est = estimate_grasped_vertex(X, [0, 1, 4], [0, 0, 0], D[[0, 1, 4]])
    >>> est.vertex
    2
    """
    X = as_points(marker_positions, "marker_positions", min_len=1)
    G = as_array(geodesics, "geodesics", (None, None), min_len=1)
    n_vertices = G.shape[1]
    mv = as_indices(marker_vertices, "marker_vertices", n_vertices, min_len=1)
    xg = as_vector(gripper_position, "gripper_position")
    check_same_length(marker_positions=X, marker_vertices=mv)
    k = X.shape[0]
    if k < MIN_MARKERS and prior_cost is None:
        raise InvalidInputError(
            f"marker_positions: expected at least {MIN_MARKERS} markers without a prior_cost "
            f"(fewer distances leave a ring or a mirror pair of equally likely vertices), got {k}"
        )
    if G.shape[0] != k:
        raise InvalidInputError(
            f"geodesics: expected shape (K, V) with K = {k} rows, one per observed marker "
            f"(from a full table D pass D[marker_vertices]), got {G.shape}"
        )
    if n_vertices == 0:
        raise InvalidInputError("geodesics: expected at least one vertex column, got 0")
    if G.min() < 0:
        raise InvalidInputError(f"geodesics: expected distances >= 0, got {float(G.min())}")
    own = G[np.arange(k), mv]
    bad = own > 1e-9 + 0.01 * G.max(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InvalidInputError(
            f"geodesics: row {i} is not the distance field of marker vertex {int(mv[i])} "
            f"(geodesics[{i}, {int(mv[i])}] = {float(own[i]):.4g}, expected 0); rows must follow "
            "the order of marker_vertices"
        )
    s0 = check_positive(sigma0, "sigma0")
    s1 = check_nonnegative(sigma_slope, "sigma_slope")
    c = shrink_grid(shrink)
    log_sigma_term = check_bool(log_sigma_term, "log_sigma_term")

    prior = None
    if prior_cost is not None:
        prior = as_array(prior_cost, "prior_cost", (n_vertices,))
        if prior.min() < 0:
            raise InvalidInputError(f"prior_cost: expected values >= 0, got {float(prior.min())}")
    cost, c_hat = _cost(X, xg, G, s0, s1, c, log_sigma_term, prior)
    if not np.isfinite(cost).any():
        with np.errstate(over="ignore"):
            reach = float(np.abs(X - xg).max())
        raise InvalidInputError(
            "marker_positions, gripper_position: every vertex has an infinite cost (the squared "
            "residuals "
            f"overflow: sigma0 = {s0!r} too small for marker distances up to {reach:.3g} m?), "
            "so no vertex is more likely than another"
        )
    cost.setflags(write=False)
    v = int(np.argmin(cost))
    return VertexEstimate(vertex=v, cost=cost, n_markers=k, shrink=float(c_hat[v]))


def shrink_grid(shrink: Any) -> NDArray[np.float64]:
    """The shrink values a ``shrink`` argument stands for (a fixed value or a range's grid).

    Parameters
    ----------
    shrink : float or (2,) sequence of float
        A value in ``[MIN_SHRINK, 1)``, or a range ``(lo, hi)`` with
        ``MIN_SHRINK <= lo <= hi < 1``. A negative shrink is a stretch: the markers hang farther
        from the gripper than their geodesic distance (elastic fabric under its own weight).

    Returns
    -------
    (S,) ndarray of float64
        The value alone, or :data:`SHRINK_GRID` evenly spaced values covering the range (the
        midpoints of equal bins).
    """
    if isinstance(shrink, tuple | list | np.ndarray):
        lohi = as_array(shrink, "shrink", (2,))
        if not MIN_SHRINK <= lohi[0] <= lohi[1] < 1.0:
            raise InvalidInputError(
                f"shrink: expected a range {MIN_SHRINK} <= lo <= hi < 1, got {lohi.tolist()}"
            )
        edges = np.linspace(lohi[0], lohi[1], SHRINK_GRID + 1)
        return 0.5 * (edges[:-1] + edges[1:])
    c = check_real(shrink, "shrink")
    if not MIN_SHRINK <= c < 1.0:
        raise InvalidInputError(f"shrink: expected a value in [{MIN_SHRINK}, 1), got {shrink!r}")
    return np.array([c])


def _marginalise(
    per_c: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``−log mean_c exp(−per_c)`` over axis 0 (the shrink grid), computed stably.

    Also returns the unnormalised weights ``exp(−(per_c − min))`` (the cost is inf where every
    value is inf).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        m = per_c.min(axis=0)
        w = np.exp(-(per_c - np.where(np.isfinite(m), m, 0.0)))
        return m - np.log(w.mean(axis=0)), w


def _cost(
    X: NDArray[np.float64],
    xg: NDArray[np.float64],
    G: NDArray[np.float64],
    s0: float,
    s1: float,
    c: NDArray[np.float64],
    log_sigma_term: bool,
    prior: NDArray[np.float64] | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The (V,) cost of :func:`estimate_grasped_vertex` on checked inputs (inf on overflow).

    Marginalised over the shrink values ``c`` (S,); also returns the (V,) posterior mean shrink.
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        d_eukl = np.linalg.norm(X - xg, axis=1)
        sigma = s0 + s1 * G  # (K, V)
        r = (d_eukl[:, None, None] - (1.0 - c)[None, :, None] * G[:, None, :]) / sigma[:, None]
        per_c = 0.5 * np.einsum("ksv,ksv->sv", r, r)  # (S, V)
        per_c = np.where(np.isnan(per_c), np.inf, per_c)
        if len(c) == 1:
            cost = per_c[0]
            c_hat = np.full(cost.shape, c[0])
        else:
            cost, w = _marginalise(per_c)
            total = w.sum(axis=0)
            c_hat = np.divide(
                (c[:, None] * w).sum(axis=0),
                total,
                out=np.full(cost.shape, c.mean()),
                where=total > 0,
            )
        if log_sigma_term:
            cost = cost + np.log(sigma).sum(axis=0)
        if prior is not None:
            cost = cost + prior
    return np.where(np.isnan(cost), np.inf, cost), c_hat


def grasp_target_prior(
    geodesics_to_target: ArrayLike,
    sigma: float = DEFAULT_TARGET_SIGMA,
    miss_rate: float = DEFAULT_TARGET_MISS_RATE,
) -> NDArray[np.float64]:
    """Negative log prior of the held vertex around the vertex a grasp aimed at.

    Extension to the paper's maximum likelihood (Sec. V): after a successful grasp at a marker
    the robot knows which vertex it aimed at; the held vertex is near it, unless the grasp
    caught another layer. The prior is a mixture of a Gaussian in the geodesic distance ``d``
    to the target and, with weight ``miss_rate``, a uniform part:
    ``cost(d) = −log((1 − ε) exp(−½ (d / σ)²) + ε)``, 0 at the target and never above
    ``−log ε``. Passed as ``prior_cost`` to :func:`estimate_grasped_vertex`, it decides between
    vertices the markers cannot tell apart (4.3 cm edges, a few markers) and yields to clear
    marker evidence for another part of the shirt.

    Parameters
    ----------
    geodesics_to_target : (V,) array_like of float
        Geodesic distance [m] from the target vertex to every vertex (a row of the table).
    sigma : float, optional
        Spread [m], > 0; default :data:`DEFAULT_TARGET_SIGMA`.
    miss_rate : float, optional
        Weight ε of the uniform part, in (0, 1]; default :data:`DEFAULT_TARGET_MISS_RATE`.

    Returns
    -------
    (V,) float64
        The prior cost, 0 at the target.

    Examples
    --------
    >>> c = grasp_target_prior([0.0, 0.05, 1.0], sigma=0.05, miss_rate=0.2)
    >>> [round(float(v), 3) for v in c]
    [0.0, 0.378, 1.609]
    """
    d = as_array(geodesics_to_target, "geodesics_to_target", (None,), min_len=1)
    if d.min() < 0:
        raise InvalidInputError(
            f"geodesics_to_target: expected distances >= 0, got {float(d.min())}"
        )
    s = check_positive(sigma, "sigma")
    eps = check_positive(miss_rate, "miss_rate")
    if eps > 1.0:
        raise InvalidInputError(f"miss_rate: expected a value in (0, 1], got {miss_rate!r}")
    with np.errstate(over="ignore"):  # (d / s)² = inf far from the target: exp(-inf) = 0
        return 0.0 - np.log((1.0 - eps) * np.exp(-0.5 * (d / s) ** 2) + eps)


@dataclass(frozen=True)
class ShoulderGraspCheck:
    """Result of the shoulder-grasp verification (paper Sec. III-B step 7)."""

    ok: bool
    """Both grippers hold a shoulder, and not the same one."""
    shoulder_of: tuple[int, int]
    """For gripper a and gripper b, the index (0 = left, 1 = right, order of
    ``shoulder_vertices``) of the shoulder it is matched with."""
    distances: tuple[float, float]
    """Geodesic distance [m] from gripper a's and gripper b's estimated vertex to its shoulder."""
    vertices: tuple[int, int]
    """The estimated held vertices of gripper a and gripper b."""
    tolerance: float
    """The tolerance [m] that was applied."""


def _vertex_of(estimate: Any, name: str, n_vertices: int) -> int:
    if isinstance(estimate, VertexEstimate):
        if estimate.cost.shape[0] != n_vertices:
            raise InvalidInputError(
                f"{name}: estimate over {estimate.cost.shape[0]} vertices, "
                f"the geodesic table has {n_vertices}"
            )
        return estimate.vertex
    return as_index(estimate, name, n_vertices)


def verify_shoulder_grasp(
    estimate_a: VertexEstimate | int,
    estimate_b: VertexEstimate | int,
    shoulder_vertices: ArrayLike,
    geodesics_or_mesh: Any,
    *,
    tolerance: float = DEFAULT_SHOULDER_TOLERANCE,
) -> ShoulderGraspCheck:
    """Are the two grippers at the two different shoulders? (paper Sec. III-B step 7).

    The grippers are matched to the shoulders by the assignment (a→left, b→right or a→right,
    b→left) with the smaller summed geodesic distance; the grasp is verified when both matched
    distances are within ``tolerance``. Two grippers on the same shoulder therefore fail.

    Parameters
    ----------
    estimate_a, estimate_b : VertexEstimate or int
        Held-vertex estimates (or vertex ids) of the two grippers.
    shoulder_vertices : (2,) array_like of int
        The (left, right) shoulder vertices (``TshirtMesh.shoulder_vertices``).
    geodesics_or_mesh : (V, V) array_like of float, or a mesh
        Full geodesic table [m], or an object with ``vertices`` / ``faces`` whose cached
        :func:`~clothfold.geodesic.mesh_geodesics` table is used.
    tolerance : float, optional
        Largest geodesic distance [m] between an estimate and its shoulder, > 0. Default
        :data:`DEFAULT_SHOULDER_TOLERANCE` (10 cm).

    Returns
    -------
    ShoulderGraspCheck
    """
    D = geodesic_table(geodesics_or_mesh, "geodesics_or_mesh")
    n = D.shape[0]
    sh = as_indices(shoulder_vertices, "shoulder_vertices", n)
    if sh.shape != (2,) or sh[0] == sh[1]:
        raise InvalidInputError(
            f"shoulder_vertices: expected two different vertices (left, right), got {sh.tolist()}"
        )
    tol = check_positive(tolerance, "tolerance")
    va = _vertex_of(estimate_a, "estimate_a", n)
    vb = _vertex_of(estimate_b, "estimate_b", n)
    straight = (float(D[va, sh[0]]), float(D[vb, sh[1]]))
    crossed = (float(D[va, sh[1]]), float(D[vb, sh[0]]))
    if sum(straight) <= sum(crossed):
        shoulder_of, dist = (0, 1), straight
    else:
        shoulder_of, dist = (1, 0), crossed
    ok = bool(dist[0] <= tol and dist[1] <= tol)
    return ShoulderGraspCheck(
        ok=ok, shoulder_of=shoulder_of, distances=dist, vertices=(va, vb), tolerance=tol
    )


@dataclass(frozen=True, eq=False)
class HangingObservation:
    """Simulated marker observation of a shirt hanging from one gripper (paper Sec. V model)."""

    marker_positions: NDArray[np.float64]
    """(K, 3) observed marker positions [m] (world frame, z up)."""
    marker_vertices: NDArray[np.int64]
    """(K,) mesh vertex of each marker."""
    gripper_position: NDArray[np.float64]
    """(3,) TCP of the holding gripper [m]."""
    held_vertex: int
    """The vertex the gripper truly holds (ground truth)."""


def simulate_hanging_markers(
    geodesics_or_mesh: Any,
    held_vertex: int,
    marker_vertices: ArrayLike,
    *,
    gripper_position: ArrayLike = (0.0, 0.0, 1.0),
    rng: np.random.Generator | int | None = None,
    slack: tuple[float, float] = (0.0, 0.15),
    noise: float = 0.005,
    cone: float = np.deg2rad(10.0),
) -> HangingObservation:
    """Marker positions of a shirt hanging from ``held_vertex`` under the paper's model (Sec. V).

    Each marker ``i`` hangs below the gripper in a direction drawn uniformly (by solid angle) from
    the vertical cone of half-angle ``cone`` around −z, at the Euclidean distance
    ``(1 − u_i) · D[held, v_i]`` with ``u_i ~ U(slack)`` (the paper's cloth never stretches, it
    may bend: "equal to, or a little less than" the geodesic distance; a negative ``u`` models
    elastic fabric stretched by its weight), plus isotropic Gaussian noise of standard deviation
    ``noise`` per axis.

    Parameters
    ----------
    geodesics_or_mesh : (V, V) array_like of float, or a mesh
        Full geodesic table [m], or a mesh (its cached :func:`mesh_geodesics` table is used).
    held_vertex : int
        The vertex held by the gripper.
    marker_vertices : (K,) array_like of int
        Vertices of the markers to observe (e.g. ``mesh.marker_vertex_array(ids)``), K >= 1.
    gripper_position : (3,) array_like of float, optional
        TCP position [m].
    rng : numpy.random.Generator, int or None
        Randomness.
    slack : (2,) tuple of float, optional
        Range ``[lo, hi]`` of the relative shortening ``u``, ``MIN_SHRINK <= lo <= hi < 1``
        (the paper's model: ``lo >= 0``).
    noise : float, optional
        Position noise [m], >= 0.
    cone : float, optional
        Half-angle of the vertical cone [rad], in ``[0, π/2]``.

    Returns
    -------
    HangingObservation
    """
    D = geodesic_table(geodesics_or_mesh, "geodesics_or_mesh")
    n = D.shape[0]
    v = as_index(held_vertex, "held_vertex", n)
    mv = as_indices(marker_vertices, "marker_vertices", n, min_len=1)
    xg = as_vector(gripper_position, "gripper_position")
    sl = as_array(slack, "slack", (2,)) + 0.0  # -0.0 -> 0.0 (rng.uniform refuses -0.0 - 0.0)
    if not (MIN_SHRINK <= sl[0] <= sl[1] < 1.0):
        raise InvalidInputError(f"slack: expected {MIN_SHRINK} <= lo <= hi < 1, got {sl.tolist()}")
    sd = check_nonnegative(noise, "noise")
    half = check_nonnegative(cone, "cone")
    if half > np.pi / 2:
        raise InvalidInputError(f"cone: expected a half-angle in [0, pi/2] rad, got {cone!r}")
    rng = as_rng(rng)
    k = mv.size
    u = rng.uniform(sl[0], sl[1], k)
    cos_t = rng.uniform(np.cos(half), 1.0, k)
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t**2))
    phi = rng.uniform(0.0, 2.0 * np.pi, k)
    direction = np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), -cos_t], axis=1)
    dist = (1.0 - u) * D[v, mv]
    X = xg + dist[:, None] * direction + rng.normal(0.0, sd, (k, 3))
    return HangingObservation(
        marker_positions=X, marker_vertices=mv.copy(), gripper_position=xg.copy(), held_vertex=v
    )


@dataclass
class MarkerEstimator:
    """Observation → maximum-likelihood held vertex (paper Sec. V), or None with too few markers.

    The estimator the folding procedure plugs in (:class:`clothfold.procedure.HeldVertexEstimator`):
    :func:`estimate_grasped_vertex` on the markers of an observation in the holding gripper's
    frame (the TCP at the origin), with two consistency checks (extensions of the paper):

    * inextensibility (:meth:`consistent_markers`): cloth bends but does not stretch, so two
      markers farther apart than their geodesic distance cannot both be right; the marker with
      the most such violations is dropped until none is left;
    * trimmed maximum likelihood: after each estimate the marker with the largest normalised
      residual ``|‖x_i‖ − (1 − c) D[i, v*]| / σ_i`` (``c`` the estimate's shrink) is dropped
      and the estimate repeated while that residual exceeds ``max_residual``.

    Both together drop at most ``max_rejected`` of the markers and never go below
    ``min_markers``. A wrong marker decode or a marker located on the wrong layer otherwise
    pulls the least-squares estimate far off. The paper's plain estimate is
    ``max_residual=None, stretch_tolerance=None, target_sigma=None``.

    Parameters
    ----------
    mesh : TshirtMesh
    geodesics : (V, V) array
        Geodesic table of ``mesh`` [m].
    min_markers : int
        Fewer markers than this give no estimate (None), >= :data:`MIN_MARKERS` (the paper's
        tests use at least 4). An observation whose cost is infinite at every vertex (overflow)
        gives none either.
    sigma0, sigma_slope : float
        Noise model of :func:`estimate_grasped_vertex` ([m], [m/m]); default
        :data:`DEFAULT_SIGMA0`, :data:`DEFAULT_SIGMA_SLOPE` (the hanging model).
    shrink : float or (2,) tuple of float
        Fixed shrink or a nuisance range (:func:`estimate_grasped_vertex`); default
        :data:`DEFAULT_SHRINK_RANGE`. The simulator passes its own calibration
        (:func:`clothfold.sim.calibration.marker_estimator`).
    max_residual : float or None
        Rejection threshold on the normalised residual (``None``: no rejection).
    max_rejected : float
        Largest fraction of the markers that may be rejected, in [0, 1) (both checks
        together).
    stretch_tolerance : float or None
        Slack [m] of the inextensibility check (``None``: no check).
    target_sigma : float or None
        Spread [m] of the prior around the vertex the holding gripper aimed at, when the caller
        passes ``target_vertex`` (:func:`grasp_target_prior`; an extension: maximum a
        posteriori). ``None`` ignores ``target_vertex`` (the paper's estimate).
    pair_model : mapping or None
        Keyword arguments of :func:`estimate_held_pair` for :meth:`estimate_pair` (any of
        :data:`PAIR_MODEL_KEYS`); ``None`` or a missing key: that function's default. The
        two-gripper model has its own noise: the shirt hangs between two grippers, not from one.
    """

    mesh: TshirtMesh
    geodesics: NDArray[np.floating]
    min_markers: int = 4
    sigma0: float = DEFAULT_SIGMA0
    sigma_slope: float = DEFAULT_SIGMA_SLOPE
    shrink: float | tuple[float, float] = DEFAULT_SHRINK_RANGE
    max_residual: float | None = 3.0
    max_rejected: float = 0.25
    stretch_tolerance: float | None = 0.03
    target_sigma: float | None = DEFAULT_TARGET_SIGMA
    pair_model: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.mesh, TshirtMesh):
            raise InvalidInputError(f"mesh: expected a TshirtMesh, got {type(self.mesh).__name__}")
        n = len(self.mesh.vertices)
        D = as_array(self.geodesics, "geodesics")
        if D.shape != (n, n):
            raise InvalidInputError(
                f"geodesics: expected shape ({n}, {n}) (the mesh's table), got {D.shape}"
            )
        if D.min() < 0:
            raise InvalidInputError(f"geodesics: expected distances >= 0, got {float(D.min())}")
        self.geodesics = D
        m = self.min_markers
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < MIN_MARKERS:
            raise InvalidInputError(
                f"min_markers: expected an integer >= {MIN_MARKERS} (fewer markers cannot "
                f"identify a vertex), got {m!r}"
            )
        check_positive(self.sigma0, "sigma0")
        check_nonnegative(self.sigma_slope, "sigma_slope")
        shrink_grid(self.shrink)
        if self.max_residual is not None:
            check_positive(self.max_residual, "max_residual")
        if self.stretch_tolerance is not None:
            check_nonnegative(self.stretch_tolerance, "stretch_tolerance")
        if self.target_sigma is not None:
            check_positive(self.target_sigma, "target_sigma")
        if not 0.0 <= check_real(self.max_rejected, "max_rejected") < 1.0:
            raise InvalidInputError(
                f"max_rejected: expected a value in [0, 1), got {self.max_rejected!r}"
            )
        if self.pair_model is not None:
            self.pair_model = _check_pair_model(self.pair_model)

    def estimate_pair(
        self,
        obs_a: Observation,
        obs_b: Observation,
        *,
        prior_cost: tuple[ArrayLike | None, ArrayLike | None] | None = None,
    ) -> PairEstimate | None:
        """Both held vertices at once, from the two grippers' observations (verification).

        The observations are each gripper's part of one presentation (in its own frame; the
        markers nearer to it, :func:`~clothfold.perception.markers_nearer_to_holder`); together
        they are every marker seen. :func:`estimate_held_pair` with ``pair_model`` scores every
        pair of vertices; ``prior_cost`` is passed on (e.g. the scan estimate of the gripper
        that held the shirt alone before).

        Returns
        -------
        PairEstimate or None
            None with fewer than ``min_markers`` markers of the mesh in both together.
        """
        from .transforms import transform_points

        priors = _pair_priors(prior_cost, len(self.mesh.vertices))  # checked before the try
        ids, X = [], []
        grippers = []
        for name, obs in (("obs_a", obs_a), ("obs_b", obs_b)):
            for attr in ("marker_ids", "marker_positions", "gripper_pose"):
                if not hasattr(obs, attr):
                    raise InvalidInputError(
                        f"{name}: expected an Observation with {attr!r}, got {type(obs).__name__}"
                    )
            T = as_array(obs.gripper_pose, f"{name}.gripper_pose", (4, 4))
            i = as_array(obs.marker_ids, f"{name}.marker_ids", dtype=np.int64).reshape(-1)
            P = as_array(obs.marker_positions, f"{name}.marker_positions").reshape(-1, 3)
            keep = np.isin(i, np.asarray(self.mesh.marker_ids))
            ids.append(i[keep])
            X.append(transform_points(T, P[keep]))
            grippers.append(T[:3, 3])
        all_ids = np.concatenate(ids)
        if len(all_ids) < self.min_markers:
            return None
        try:
            return estimate_held_pair(
                np.concatenate(X),
                self.mesh.marker_vertex_array(all_ids),
                np.stack(grippers),
                self.geodesics,
                prior_cost=priors,
                **(self.pair_model or {}),
            )
        except InvalidInputError:  # overflow: no pair is more likely than another
            return None

    def consistent_markers(
        self, positions: NDArray[np.float64], vertices: NDArray[np.int64]
    ) -> NDArray[np.bool_]:
        """(K,) markers kept by the inextensibility check (see the class notes).

        Two markers are inconsistent when they are farther apart than their geodesic distance
        plus ``stretch_tolerance``. The marker with the most such violations is dropped until
        none is left, at most ``max_rejected`` of them.

        Parameters
        ----------
        positions : (K, 3) ndarray of float
            Marker positions [m].
        vertices : (K,) ndarray of int
            Their mesh vertices.
        """
        positions = as_points(positions, "positions", min_len=0)
        vertices = as_indices(vertices, "vertices", len(self.mesh.vertices))
        check_same_length(positions=positions, vertices=vertices)
        keep = np.ones(len(vertices), bool)
        if self.stretch_tolerance is None or len(vertices) < 3:
            return keep
        with np.errstate(over="ignore"):  # farther than any geodesic: inconsistent anyway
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

        Parameters
        ----------
        obs : Observation
            Markers in the holding gripper's frame; ids not on the mesh are ignored.
        target_vertex : int, optional
            The vertex the holding gripper aimed at when it grasped (None after a pick-up or
            when unknown); see ``target_sigma``.

        Returns
        -------
        VertexEstimate or None
            ``n_markers`` counts the markers kept after the rejection; None with fewer than
            ``min_markers`` markers, or when the cost is infinite at every vertex.
        """
        prior = None
        if target_vertex is not None and self.target_sigma is not None:
            v = as_index(target_vertex, "target_vertex", len(self.mesh.vertices))
            prior = grasp_target_prior(self.geodesics[v], self.target_sigma)
        for attr in ("marker_ids", "marker_positions"):
            if not hasattr(obs, attr):
                raise InvalidInputError(
                    f"obs: expected an Observation with {attr!r}, got {type(obs).__name__}"
                )
        ids = as_array(obs.marker_ids, "obs.marker_ids", dtype=np.int64).reshape(-1)
        X = as_array(obs.marker_positions, "obs.marker_positions")
        if X.size != 3 * len(ids):
            raise InvalidInputError(
                f"obs.marker_positions: expected shape ({len(ids)}, 3), got {X.shape}"
            )
        X = X.reshape(-1, 3)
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
            cost, _ = _cost(
                X[keep],
                np.zeros(3),
                np.asarray(D[keep], dtype=np.float64),
                float(self.sigma0),
                float(self.sigma_slope),
                shrink_grid(self.shrink),
                False,
                prior,
            )
            if not np.isfinite(cost).any():
                return None  # overflow: no vertex is more likely than another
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
            r = np.abs(d_eukl - (1.0 - est.shrink) * dg) / (self.sigma0 + self.sigma_slope * dg)
            r[~keep] = -np.inf
            worst = int(np.argmax(r))
            if r[worst] <= self.max_residual:
                return est
            keep[worst] = False
            limit -= 1


@dataclass(frozen=True, eq=False)
class PairEstimate:
    """Joint estimate of the vertices held by two grippers (paper Sec. III-B step 7).

    An extension of the paper: the shirt hangs between both grippers, and the pair of held
    vertices is estimated at once under :func:`estimate_held_pair`'s two-support model.
    """

    vertices: tuple[int, int]
    """The most likely (gripper a, gripper b) held vertices."""
    cost: NDArray[np.float64]
    """(V, V) negative log-likelihood of every pair (rows: gripper a), up to a constant."""
    n_markers: int
    """Markers used."""

    def posterior(self) -> NDArray[np.float64]:
        """(V, V) normalised joint posterior over the pairs (uniform prior)."""
        w = np.exp(-(self.cost - self.cost.min()))
        return w / w.sum()

    def marginals(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The (V,) posterior of each gripper's held vertex (the joint one, summed)."""
        p = self.posterior()
        return p.sum(axis=1), p.sum(axis=0)

    def mass_at(self, shoulders: ArrayLike, geodesics: ArrayLike, radius: float) -> float:
        """Posterior probability that the grippers hold two different ``shoulders``.

        Gripper a within ``radius`` (geodesic) of one shoulder and gripper b within it of the
        other, either way round: the verification's decision statistic.

        Parameters
        ----------
        shoulders : (2,) array_like of int
            The shoulder vertices.
        geodesics : (V, V) array_like of float
            The geodesic table [m].
        radius : float
            Tolerance [m], >= 0.
        """
        n = self.cost.shape[0]
        D = as_array(geodesics, "geodesics", (n, n))
        sh = as_indices(shoulders, "shoulders", n)
        if sh.shape != (2,) or sh[0] == sh[1]:
            raise InvalidInputError(f"shoulders: expected two different vertices, got {sh}")
        r = check_nonnegative(radius, "radius")
        near0, near1 = D[sh[0]] <= r, D[sh[1]] <= r
        p = self.posterior()
        both = p[np.ix_(near0, near1)].sum() + p[np.ix_(near1, near0)].sum()
        overlap = p[np.ix_(near0 & near1, near0 & near1)].sum()  # counted twice when r is large
        return float(both - overlap)


PAIR_OUTLIER_COST = 4.5
"""Most a single marker adds to :func:`estimate_held_pair`'s cost (a 3σ residual): a wrong
decode or a marker located on the wrong layer cannot outweigh the others."""


PAIR_MODEL_KEYS = ("sigma0", "sigma_slope", "shrink", "stretch_sigma", "outlier_cost")
"""The settings of :func:`estimate_held_pair` that :attr:`MarkerEstimator.pair_model` may set."""


def _check_pair_model(model: Any) -> dict[str, Any]:
    """``pair_model`` as a dict of valid :func:`estimate_held_pair` settings."""
    if not isinstance(model, Mapping):
        raise InvalidInputError(
            f"pair_model: expected a mapping of {PAIR_MODEL_KEYS} or None, "
            f"got {type(model).__name__}"
        )
    bad = sorted(str(k) for k in model if k not in PAIR_MODEL_KEYS)
    if bad:
        raise InvalidInputError(f"pair_model: expected keys among {PAIR_MODEL_KEYS}, got {bad}")
    out = dict(model)
    for key in ("sigma0", "stretch_sigma", "outlier_cost"):
        if key in out:
            check_positive(out[key], f"pair_model[{key!r}]")
    if "sigma_slope" in out:
        check_nonnegative(out["sigma_slope"], "pair_model['sigma_slope']")
    if "shrink" in out:
        shrink_grid(out["shrink"])
    return out


def _pair_priors(
    prior_cost: Any, n: int
) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
    """``prior_cost`` of :func:`estimate_held_pair` checked: two (V,) arrays or ``None``."""
    if prior_cost is None:
        return (None, None)
    if not isinstance(prior_cost, tuple | list) or len(prior_cost) != 2:
        raise InvalidInputError(
            f"prior_cost: expected a pair (prior of gripper a, prior of gripper b), got "
            f"{type(prior_cost).__name__}"
            + (f" of length {len(prior_cost)}" if isinstance(prior_cost, tuple | list) else "")
        )
    out: list[NDArray[np.float64] | None] = []
    for k, p in enumerate(prior_cost):
        if p is None:
            out.append(None)
            continue
        a = as_array(p, f"prior_cost[{k}]", (n,), finite=False)
        if np.isnan(a).any() or np.isneginf(a).any() or not np.isfinite(a).any():
            raise InvalidInputError(
                f"prior_cost[{k}]: expected costs in (-inf, inf], finite somewhere, got "
                f"{'NaN' if np.isnan(a).any() else '-inf' if np.isneginf(a).any() else 'all inf'}"
            )
        out.append(a - a.min())
    return out[0], out[1]


def estimate_held_pair(
    marker_positions: ArrayLike,
    marker_vertices: ArrayLike,
    gripper_positions: ArrayLike,
    geodesics: ArrayLike,
    *,
    sigma0: float = DEFAULT_SIGMA0,
    sigma_slope: float = DEFAULT_SIGMA_SLOPE,
    shrink: float | tuple[float, float] = DEFAULT_SHRINK_RANGE,
    stretch_sigma: float = 0.01,
    outlier_cost: float = PAIR_OUTLIER_COST,
    prior_cost: tuple[ArrayLike | None, ArrayLike | None] | None = None,
) -> PairEstimate:
    """Maximum-likelihood pair of vertices held by two grippers, jointly (Sec. III-B step 7).

    The paper estimates "the grasp points of both grippers" while the shirt hangs between them;
    its Sec. V model (a marker's distance to *the* gripper is its geodesic distance to the held
    vertex, shortened by the slack ``c``) is one of cloth hanging from one point. Here both held
    vertices ``(a, b)`` are estimated at once, every pair scored:

    * each marker hangs from the gripper it is nearer to: its distance to that gripper follows
      the Sec. V likelihood (``(1 − c) D``, ``σ = sigma0 + sigma_slope · (1 − c) D``);
    * inextensibility, towards both grippers: a marker farther from a gripper than its geodesic
      distance to that gripper's vertex is penalised (scale ``stretch_sigma``), and so is a pair
      whose geodesic distance is shorter than the grippers' spacing;
    * a marker adds at most ``outlier_cost`` (a wrong decode or a marker on the wrong layer);
    * the slack ``c`` is marginalised over ``shrink`` as in :func:`estimate_grasped_vertex`.

    The coupling is what the two separate estimates (:func:`markers_nearer_to_holder` then
    :func:`estimate_grasped_vertex` per gripper) lack, and the joint posterior gives the
    verification its statistic (:meth:`PairEstimate.mass_at`). An extension of the paper.

    Parameters
    ----------
    marker_positions : (K, 3) array_like of float
        Marker positions [m] in any frame, K >= :data:`MIN_MARKERS`.
    marker_vertices : (K,) array_like of int
        Mesh vertex of each marker.
    gripper_positions : (2, 3) array_like of float
        TCPs of gripper a and gripper b in the same frame [m].
    geodesics : (V, V) array_like of float
        Full geodesic table [m].
    sigma0, sigma_slope, shrink
        As in :func:`estimate_grasped_vertex`.
    stretch_sigma : float
        Scale [m] of the inextensibility penalties, > 0.
    outlier_cost : float
        Cap on one marker's cost, > 0.
    prior_cost : (2,) tuple of (V,) array_like of float or None, optional
        Negative log prior of gripper a's and of gripper b's held vertex (``None``: uniform),
        added to the cost of every pair: e.g. the :attr:`VertexEstimate.cost` of a scan made
        while that gripper alone held the shirt (its held vertex has not changed since). An
        extension: maximum a posteriori.

    Returns
    -------
    PairEstimate

    Examples
    --------
    A strip of five vertices 0.1 m apart held at both ends, 0.3 m apart; the middle markers are
    nearer to one gripper each:

    >>> D = np.abs(np.subtract.outer(np.arange(5), np.arange(5))) * 0.1
    >>> G = [[0, 0, 0], [0.3, 0, 0]]
    >>> X = [[0, 0, -0.1], [0.05, 0, -0.18], [0.3, 0, -0.1]]
    >>> estimate_held_pair(X, [1, 2, 3], G, D, shrink=0.0).vertices
    (0, 4)
    """
    X = as_points(marker_positions, "marker_positions", min_len=MIN_MARKERS)
    D = as_array(geodesics, "geodesics", (None, None), min_len=1)
    n = D.shape[0]
    if D.shape != (n, n):
        raise InvalidInputError(f"geodesics: expected a square (V, V) table, got {D.shape}")
    if D.min() < 0:
        raise InvalidInputError(f"geodesics: expected distances >= 0, got {float(D.min())}")
    mv = as_indices(marker_vertices, "marker_vertices", n, min_len=MIN_MARKERS)
    check_same_length(marker_positions=X, marker_vertices=mv)
    G = as_array(gripper_positions, "gripper_positions", (2, 3))
    s0 = check_positive(sigma0, "sigma0")
    s1 = check_nonnegative(sigma_slope, "sigma_slope")
    ss = check_positive(stretch_sigma, "stretch_sigma")
    cap = check_positive(outlier_cost, "outlier_cost")
    c = shrink_grid(shrink)
    priors = _pair_priors(prior_cost, n)
    xa, xb = G
    spacing = float(np.linalg.norm(xb - xa))
    with np.errstate(over="ignore", invalid="ignore"):
        da = np.linalg.norm(X - xa, axis=1)
        db = np.linalg.norm(X - xb, axis=1)
    on_a = da <= db  # the markers that hang from gripper a
    Dm = D[mv]  # (K, V)
    scale = (1.0 - c)[:, None, None]  # (S, 1, 1)
    # the terms that depend on one gripper's vertex only: (S, V) each, summed over the markers
    # of that gripper, and the stretch towards the other gripper (independent of c)

    def own(d: NDArray[np.float64], rows: NDArray[np.bool_]) -> NDArray[np.float64]:
        r = scale * Dm[rows][None]  # (S, k, V)
        e = (d[rows][None, :, None] - r) / (s0 + s1 * r)
        return np.asarray(e)

    def stretch(d: NDArray[np.float64], rows: NDArray[np.bool_]) -> NDArray[np.float64]:
        return np.asarray((np.maximum(d[rows][:, None] - Dm[rows], 0.0) / ss) ** 2)  # (k, V)

    with np.errstate(over="ignore", invalid="ignore"):
        # markers on a: own residual (depends on a, c) + stretch towards b (depends on b)
        ea = own(da, on_a)  # (S, ka, V)
        eb = own(db, ~on_a)  # (S, kb, V)
        xa_b = stretch(db, on_a)  # (ka, V): their distance to b against D[., b]
        xb_a = stretch(da, ~on_a)  # (kb, V)
        # each marker's cost: 0.5 * (own^2 + stretch to the other), capped; the cap couples a
        # and b per marker, so the pair is scored in chunks of a
        cost = np.empty((n, n))
        S = len(c)
        chunk = max(1, 4_000_000 // max(1, S * len(mv) * n))
        for lo in range(0, n, chunk):
            hi = min(n, lo + chunk)
            ta = 0.5 * (ea[:, :, lo:hi, None] ** 2 + xa_b[None, :, None, :])  # (S, ka, Ca, V)
            tb = 0.5 * (eb[:, :, None, :] ** 2 + xb_a[None, :, lo:hi, None])  # (S, kb, Ca, V)
            per_c = np.minimum(ta, cap).sum(axis=1) + np.minimum(tb, cap).sum(axis=1)
            per_c = np.where(np.isnan(per_c), np.inf, per_c)
            cost[lo:hi] = _marginalise(per_c)[0]
        cost += 0.5 * (np.maximum(spacing - D, 0.0) / ss) ** 2  # the grippers' spacing
        if priors[0] is not None:
            cost += priors[0][:, None]
        if priors[1] is not None:
            cost += priors[1][None, :]
    cost = np.where(np.isnan(cost), np.inf, cost)
    if not np.isfinite(cost).any():
        raise InvalidInputError(
            "marker_positions, gripper_positions: every pair has an infinite cost (overflow)"
        )
    cost.setflags(write=False)
    a, b = np.unravel_index(int(np.argmin(cost)), cost.shape)
    return PairEstimate(vertices=(int(a), int(b)), cost=cost, n_markers=len(mv))
