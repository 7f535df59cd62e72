"""Core benchmark: mesh build, geodesic tables (heat / fast marching) and held-vertex estimation.

Prints one JSON object. Timings are medians of ``--repeats`` runs; run single-threaded:

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_core.py

* ``mesh_build_s``: ``build_tshirt_mesh()`` (default size and edge length), median of repeated
  calls; ``mesh_build_first_call_s`` includes the one-off marker-texture layout.
* ``geodesic``: per backend (and per refinement level), the time to build the solver and compute
  the table from every marker vertex and both shoulders to all vertices, and its relative error
  against the exact MMP oracle (pygeodesic) over vertices more than three edge lengths from the
  source; plus the full (V, V) table time.
* ``estimate``: median latency of one ``estimate_grasped_vertex`` call.
* ``hit_rate``: on the paper's hanging model (``simulate_hanging_markers`` defaults), the fraction
  of trials whose estimate is within one edge length (geodesically) of the true vertex, for the
  defaults, the paper's zero-shift model and a small sigma grid; the "exact_truth" variant draws
  the observations from the exact geodesic distances and estimates with the heat table.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from pygeodesic.geodesic import PyGeodesicAlgorithmExact

from clothfold.estimation import (
    DEFAULT_SHRINK_RANGE,
    DEFAULT_SIGMA0,
    DEFAULT_SIGMA_SLOPE,
    estimate_grasped_vertex,
    simulate_hanging_markers,
)
from clothfold.garment import build_tshirt_mesh
from clothfold.geodesic import GeodesicSolver, clear_geodesic_cache, mesh_geodesics


def _median_time(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def _rel_error(D, E, min_dist):
    far = min_dist < E
    rel = np.abs(D - E)[far] / E[far]
    bias = (D - E)[far] / E[far]
    return {
        "mean_rel_err": float(rel.mean()),
        "p95_rel_err": float(np.percentile(rel, 95)),
        "max_rel_err": float(rel.max()),
        "mean_signed_rel_err": float(bias.mean()),
    }


def _hit_rate(trials, D, el, **kw):
    hits = np.array(
        [
            D[
                o.held_vertex,
                estimate_grasped_vertex(
                    o.marker_positions,
                    o.marker_vertices,
                    o.gripper_position,
                    D[o.marker_vertices],
                    **kw,
                ).vertex,
            ]
            <= el + 1e-9
            for o in trials
        ]
    )
    k = np.array([len(o.marker_vertices) for o in trials])
    return {
        "all": float(hits.mean()),
        "k=4": float(hits[k == 4].mean()),
        "k>=6": float(hits[k >= 6].mean()),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    out = {}

    t0 = time.perf_counter()
    build_tshirt_mesh()  # the first call also lays out the marker texture (cached per size)
    first_build_s = time.perf_counter() - t0
    build_s, mesh = _median_time(build_tshirt_mesh, min(args.repeats, 3))
    V, F = mesh.vertices, mesh.faces
    el = float(mesh.edge_length)
    markers = mesh.marker_vertex_array(mesh.marker_ids)
    sources = np.unique(np.concatenate([markers, list(mesh.shoulder_vertices)]))
    out["mesh"] = {
        "n_vertices": int(mesh.n_vertices),
        "n_faces": len(F),
        "n_markers": len(markers),
        "edge_length": el,
    }
    out["mesh_build_s"] = build_s
    out["mesh_build_first_call_s"] = first_build_s

    t0 = time.perf_counter()
    oracle = PyGeodesicAlgorithmExact(V, F)
    exact = np.stack([oracle.geodesicDistances(np.array([s]), None)[0] for s in sources])
    oracle_s = time.perf_counter() - t0

    geo = {"n_sources": len(sources), "oracle_exact_s": oracle_s}
    for method in ("heat", "fmm"):
        for refine in (1, 0):

            def table(method=method, refine=refine):
                return GeodesicSolver(V, F, method, refine=refine).distances(sources)

            t, D = _median_time(table, args.repeats)
            geo[f"{method}_refine{refine}"] = {"table_s": t, **_rel_error(D, exact, 3 * el)}

    def full_table():
        clear_geodesic_cache()
        return mesh_geodesics(mesh)

    t_full, D = _median_time(full_table, args.repeats)
    geo["full_VxV_heat_s"] = t_full
    out["geodesic"] = geo

    # one estimate (K = 8 markers), median latency
    obs = simulate_hanging_markers(D, 10, markers[:8], rng=rng)
    G = np.ascontiguousarray(D[obs.marker_vertices])
    lat = []
    for _ in range(max(200, 50 * args.repeats)):
        t0 = time.perf_counter()
        estimate_grasped_vertex(obs.marker_positions, obs.marker_vertices, obs.gripper_position, G)
        lat.append(time.perf_counter() - t0)
    out["estimate"] = {"n_markers": 8, "median_s": float(np.median(lat))}

    # hit rate on the hanging model
    trials = []
    for _ in range(args.trials):
        held = int(rng.integers(mesh.n_vertices))
        seen = rng.choice(markers, int(rng.integers(4, 13)), replace=False)
        trials.append(simulate_hanging_markers(D, held, seen, rng=rng))
    hit = {
        "trials": args.trials,
        "markers_seen": "uniform 4..12",
        "criterion": "geodesic error <= edge_length",
        "defaults": {
            "sigma0": DEFAULT_SIGMA0,
            "sigma_slope": DEFAULT_SIGMA_SLOPE,
            "shrink": list(DEFAULT_SHRINK_RANGE),
            **_hit_rate(trials, D, el),
        },
        "paper_shrink0": _hit_rate(trials, D, el, shrink=0.0),
        "paper_shrink0_log_sigma": _hit_rate(trials, D, el, shrink=0.0, log_sigma_term=True),
        "grid": {
            f"sigma0={s0},slope={s1}": _hit_rate(trials, D, el, sigma0=s0, sigma_slope=s1)["all"]
            for s0 in (0.005, 0.01, 0.02)
            for s1 in (0.02, 0.05, 0.1)
        },
    }
    # observations from exact distances, estimates with the heat table
    truth = D.copy()
    pos = np.searchsorted(sources, markers)
    truth[:, markers] = exact[pos].T
    truth[markers, :] = exact[pos]
    exact_trials = []
    for o in trials:
        exact_trials.append(
            simulate_hanging_markers(truth, o.held_vertex, o.marker_vertices, rng=rng)
        )
    hit["exact_truth_heat_estimate"] = _hit_rate(exact_trials, D, el)
    out["hit_rate"] = hit
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
