"""Greedy selection of the next grasp point (paper Sec. III-B step 4).

"The next grasp point selected by the greedy policy is thus the point with the smallest geodesic
distance to target grasp points (i.e., the shirt shoulders)." The candidates are the mesh vertices
that the current observation can identify — the vertices of the markers seen in the scan. Step 5
falls back to the next best point when no valid grasp pose exists for a point, so the whole
ranking is returned, best first.

Target rule (the paper leaves the details open; this is the rule used here):

* if the held vertex is within ``near_tolerance`` (geodesically) of a shoulder, that shoulder is
  held and the target is the *other* shoulder;
* otherwise (or when the held vertex is unknown) both shoulders are targets and a candidate's
  distance is its distance to the nearer of the two — the paper's "smallest geodesic distance to
  target grasp points";
* candidates within ``min_separation`` of the held vertex are dropped (by default only the held
  vertex itself): grasping where the shirt is already held makes no progress.

A policy is any object with a :meth:`GraspPointPolicy.rank` method; :class:`GreedyPolicy` is the
paper's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import as_index, as_indices, check_nonnegative
from .errors import InvalidInputError
from .estimation import DEFAULT_SHOULDER_TOLERANCE
from .geodesic import geodesic_table

__all__ = [
    "GraspPointRanking",
    "GraspPointPolicy",
    "GreedyPolicy",
    "rank_grasp_points",
]


@dataclass(frozen=True, eq=False)
class GraspPointRanking:
    """Candidate grasp points ranked by geodesic distance to the target shoulder(s)."""

    vertices: NDArray[np.int64]
    """(N,) candidate vertices, best (closest to a target) first; unique."""
    distances: NDArray[np.float64]
    """(N,) geodesic distance [m] of each candidate to its nearest target shoulder."""
    targets: NDArray[np.int64]
    """(T,) the target shoulder vertices (T = 1 or 2)."""
    held_shoulder: int | None
    """Index (0 = first, 1 = second of ``shoulders``) of the shoulder judged held, or None."""
    dropped: NDArray[np.int64]
    """(M,) candidates dropped for lying within ``min_separation`` of the held vertex."""

    def __len__(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def best(self) -> int | None:
        """The best candidate vertex, or None when there is none."""
        return int(self.vertices[0]) if len(self) else None


@runtime_checkable
class GraspPointPolicy(Protocol):
    """What the folding procedure asks of a grasp-point policy (Sec. III-B step 4)."""

    def rank(
        self,
        candidates: ArrayLike,
        held_vertex: int | None,
        shoulders: ArrayLike,
        geodesics: Any,
    ) -> GraspPointRanking:
        """Rank ``candidates`` (vertex ids), best first."""
        ...


def rank_grasp_points(
    candidate_vertices: ArrayLike,
    shoulder_vertices: ArrayLike,
    geodesics: Any,
    *,
    held_vertex: int | None = None,
    near_tolerance: float = DEFAULT_SHOULDER_TOLERANCE,
    min_separation: float = 0.0,
) -> GraspPointRanking:
    """Rank candidate grasp points greedily by geodesic distance to the shoulders (Sec. III-B 4).

    Parameters
    ----------
    candidate_vertices : (N,) array_like of int
        Vertices that the observation identifies (the observed markers' vertices); duplicates
        are merged. May be empty (the ranking is then empty).
    shoulder_vertices : (2,) array_like of int
        The (left, right) shoulder vertices; a repeated vertex means a single target.
    geodesics : (V, V) array_like of float, or a mesh
        Full geodesic table [m] (:func:`clothfold.geodesic.mesh_geodesics`), or a mesh.
    held_vertex : int, optional
        The (estimated) vertex the holding gripper holds; None if unknown.
    near_tolerance : float, optional
        Geodesic distance [m] within which the held vertex counts as holding a shoulder.
        Default 10 cm (:data:`clothfold.estimation.DEFAULT_SHOULDER_TOLERANCE`).
    min_separation : float, optional
        Candidates with geodesic distance <= this to the held vertex are dropped [m]; the default
        0 drops only the held vertex itself. Ignored when ``held_vertex`` is None.

    Returns
    -------
    GraspPointRanking
        Ascending distance; ties broken by the lower vertex id.

    Examples
    --------
    A strip of 5 vertices 0.1 m apart with the shoulders at its ends, held at vertex 0:

    >>> D = np.abs(np.subtract.outer(np.arange(5), np.arange(5))) * 0.1
    >>> r = rank_grasp_points([1, 2, 3], [0, 4], D, held_vertex=0)
    >>> r.vertices.tolist(), r.targets.tolist()
    ([3, 2, 1], [4])
    """
    D = geodesic_table(geodesics, "geodesics")
    n = D.shape[0]
    cand = np.unique(as_indices(candidate_vertices, "candidate_vertices", n))
    sh = as_indices(shoulder_vertices, "shoulder_vertices", n)
    if sh.shape != (2,):
        raise InvalidInputError(
            f"shoulder_vertices: expected shape (2,) (left, right), got {sh.shape}"
        )
    tol = check_nonnegative(near_tolerance, "near_tolerance")
    sep = check_nonnegative(min_separation, "min_separation")
    held_shoulder: int | None = None
    dropped = np.zeros(0, dtype=np.int64)
    targets = np.unique(sh)
    if held_vertex is not None:
        hv = as_index(held_vertex, "held_vertex", n)
        d_held = D[sh, hv]
        i = int(np.argmin(d_held))
        if d_held[i] <= tol:
            held_shoulder = i
            others = np.unique(sh[D[sh, hv] > tol])
            if others.size:
                targets = others
        too_close = D[hv, cand] <= sep
        dropped = cand[too_close]
        cand = cand[~too_close]
    dist = D[np.ix_(targets, cand)].min(axis=0) if cand.size else np.zeros(0)
    order = np.lexsort((cand, dist))
    return GraspPointRanking(
        vertices=cand[order].astype(np.int64),
        distances=dist[order].astype(np.float64),
        targets=targets.astype(np.int64),
        held_shoulder=held_shoulder,
        dropped=dropped.astype(np.int64),
    )


@dataclass(frozen=True)
class GreedyPolicy:
    """The paper's greedy grasp-point policy (Sec. III-B step 4); see :func:`rank_grasp_points`.

    Parameters
    ----------
    near_tolerance : float
        Geodesic distance [m] within which the held vertex counts as a shoulder.
    min_separation : float
        Candidates this close [m] to the held vertex are dropped.
    """

    near_tolerance: float = DEFAULT_SHOULDER_TOLERANCE
    min_separation: float = 0.0

    def __post_init__(self) -> None:
        check_nonnegative(self.near_tolerance, "near_tolerance")
        check_nonnegative(self.min_separation, "min_separation")

    def rank(
        self,
        candidates: ArrayLike,
        held_vertex: int | None,
        shoulders: ArrayLike,
        geodesics: Any,
    ) -> GraspPointRanking:
        """Rank ``candidates`` by geodesic distance to the target shoulder(s), best first.

        Parameters
        ----------
        candidates : (N,) array_like of int
            Candidate vertices.
        held_vertex : int or None
            The estimated held vertex.
        shoulders : (2,) array_like of int
            The (left, right) shoulder vertices.
        geodesics : (V, V) array_like of float, or a mesh
            Full geodesic table [m].

        Returns
        -------
        GraspPointRanking
        """
        return rank_grasp_points(
            candidates,
            shoulders,
            geodesics,
            held_vertex=held_vertex,
            near_tolerance=self.near_tolerance,
            min_separation=self.min_separation,
        )
