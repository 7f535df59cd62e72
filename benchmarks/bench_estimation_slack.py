"""Held-vertex estimation across garments and slack: fixed shrink against the nuisance range.

Paper Sec. V: the held vertex is the maximum-likelihood vertex given the distances of the
observed markers from the gripper. Hanging cloth bends, so those distances are a little shorter
than the geodesic ones, by an amount (the slack) that depends on the garment and how it hangs.
This benchmark draws observations from the paper's hanging model
(:func:`clothfold.estimation.simulate_hanging_markers`: each marker ``(1 - u) D`` below the
gripper, ``u ~ U(slack)``, in a 10° cone, 5 mm noise) for several slack ranges and three meshes:

* ``shirt``: the packaged T-shirt, its printed markers;
* ``towel``: a flat 0.5 m x 0.8 m sheet (a regular grid, 2.5 cm spacing), random marker vertices;
* ``tube``: an open cylinder (radius 0.1 m, length 0.6 m, about 3 cm edges), random marker
  vertices — a shape the T-shirt generator does not know.

and scores three estimators (:func:`clothfold.estimation.estimate_grasped_vertex`) on the
same trials:

* ``paper``: ``shrink = 0`` (the paper's model);
* ``fixed``: ``shrink = 0.075`` (:data:`~clothfold.estimation.DEFAULT_SHRINK`, the earlier
  default, tuned to slack ``U(0, 0.15)``);
* ``range``: the shrink as a nuisance on :data:`~clothfold.estimation.DEFAULT_SHRINK_RANGE`
  (the default now).

Per case: the hit rate (geodesic error <= one median edge), the median error [cm], and the
calibration of the posterior: the mean posterior mass within one edge of the estimate
(:meth:`~clothfold.estimation.VertexEstimate.mass_within`) beside the hit rate, and the hit rate of
the estimates whose mass is >= 0.5 ("sure") and < 0.5 ("guess"). Prints one JSON object.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_estimation_slack.py --trials 300
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np
import trimesh

from clothfold.estimation import (
    DEFAULT_SHRINK,
    DEFAULT_SHRINK_RANGE,
    estimate_grasped_vertex,
    simulate_hanging_markers,
)
from clothfold.garment import load_tshirt_mesh
from clothfold.geodesic import mesh_geodesics

SLACKS = {"0-5%": (0.0, 0.05), "5-10%": (0.05, 0.10), "10-15%": (0.10, 0.15), "0-15%": (0.0, 0.15)}
ESTIMATORS: dict[str, Any] = {"paper": 0.0, "fixed": DEFAULT_SHRINK, "range": DEFAULT_SHRINK_RANGE}


def towel(width: float = 0.5, height: float = 0.8, spacing: float = 0.025) -> trimesh.Trimesh:
    nx, nz = round(width / spacing) + 1, round(height / spacing) + 1
    x, z = np.meshgrid(np.linspace(0, width, nx), np.linspace(0, height, nz))
    V = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    idx = np.arange(nx * nz).reshape(nz, nx)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    F = np.concatenate(
        [np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)]
    )
    return trimesh.Trimesh(V, F, process=False)


def tube(
    radius: float = 0.1, length: float = 0.6, n_around: int = 21, n_along: int = 21
) -> trimesh.Trimesh:
    t = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    z = np.linspace(0, length, n_along)
    T, Z = np.meshgrid(t, z)
    V = np.stack([radius * np.cos(T).ravel(), radius * np.sin(T).ravel(), Z.ravel()], axis=1)
    idx = np.arange(n_around * n_along).reshape(n_along, n_around)
    a, b = idx[:-1], np.roll(idx[:-1], -1, axis=1)
    c, d = idx[1:], np.roll(idx[1:], -1, axis=1)
    F = np.concatenate(
        [np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)]
    )
    return trimesh.Trimesh(V, F, process=False)


def run(name: str, mesh: Any, markers: np.ndarray, args: argparse.Namespace) -> dict[str, Any]:
    D = mesh_geodesics(mesh)
    V, F = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    edges = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    edge = float(np.median(np.linalg.norm(V[edges[:, 0]] - V[edges[:, 1]], axis=1)))
    rng = np.random.default_rng(args.seed)
    out: dict[str, Any] = {"vertices": len(V), "median_edge_cm": round(100 * edge, 2)}
    for sname, slack in SLACKS.items():
        rows: dict[str, list[tuple[float, float]]] = {e: [] for e in ESTIMATORS}
        for _ in range(args.trials):
            held = int(rng.integers(len(V)))
            seen = rng.choice(markers, int(rng.integers(4, 13)), replace=False)
            obs = simulate_hanging_markers(D, held, seen, rng=rng, slack=slack)
            for e, shrink in ESTIMATORS.items():
                est = estimate_grasped_vertex(
                    obs.marker_positions,
                    obs.marker_vertices,
                    obs.gripper_position,
                    D[obs.marker_vertices],
                    shrink=shrink,
                )
                rows[e].append((float(D[est.vertex, held]), est.mass_within(D, edge)))
        out[sname] = {}
        for e, r in rows.items():
            err = np.array([a for a, _ in r])
            mass = np.array([b for _, b in r])
            hit = err <= edge + 1e-9
            sure = mass >= 0.5
            out[sname][e] = {
                "hit_rate": round(float(hit.mean()), 3),
                "median_error_cm": round(100 * float(np.median(err)), 2),
                "mean_mass_within_edge": round(float(mass.mean()), 3),
                "sure_share": round(float(sure.mean()), 3),
                "hit_rate_sure": round(float(hit[sure].mean()), 3) if sure.any() else None,
                "hit_rate_guess": round(float(hit[~sure].mean()), 3) if (~sure).any() else None,
            }
        print(name, sname, json.dumps({e: out[sname][e]["hit_rate"] for e in rows}), flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--trials", type=int, default=300, help="trials per mesh and slack (300)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    t0 = time.perf_counter()
    shirt = load_tshirt_mesh()
    rng = np.random.default_rng(1)
    meshes = {
        "shirt": (shirt, shirt.marker_vertex_ids),
        "towel": (towel(), None),
        "tube": (tube(), None),
    }
    report: dict[str, Any] = {"trials": args.trials, "markers_seen": "uniform 4..12"}
    for name, (mesh, markers) in meshes.items():
        if markers is None:  # 60 random marker vertices, like a printed grid
            markers = rng.choice(len(mesh.vertices), 60, replace=False)
        report[name] = run(name, mesh, np.asarray(markers), args)
    report["wall_s"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
