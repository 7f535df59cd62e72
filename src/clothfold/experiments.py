"""Many folding episodes → the paper's Table I, and the field's metrics, as JSON and Markdown.

The paper (Sec. VII-B, Table I) reports, over 20 runs: 18 folded; grasps per run 5.9 on average
(1–15); a share of failed grasps of 0.14 (0.00–0.20); 19 min 6 s per run (5 min 45 s – 45 min 58 s).
:func:`summarise_episodes` computes the same figures from episode records
(:class:`~clothfold.procedure.EpisodeRecord`), plus a 95 % Wilson interval on the success rate,
the failure reasons, the geodesic error of the held-vertex estimates (where the simulator knows
the truth) and the quality of the fold.
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._atomic import write_text_atomic
from ._validation import (
    as_array,
    as_index,
    as_indices,
    as_int,
    check_finite,
    check_nonnegative,
    check_positive,
    check_real,
)
from .errors import InvalidInputError
from .procedure import EpisodeRecord

__all__ = [
    "PAPER_TABLE_I",
    "wilson_interval",
    "summarise_episodes",
    "format_report_markdown",
    "write_report",
    "run_episodes",
    "load_saved_episode",
    "RECORD_FIELDS",
    "fold_quality",
    "fold_outline_fit",
    "strictly_folded",
    "STRICT_IOU",
    "STRICT_OFF_TABLE",
    "fold_top_view",
    "held_at_shoulders",
]

PAPER_TABLE_I: dict[str, Any] = {
    "episodes": 20,
    "successes": 18,
    "grasps_per_run": {"mean": 5.9, "min": 1, "max": 15},
    "failed_grasp_share": {"mean": 0.14, "min": 0.00, "max": 0.20},
    "robot_time_per_run_s": {"mean": 19 * 60 + 6, "min": 5 * 60 + 45, "max": 45 * 60 + 58},
    "scan_time_per_grasp_s": 140.0,
}
"""Bersch et al. 2011, Table I and Sec. VII-B."""


def wilson_interval(successes: int, n: int, *, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    Parameters
    ----------
    successes, n : int
        Successes out of ``n`` trials, ``0 <= successes <= n``.
    confidence : float
        Two-sided confidence level in (0, 1).

    Returns
    -------
    (lo, hi) : tuple of float
        ``(0, 1)`` when ``n == 0``.

    Examples
    --------
    >>> [round(x, 3) for x in wilson_interval(18, 20)]
    [0.699, 0.972]
    """
    n = as_int(n, "n", min=0)
    successes = as_int(successes, "successes", min=0)
    if successes > n:
        raise InvalidInputError(f"successes: expected 0 <= successes <= n, got {successes}/{n}")
    if not 0.0 < check_real(confidence, "confidence", "a value in (0, 1)") < 1.0:
        raise InvalidInputError(f"confidence: expected a value in (0, 1), got {confidence}")
    if n == 0:
        return 0.0, 1.0
    from scipy.stats import norm

    z = float(norm.ppf(0.5 + confidence / 2))
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


_MAX_QUALITY_PIXELS = 2.0**24
"""Largest mask :func:`fold_quality` draws (a cloth of metres at millimetre pixels)."""


STRICT_IOU = 0.6
"""A run counts as folded (strictly) when its fold's IoU with the ideal outline reaches this."""

STRICT_OFF_TABLE = 0.01
"""... and at most this share of the shirt's vertices hangs off the table ("the whole shirt on
the table"; a vertex or two at the edge is allowed)."""


def strictly_folded(
    record: EpisodeRecord | Mapping[str, Any],
    *,
    geodesics: NDArray[np.floating] | None = None,
    shoulders: Sequence[int] | None = None,
    tolerance: float = 0.05,
) -> bool:
    """Whether a run folded the shirt by the strict count (beside ``success``: the fold ran).

    The fold ran, and the final cloth passes the fold check: IoU with the ideal folded outline
    at least :data:`STRICT_IOU` and at most :data:`STRICT_OFF_TABLE` of it off the table
    (:func:`fold_quality`); and, where the run recorded the truth at its last verification (the
    simulator: ``true_held``) and ``geodesics`` and ``shoulders`` are given, each gripper truly
    held a different shoulder (within ``tolerance``, geodesic) when it folded. The paper judged
    its folds by eye; this is clothfold's check.
    """
    r = _as_record(record)
    if not r.get("success"):
        return False
    q = r.get("fold_quality") or {}
    if float(q.get("iou", 0.0)) < STRICT_IOU or float(q.get("off_table", 1.0)) > STRICT_OFF_TABLE:
        return False
    if geodesics is None or shoulders is None:
        return True
    verifies = [st for st in r.get("steps", []) if st.get("kind") == "verify"]
    held = verifies[-1]["info"].get("true_held") if verifies else None
    if not held:
        return True
    G = np.asarray(geodesics)
    sh = as_indices(shoulders, "shoulders", G.shape[0])
    if sh.size != 2:
        raise InvalidInputError(f"shoulders: expected 2 vertices, got {sh.size}")
    return _at_different_shoulders(_as_held(held, "true_held", len(G)), G[sh], tolerance)


def fold_quality(
    vertices: NDArray[np.floating],
    faces: NDArray[np.integer],
    *,
    table_height: float,
    outline_size: tuple[float, float],
    max_height: float = 0.06,
    resolution: float = 0.004,
) -> dict[str, float]:
    """Coverage and IoU of the cloth on the table against an ideal folded outline.

    The triangles lying on the table (every vertex within ``max_height`` above its top) are drawn
    into a top-view mask; the ideal outline, a ``outline_size`` rectangle, is placed at the mask's
    centroid along its principal axes (both ways round; the better is kept), so the score does
    not depend on where or how the shirt was laid down, only on its shape. Field metrics after
    SoftGym / Cloth Funnels (coverage, mask IoU); the paper judged its folds by eye.

    Parameters
    ----------
    vertices : (V, 3) array_like of float
        Cloth vertices, world frame (z up) [m].
    faces : (F, 3) array_like of int
    table_height : float
        z of the table top [m].
    outline_size : (2,) float
        Width and length of the ideal folded shirt [m].
    max_height : float
        Cloth higher than this above the table is not on it [m].
    resolution : float
        Pixel size of the masks [m], at most the smaller side of ``outline_size``.

    Returns
    -------
    dict
        ``iou``, ``coverage`` (share of the ideal outline covered), ``area`` (cloth area on the
        table, top view) [m²], ``on_table`` (share of vertices on the table) and ``off_table``
        (share of vertices more than 2 cm below its top: hanging off the edge).
    """
    return _fold_fit(vertices, faces, table_height, outline_size, max_height, resolution)[0]


def fold_outline_fit(
    vertices: NDArray[np.floating],
    faces: NDArray[np.integer],
    *,
    table_height: float,
    outline_size: tuple[float, float],
    max_height: float = 0.06,
    resolution: float = 0.004,
) -> NDArray[np.float64] | None:
    """The ideal folded outline as :func:`fold_quality` places it: (4, 2) corners [m], or None.

    The rectangle of ``outline_size`` at the centroid of the cloth on the table along its
    principal axes, the better of the two ways round; None when no cloth lies on the table.
    Parameters as :func:`fold_quality`.
    """
    return _fold_fit(vertices, faces, table_height, outline_size, max_height, resolution)[1]


def fold_top_view(
    vertices: NDArray[np.floating],
    faces: NDArray[np.integer],
    *,
    table_height: float,
    outline_size: tuple[float, float],
    path: str | os.PathLike[str] | None = None,
    title: str | None = None,
    ax: Any = None,
) -> Any:
    """Draw the cloth from above with the ideal folded outline; the matplotlib figure.

    Parameters
    ----------
    vertices : (V, 3) array_like of float
        Cloth vertices, world frame (z up) [m].
    faces : (F, 3) array_like of int
    table_height : float
        z of the table top [m]; triangles are shaded by their height above it (cloth more than
        6 cm above, not on the table by the fold check, is drawn pale).
    outline_size : (2,) float
        Width and length of the ideal folded shirt [m] (:func:`clothfold.sim.ideal_fold_outline`).
    path : str or path-like, optional
        Also save the figure there (PNG) and close it.
    title : str, optional
    ax : matplotlib Axes, optional
        Draw into these instead of a new figure.
    """
    try:
        import matplotlib.pyplot as plt
        from matplotlib.collections import PolyCollection
    except ImportError as exc:  # pragma: no cover - depends on the extra
        raise ImportError("fold_top_view needs matplotlib: pip install 'clothfold[viz]'") from exc
    from ._validation import as_points

    V = as_points(vertices, "vertices")
    F = as_array(faces, "faces", (None, 3), dtype=np.int64)
    as_indices(F.ravel(), "faces", len(V))
    top = check_finite(table_height, "table_height")
    fit = fold_outline_fit(V, F, table_height=top, outline_size=outline_size)
    if ax is None:
        fig, ax = plt.subplots(figsize=(4.5, 4.5))
    else:
        fig = ax.figure
    z = V[F].mean(axis=1)[:, 2] - top
    order = np.argsort(z)
    cmap = plt.get_cmap("viridis")
    colours = cmap(np.clip(z[order] / 0.06, 0.0, 1.0))
    colours[z[order] > 0.06, 3] = 0.25
    ax.add_collection(PolyCollection(V[F[order]][:, :, :2], facecolors=colours, edgecolors="none"))
    if fit is not None:
        ax.plot(*np.vstack([fit, fit[:1]]).T, "r-", lw=1.5, label="ideal folded outline")
        ax.legend(loc="upper right", fontsize=7)
    lo, hi = V[:, :2].min(axis=0), V[:, :2].max(axis=0)
    pad = 0.05
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (away from the robot)")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title, fontsize=9)
    if path is not None:
        fig.tight_layout()
        fig.savefig(os.fspath(path), dpi=110)
        plt.close(fig)
    return fig


def _fold_fit(
    vertices: NDArray[np.floating],
    faces: NDArray[np.integer],
    table_height: float,
    outline_size: tuple[float, float],
    max_height: float,
    resolution: float,
) -> tuple[dict[str, float], NDArray[np.float64] | None]:
    import cv2

    from ._raster import fill_union
    from ._validation import as_points

    V = as_points(vertices, "vertices")
    F = as_array(faces, "faces", (None, 3), dtype=np.int64)
    as_indices(F.ravel(), "faces", len(V))
    table_height = check_finite(table_height, "table_height")
    w, h = as_array(outline_size, "outline_size", (2,))
    if not (w > 0 and h > 0):
        raise InvalidInputError(f"outline_size: expected two values > 0, got {[w, h]}")
    max_height = check_nonnegative(max_height, "max_height")
    res = check_positive(resolution, "resolution")
    if res > min(w, h):
        raise InvalidInputError(
            f"resolution: expected a pixel size <= the smaller side of outline_size "
            f"({min(w, h)!r} m), got {resolution!r}"
        )
    on = (V[:, 2] >= table_height - 0.02) & (V[:, 2] <= table_height + max_height)
    tri = F[on[F].all(axis=1)]
    off = float((V[:, 2] < table_height - 0.02).mean())  # hanging off the table's edge
    empty = {
        "iou": 0.0,
        "coverage": 0.0,
        "area": 0.0,
        "on_table": float(on.mean()),
        "off_table": off,
    }
    if len(tri) == 0:
        return empty, None
    xy = V[:, :2]
    lo = xy[on].min(axis=0) - max(w, h)
    span = xy[on].max(axis=0) + max(w, h) - lo  # [m]
    # compared in square metres: span / res overflows for a denormal resolution
    if not float(span[0]) * float(span[1]) <= _MAX_QUALITY_PIXELS * float(res) * float(res):
        raise InvalidInputError(
            f"resolution: {res!r} m is too fine for the mask (cloth on the table spanning "
            f"{span.tolist()} m with the outline_size margin would need "
            f"{float(span[0]) / res * float(span[1]) / res:.3g} pixels, at most "
            f"{_MAX_QUALITY_PIXELS:.3g}); check vertices and outline_size"
        )
    extent = span / res
    size = np.ceil(extent).astype(int) + 1
    mask = np.zeros((size[1], size[0]), np.uint8)
    pix = np.round((xy - lo) / res).astype(np.int32)
    fill_union(mask, pix[tri], 1)  # the union: a folded shirt is layers over layers
    area = float(mask.sum()) * res * res
    ys, xs = np.nonzero(mask)
    pts = np.c_[xs, ys].astype(float)
    c = pts.mean(axis=0)
    evals, evecs = np.linalg.eigh(np.cov((pts - c).T) if len(pts) > 2 else np.eye(2))
    major = evecs[:, int(np.argmax(evals))]
    best: tuple[float, float] = (0.0, 0.0)
    best_quad = None
    for along, across in ((w, h), (h, w)):
        u = major * along / 2 / res
        v = np.array([-major[1], major[0]]) * across / 2 / res
        quad = np.array([c - u - v, c + u - v, c + u + v, c - u + v])
        ideal = np.zeros_like(mask)
        cv2.fillPoly(ideal, [np.round(quad).astype(np.int32)], 1)
        inter = float(np.logical_and(mask, ideal).sum())
        union = float(np.logical_or(mask, ideal).sum())
        cand = (inter / union, inter / max(float(ideal.sum()), 1.0))
        if best_quad is None or cand > best:
            best, best_quad = cand, quad * res + lo
    quality = {
        "iou": best[0],
        "coverage": best[1],
        "area": area,
        "on_table": float(on.mean()),
        "off_table": off,
    }
    return quality, best_quad


def _stats(values: Sequence[float]) -> dict[str, float | None]:
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return {"mean": None, "median": None, "min": None, "max": None}
    return {
        "mean": float(v.mean()),
        "median": float(np.median(v)),
        "min": float(v.min()),
        "max": float(v.max()),
    }


_RECORD_NUMBERS = ("grasps", "failed_grasps", "robot_time", "wall_time")


def _check_record(r: dict[str, Any], name: str) -> None:
    """The fields :func:`summarise_episodes` reads are there and have the right types."""
    missing = [k for k in ("success", "reason", "steps", *_RECORD_NUMBERS) if k not in r]
    if missing:
        raise InvalidInputError(f"{name}: missing field(s) {missing}")
    for k in _RECORD_NUMBERS:
        v = r[k]
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v < 0:
            raise InvalidInputError(f"{name}.{k}: expected a number >= 0, got {v!r}")
    if not isinstance(r["steps"], list | tuple) or not all(
        isinstance(s, Mapping) and "kind" in s for s in r["steps"]
    ):
        raise InvalidInputError(f"{name}.steps: expected a list of dicts with a 'kind'")
    for j, s in enumerate(r["steps"]):
        if s["kind"] == "scan":
            t = s.get("robot_time")
            if isinstance(t, bool) or not isinstance(t, int | float) or not np.isfinite(t):
                raise InvalidInputError(
                    f"{name}.steps[{j}].robot_time: expected a finite number, got {t!r}"
                )
        if s["kind"] == "verify" and not isinstance(s.get("info"), Mapping):
            raise InvalidInputError(f"{name}.steps[{j}].info: expected a dict")


def _as_record(r: EpisodeRecord | Mapping[str, Any]) -> dict[str, Any]:
    if isinstance(r, EpisodeRecord):
        return r.to_dict()
    if isinstance(r, Mapping):
        return dict(r)
    raise InvalidInputError(
        f"records: expected EpisodeRecord or dict items, got {type(r).__name__}"
    )


def summarise_episodes(
    records: Iterable[EpisodeRecord | Mapping[str, Any]],
    *,
    geodesics: NDArray[np.floating] | None = None,
    hit_tolerance: float = 0.05,
    shoulders: Sequence[int] | None = None,
) -> dict[str, Any]:
    """Table I of the paper (and more) from episode records.

    Parameters
    ----------
    records : iterable of EpisodeRecord or dict
        Episodes (``EpisodeRecord.to_dict()`` form accepted, e.g. read back from JSON).
    geodesics : (V, V) array, optional
        Geodesic distances of the mesh; with it, the held-vertex estimates are scored against the
        simulator's true held vertices (error = geodesic distance to the nearest held vertex).
    hit_tolerance : float
        Geodesic error [m] under which an estimate counts as a hit.
    shoulders : sequence of two int, optional
        The mesh's shoulder vertices; with ``geodesics``, each verification (Sec. III-B step 7)
        that recorded the truly held vertices (``true_held``) is scored: truly at the shoulders
        when each gripper holds a vertex within ``hit_tolerance`` of a different shoulder.

    Returns
    -------
    dict
        JSON-friendly summary: ``episodes``, ``successes``, ``success_rate``, ``success_wilson95``,
        ``grasps_per_run``, ``failed_grasp_share`` (per run, and ``pooled``),
        ``robot_time_per_run_s``, ``wall_time_per_run_s``, ``scan_time_per_scan_s``,
        ``failure_reasons``, ``estimation``, ``verification``, ``grasp_aims`` (with ``geodesics``:
        where the successful grasps truly held the shirt against their aimed vertex, overall and
        by how the point was located), ``fold_quality``, and the strict
        count (:func:`strictly_folded`): ``strict_successes``, ``strict_success_rate``,
        ``strict_wilson95``, ``strict_definition``. ``successes`` counts the runs whose fold
        ran (the lenient count).
    """
    if isinstance(records, str | bytes | Mapping) or not isinstance(records, Iterable):
        raise InvalidInputError(
            f"records: expected an iterable of EpisodeRecord or dict, got {type(records).__name__}"
        )
    try:
        items = list(records)
    except TypeError:  # a 0-d array, say
        raise InvalidInputError(
            f"records: expected an iterable of EpisodeRecord or dict, got {type(records).__name__}"
        ) from None
    recs = [_as_record(r) for r in items]
    for i, r in enumerate(recs):
        _check_record(r, f"records[{i}]")
    check_nonnegative(hit_tolerance, "hit_tolerance")
    if geodesics is not None:
        geodesics = as_array(geodesics, "geodesics", (None, None), min_len=1)
        if geodesics.shape[0] != geodesics.shape[1] or geodesics.min() < 0:
            raise InvalidInputError(
                f"geodesics: expected a square (V, V) table of distances >= 0, got shape "
                f"{geodesics.shape}"
            )
    n = len(recs)
    succ = sum(bool(r["success"]) for r in recs)
    grasps = [int(r["grasps"]) for r in recs]
    failed = [int(r["failed_grasps"]) for r in recs]
    shares = [f / g for f, g in zip(failed, grasps, strict=True) if g > 0]
    scans = [s["robot_time"] for r in recs for s in r["steps"] if s["kind"] == "scan"]
    out: dict[str, Any] = {
        "episodes": n,
        "successes": succ,
        "success_rate": succ / n if n else None,
        "success_wilson95": list(wilson_interval(succ, n)),
        "grasps_per_run": _stats(grasps),
        "failed_grasp_share": {
            **_stats(shares),
            "pooled": (sum(failed) / sum(grasps)) if sum(grasps) else None,
        },
        "robot_time_per_run_s": _stats([r["robot_time"] for r in recs]),
        "wall_time_per_run_s": _stats([r["wall_time"] for r in recs]),
        "scan_time_per_scan_s": _stats(scans),
        "failure_reasons": dict(Counter(r["reason"] for r in recs if not r["success"])),
        "seeds": [r.get("seed") for r in recs],
    }
    errors = []
    if geodesics is not None:
        G = geodesics
        for i, r in enumerate(recs):
            for j, e in enumerate(r.get("estimates") or []):
                where = f"records[{i}].estimates[{j}]"
                if not isinstance(e, Mapping):
                    raise InvalidInputError(f"{where}: expected a dict, got {type(e).__name__}")
                true = e.get("true_vertices")
                if true is not None and len(as_indices(true, f"{where}.true_vertices", len(G))):
                    v = as_index(e.get("vertex"), f"{where}.vertex", len(G))
                    t = as_indices(true, f"{where}.true_vertices", len(G))
                    errors.append(float(np.min(G[v, t])))
    out["estimation"] = {
        "n": len(errors),
        "geodesic_error_m": _stats(errors),
        "hit_rate": (float(np.mean(np.asarray(errors) <= hit_tolerance)) if errors else None),
        "hit_tolerance_m": hit_tolerance,
    }
    out["verification"] = _verification_figures(recs, geodesics, shoulders, hit_tolerance)
    out["grasp_aims"] = _grasp_aim_figures(recs, geodesics, hit_tolerance)
    strict = sum(
        strictly_folded(r, geodesics=geodesics, shoulders=shoulders, tolerance=hit_tolerance)
        for r in recs
    )
    out["strict_successes"] = strict
    out["strict_success_rate"] = strict / n if n else None
    out["strict_wilson95"] = list(wilson_interval(strict, n))
    out["strict_definition"] = (
        f"fold ran, IoU with the ideal folded outline >= {STRICT_IOU}, at most "
        f"{STRICT_OFF_TABLE:.0%} of the shirt off the table, and (where recorded) each gripper "
        f"truly within {hit_tolerance} m of a different shoulder at the last verification"
    )
    quality = [r["fold_quality"] for r in recs if r.get("fold_quality")]
    keys = sorted({k for q in quality for k in q})
    out["fold_quality"] = {k: _stats([q[k] for q in quality if k in q]) for k in keys}
    return out


def _at_different_shoulders(
    held: Mapping[str, Sequence[int] | None], to_shoulders: NDArray[np.floating], tol: float
) -> bool:
    near = []
    for arm in ("left", "right"):
        v = held.get(arm)
        if v is not None and len(v):
            d = to_shoulders[:, np.asarray(v, dtype=int)].min(axis=1)
        else:
            d = np.full(2, np.inf)
        near.append(d <= tol)
    return bool((near[0][0] and near[1][1]) or (near[0][1] and near[1][0]))


def held_at_shoulders(
    held: Mapping[str, Sequence[int] | None],
    geodesics: ArrayLike,
    shoulders: Sequence[int],
    tolerance: float = 0.05,
) -> bool:
    """Whether each gripper truly holds a different shoulder (the truth behind Sec. III-B step 7).

    Parameters
    ----------
    held : mapping of arm to sequence of int
        The vertices each gripper holds (``SimRobot.truth()["held_vertices"]``).
    geodesics : (V, V) array_like of float
        Geodesic distances of the mesh [m].
    shoulders : (2,) sequence of int
        The shoulder vertices.
    tolerance : float
        A gripper is at a shoulder when one of its held vertices is within this geodesic
        distance of it [m].
    """
    G = as_array(geodesics, "geodesics", (None, None))
    sh = as_indices(shoulders, "shoulders", G.shape[0])
    if sh.size != 2:
        raise InvalidInputError(f"shoulders: expected 2 vertices, got {sh.size}")
    tol = check_nonnegative(tolerance, "tolerance")
    held = _as_held(held, "held", G.shape[1])
    return _at_different_shoulders(held, G[sh], tol)


def _as_held(held: Any, name: str, n_vertices: int) -> dict[str, Any]:
    """``held`` as a dict of arm to an int64 array of vertices (or None), checked."""
    if not isinstance(held, Mapping):
        raise InvalidInputError(
            f"{name}: expected a mapping of arm to vertex ids, got {type(held).__name__}"
        )
    out: dict[str, Any] = {}
    for arm in ("left", "right"):
        v = held.get(arm)
        out[arm] = None if v is None else as_indices(v, f"{name}[{arm!r}]", n_vertices)
        if out[arm] is not None and out[arm].size == 0:
            out[arm] = None
    return out


def _verification_figures(
    recs: Sequence[Mapping[str, Any]],
    geodesics: NDArray[np.floating] | None,
    shoulders: Sequence[int] | None,
    tol: float,
) -> dict[str, Any]:
    steps = [s for r in recs for s in r["steps"] if s["kind"] == "verify"]
    out: dict[str, Any] = {"n": len(steps), "passed": sum(bool(s["info"].get("ok")) for s in steps)}
    if geodesics is None or shoulders is None:
        return out
    G = np.asarray(geodesics)
    sh = as_indices(shoulders, "shoulders", G.shape[0])
    if sh.size != 2:
        raise InvalidInputError(f"shoulders: expected 2 vertices, got {sh.size}")
    truly, passed_truly, passed_not, scored = 0, 0, 0, 0
    for s in steps:
        held = s["info"].get("true_held")
        if not held:
            continue
        scored += 1
        ok_truth = _at_different_shoulders(_as_held(held, "true_held", len(G)), G[sh], tol)
        ok = bool(s["info"].get("ok"))
        truly += ok_truth
        passed_truly += ok and ok_truth
        passed_not += ok and not ok_truth
    out.update(
        scored=scored,
        truly_at_shoulders=truly,
        passed_when_truly=passed_truly,
        passed_when_not=passed_not,
        tolerance_m=tol,
    )
    return out


FAR_GRASP = 0.10
"""A successful grasp holding no cloth within this geodesic distance [m] of its aimed vertex
counts as *far* in :func:`summarise_episodes`' ``grasp_aims``."""


def _grasp_aim_figures(
    recs: Sequence[Mapping[str, Any]], geodesics: NDArray[np.floating] | None, tol: float
) -> dict[str, Any]:
    """Where the successful grasps truly held the shirt against the vertex they aimed at.

    Each ``grasp`` step that succeeded and recorded the truly held vertices (``truth``,
    the simulator) is scored: the geodesic distance from its aimed ``vertex`` to the nearest
    held vertex, overall and by how its point was located (the ``located`` of the last
    reachable ``plan`` step before it: ``"seen"``, ``"cloud"``; ``"scan"`` without it).
    """
    out: dict[str, Any] = {"n": 0, "hit_tolerance_m": tol, "far_m": FAR_GRASP}
    if geodesics is None:
        return out
    G = np.asarray(geodesics)
    errors: list[float] = []
    by: dict[str, list[float]] = {}
    for i, r in enumerate(recs):
        located = "scan"
        for j, s in enumerate(r["steps"]):
            info = s.get("info") or {}
            if s["kind"] == "plan" and info.get("reachable"):
                located = str(info.get("located", "scan"))
            if s["kind"] != "grasp" or not info.get("success"):
                continue
            held = (info.get("truth") or {}).get("held_vertices")
            if held is None or not len(held):
                continue
            where = f"records[{i}].steps[{j}]"
            v = as_index(info.get("vertex"), f"{where}.info.vertex", len(G))
            e = float(np.min(G[v, as_indices(held, f"{where}.info.truth.held_vertices", len(G))]))
            errors.append(e)
            by.setdefault(located, []).append(e)

    def figures(e: list[float]) -> dict[str, Any]:
        a = np.asarray(e)
        return {
            "n": len(e),
            "geodesic_error_m": _stats(e),
            "within_tolerance": float(np.mean(a <= tol)) if len(e) else None,
            "far": int(np.count_nonzero(a > FAR_GRASP)),
        }

    out.update(figures(errors))
    out["by_located"] = {k: figures(v) for k, v in sorted(by.items())}
    return out


def _fmt_time(seconds: float | None) -> str:
    if seconds is None:
        return "–"
    m, s = divmod(round(seconds), 60)
    return f"{m} min {s:02d} s"


def _fmt(x: float | None, digits: int = 2) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def format_report_markdown(summary: Mapping[str, Any], *, title: str = "clothfold") -> str:
    """Markdown: Table I next to the paper's, then the other figures."""
    p = PAPER_TABLE_I
    g, f, t = (
        summary["grasps_per_run"],
        summary["failed_grasp_share"],
        summary["robot_time_per_run_s"],
    )
    lo, hi = summary["success_wilson95"]
    rows = [
        "| | clothfold mean | min | max | paper mean | min | max |",
        "|---|---|---|---|---|---|---|",
        f"| Total number of grasps per run | {_fmt(g['mean'], 1)} | {_fmt(g['min'], 0)} | "
        f"{_fmt(g['max'], 0)} | 5.9 | 1 | 15 |",
        f"| Share of failed grasps | {_fmt(f['mean'])} | {_fmt(f['min'])} | {_fmt(f['max'])} | "
        "0.14 | 0.00 | 0.20 |",
        f"| Duration per run (robot time) | {_fmt_time(t['mean'])} | {_fmt_time(t['min'])} | "
        f"{_fmt_time(t['max'])} | 19 min 06 s | 5 min 45 s | 45 min 58 s |",
    ]
    w = summary["wall_time_per_run_s"]
    lines = [
        f"# {title}: folding experiment",
        "",
        *_strict_lines(summary),
        f"The fold ran in **{summary['successes']} / {summary['episodes']}** runs "
        f"(95 % Wilson interval {lo:.2f}–{hi:.2f}); the paper folded {p['successes']} / "
        f"{p['episodes']} (0.70–0.97), judged by eye.",
        "",
        "Table I (paper Sec. VII-B):",
        "",
        *rows,
        "",
        f"Wall time per run (this machine): mean {_fmt_time(w['mean'])}, median "
        f"{_fmt_time(w['median'])}, max {_fmt_time(w['max'])}. Pooled share of failed grasps: "
        f"{_fmt(f.get('pooled'))}.",
        "",
    ]
    reasons = summary.get("failure_reasons") or {}
    if reasons:
        lines += ["Failures:", ""] + [f"- {k}: {v}" for k, v in sorted(reasons.items())] + [""]
    est = summary.get("estimation") or {}
    if est.get("n"):
        e = est["geodesic_error_m"]
        lines += [
            f"Held-vertex estimates (Sec. V): {est['n']}, geodesic error median "
            f"{100 * e['median']:.1f} cm, mean {100 * e['mean']:.1f} cm; within "
            f"{100 * est['hit_tolerance_m']:.0f} cm: {100 * est['hit_rate']:.0f} %.",
            "",
        ]
    ver = summary.get("verification") or {}
    if ver.get("n"):
        line = f"Verifications (Sec. III-B step 7): {ver['n']}, passed {ver['passed']}"
        if ver.get("scored"):
            t = ver["truly_at_shoulders"]
            line += (
                f"; of the {ver['scored']} scored against the truth (each gripper within "
                f"{100 * ver['tolerance_m']:.0f} cm of a different shoulder), {t} truly at the "
                f"shoulders, of which {ver['passed_when_truly']} passed; "
                f"{ver['passed_when_not']} of the other {ver['scored'] - t} passed"
            )
        lines += [line + ".", ""]
    aims = summary.get("grasp_aims") or {}
    if aims.get("n"):
        parts = ", ".join(
            f"{k} {b['far']} of {b['n']}" for k, b in (aims.get("by_located") or {}).items()
        )
        lines += [
            f"Successful grasps scored against the truth: {aims['n']}; holding cloth within "
            f"{100 * aims['hit_tolerance_m']:.0f} cm of the aimed point: "
            f"{100 * aims['within_tolerance']:.0f} %; more than {100 * aims['far_m']:.0f} cm "
            f"away: {aims['far']} (by how the point was located: {parts}).",
            "",
        ]
    fq = summary.get("fold_quality") or {}
    if fq:
        lines += [
            "Fold quality (mean over folded runs): "
            + ", ".join(f"{k} {_fmt(v['mean'])}" for k, v in fq.items()),
            "",
        ]
    return "\n".join(lines)


def _strict_lines(summary: Mapping[str, Any]) -> list[str]:
    if summary.get("strict_successes") is None:
        return []
    lo, hi = summary["strict_wilson95"]
    return [
        f"Folded, strictly counted: **{summary['strict_successes']} / {summary['episodes']}** "
        f"(95 % Wilson interval {lo:.2f}–{hi:.2f}; {summary['strict_definition']}).",
        "",
    ]


def write_report(
    summary: Mapping[str, Any],
    records: Iterable[EpisodeRecord | Mapping[str, Any]],
    out_dir: str | Path,
    *,
    title: str = "clothfold",
    config: Mapping[str, Any] | None = None,
) -> dict[str, Path]:
    """Write ``report.json`` (summary + every episode) and ``report.md`` into ``out_dir``.

    ``config`` (JSON-ready, e.g. the run's resolved configuration, every field) is stored in
    ``report.json`` under ``"config"``, between the summary and the episodes.
    """
    if config is not None and not isinstance(config, Mapping):
        raise InvalidInputError(f"config: expected a mapping or None, got {type(config).__name__}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    recs = [_as_record(r) for r in records]
    paths = {"json": out / "report.json", "markdown": out / "report.md"}
    report: dict[str, Any] = {"summary": summary}
    if config is not None:
        report["config"] = dict(config)
    report["episodes"] = recs
    write_text_atomic(paths["json"], json.dumps(report, indent=1))
    write_text_atomic(paths["markdown"], format_report_markdown(summary, title=title))
    return paths


def run_episodes(
    episode: Callable[[int], EpisodeRecord],
    seeds: Sequence[int],
    *,
    jobs: int = 1,
    progress: bool = True,
    on_result: Callable[[int, EpisodeRecord], None] | None = None,
    executor: str = "local",
    address: str | None = None,
) -> list[EpisodeRecord]:
    """Run ``episode(seed)`` for every seed, over ``jobs`` processes, with a progress bar.

    ``episode`` must be picklable (a module-level function or a :func:`functools.partial` of one)
    when ``jobs > 1`` or with Ray. Results come back in the order of ``seeds``;
    ``on_result(seed, record)`` is called in this process as soon as each episode ends (e.g. to
    save it, so that a long run that is interrupted keeps the episodes already done:
    ``clothfold fold`` does).

    ``executor="ray"`` runs the episodes as Ray tasks (the ``ray`` extra), ``jobs`` at a time: on
    a private local Ray instance, or on the cluster at ``address`` (or ``RAY_ADDRESS``); the
    results and ``on_result`` calls are the same as with the local pool (docs/cluster.md).

    An episode that raises does not stop the others: every other episode runs, and is handed to
    ``on_result``, and then :class:`~clothfold.errors.EpisodesFailed` names the failed seeds
    (with each traceback in ``errors``). ``KeyboardInterrupt`` stops the run at once.
    """
    import traceback

    from tqdm.auto import tqdm

    from ._ray import check_executor
    from .errors import EpisodesFailed

    seeds = [int(s) for s in seeds]
    jobs = as_int(jobs, "jobs", min=1)
    executor, address = check_executor(executor, address)
    if on_result is not None and not callable(on_result):
        raise InvalidInputError(
            f"on_result: expected a callable or None, got {type(on_result).__name__}"
        )

    def done(seed: int, record: EpisodeRecord) -> None:
        results[seed] = record
        if on_result is not None:
            on_result(seed, record)
        bar.update()

    def failed(seed: int, exc: BaseException) -> None:
        errors[seed] = "".join(traceback.format_exception(exc))
        bar.update()

    bar = tqdm(total=len(seeds), desc="episodes", unit="ep", disable=not progress)
    results: dict[int, EpisodeRecord] = {}
    errors: dict[int, str] = {}
    try:
        if executor == "ray":
            from ._ray import ray_episodes

            ray_episodes(episode, seeds, jobs=jobs, address=address, done=done, failed=failed)
        elif jobs == 1:
            for s in seeds:
                try:
                    record = episode(s)
                except Exception as exc:  # reported with its seed below
                    failed(s, exc)
                    continue
                done(s, record)
        else:
            from concurrent.futures import as_completed

            from ._pool import process_pool

            with process_pool(jobs) as pool:
                futures = {pool.submit(episode, s): s for s in seeds}
                for fut in as_completed(futures):
                    try:
                        record = fut.result()
                    except Exception as exc:  # reported with its seed below
                        failed(futures[fut], exc)
                        continue
                    done(futures[fut], record)
    finally:
        bar.close()
    if errors:
        raise EpisodesFailed(errors, finished=len(results))
    return [results[s] for s in seeds]


RECORD_FIELDS: dict[str, type | tuple[type, ...]] = {
    "success": bool,
    "reason": str,
    "steps": list,
    "grasps": int,
    "failed_grasps": int,
    "robot_time": (int, float),
    "wall_time": (int, float),
    "seed": int,
}
"""The fields (and their JSON types) a saved episode record must have to be reused."""


_MISSING = "<missing>"


def _differences(have: Any, want: Any, path: str = "") -> list[tuple[str, Any, Any]]:
    """The leaves (``"sim.scene.timestep"``) in which two JSON-like dicts differ."""
    if isinstance(have, dict) and isinstance(want, dict):
        out = []
        for k in sorted(set(have) | set(want), key=str):
            sub = f"{path}.{k}" if path else str(k)
            out += _differences(have.get(k, _MISSING), want.get(k, _MISSING), sub)
        return out
    return [] if have == want else [(path, have, want)]


def load_saved_episode(
    path: str | Path, seed: int, config: Mapping[str, Any] | None = None
) -> dict[str, Any] | None:
    """A saved episode record (``clothfold fold``'s ``OUT/episodes/seed_<s>.json``), checked.

    Parameters
    ----------
    path : path-like
        The record's file.
    seed : int
        The seed the file is for; a record of another seed is not reused.
    config : mapping, optional
        The run's configuration; the record must have been made with the same one (its
        ``"config"`` entry, JSON-normalised), else the run is refused.

    Returns
    -------
    dict or None
        The record, without its ``"config"`` entry (a report holds the run's configuration once,
        as for the episodes run now); ``None`` when the file is not a well-formed record of
        ``seed`` (it is then renamed to ``<name>.invalid``, kept for inspection, and the episode
        is to be run again).

    Raises
    ------
    InvalidInputError
        If the record was made with another configuration (naming the file and the fields that
        differ): rerunning would mix configurations in one report.
    """
    p = Path(path)
    try:
        record = json.loads(p.read_text(encoding="utf-8"))
        ok = isinstance(record, dict) and all(
            isinstance(record.get(k), t) and not (t is int and isinstance(record.get(k), bool))
            for k, t in RECORD_FIELDS.items()
        )
        ok = ok and record["seed"] == seed
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        ok = False
    if not ok:
        p.replace(p.with_name(p.name + ".invalid"))
        return None
    if config is not None:
        want = json.loads(json.dumps(dict(config), default=str))
        have = record.get("config")
        if have != want:
            if not isinstance(have, dict):
                raise InvalidInputError(
                    f"{p}: expected an episode record made with this run's configuration, got "
                    "one without a stored configuration; use another --out or remove the file"
                )
            diff = sorted(k for k in set(want) | set(have) if want.get(k) != have.get(k))
            leaves = "; ".join(
                f"{k}: {h!r} in the record, {w!r} now" for k, h, w in _differences(have, want)
            )
            raise InvalidInputError(
                f"{p}: expected an episode record made with this run's configuration, got one "
                f"that differs in {diff} ({leaves}); use another --out or remove the file"
            )
    return {k: v for k, v in record.items() if k != "config"}
