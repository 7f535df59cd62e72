"""Example 01 — where is the gripper holding the shirt? (paper Sec. V, Fig. 2(b)).

Loads the packaged T-shirt mesh, computes its geodesic distance table, simulates the markers seen
while the shirt hangs from one gripper (the paper's model: every marker straight below the
gripper, at a distance equal to or a little less than its geodesic distance to the held vertex,
plus noise), estimates the held vertex by maximum likelihood, prints the geodesic error and saves
a picture of the geodesic field and of the estimate's cost over the flat shirt, front and back
panels side by side.

Needs only the core install plus matplotlib (the ``viz`` or ``test`` extra); no simulator.

    python examples/01_estimate_grasped_vertex.py --out out_01 --seed 3
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.tri import Triangulation

from clothfold.estimation import MIN_MARKERS, estimate_grasped_vertex, simulate_hanging_markers
from clothfold.garment import load_tshirt_mesh
from clothfold.geodesic import mesh_geodesics


def _panel_triangulations(mesh, gap: float):
    """Front (as seen from the front) and back (as seen from behind, mirrored) triangulations."""
    V, F = mesh.vertices, mesh.faces
    y = V[F, 1]
    front = np.all(y <= 0, axis=1) & np.any(y < 0, axis=1)
    back = np.all(y >= 0, axis=1) & np.any(y > 0, axis=1)
    width = V[:, 0].max() - V[:, 0].min()
    x_back = -V[:, 0] + width + gap  # seen from behind: the wearer's left is on the left
    return (
        Triangulation(V[:, 0], V[:, 2], F[front]),
        Triangulation(x_back, V[:, 2], F[back]),
        x_back,
    )


def _draw(ax, tris, values, title, cmap, label):
    front, back, _ = tris
    lo, hi = float(values.min()), float(values.max())
    for tri in (front, back):
        im = ax.tripcolor(tri, values, shading="gouraud", cmap=cmap, vmin=lo, vmax=hi)
        ax.triplot(tri, color="k", lw=0.15, alpha=0.3)
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal")
    ax.set_axis_off()
    plt.colorbar(im, ax=ax, fraction=0.025, pad=0.01, label=label)


def _mark(ax, mesh, tris, vertices, **style):
    """Plot vertices on the panel(s) they belong to (seam vertices on both)."""
    V = mesh.vertices
    x_back = tris[2]
    v = np.asarray(vertices)
    on_front = V[v, 1] <= 0
    on_back = V[v, 1] >= 0
    ax.scatter(V[v[on_front], 0], V[v[on_front], 2], **style)
    style = {k: s for k, s in style.items() if k != "label"}
    ax.scatter(x_back[v[on_back]], V[v[on_back], 2], **style)


def main(argv: Sequence[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("clothfold_example_01"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--markers", type=int, default=8, help="number of markers seen (>= 3)")
    parser.add_argument("--held-vertex", type=int, default=None, help="default: random")
    parser.add_argument("--method", choices=["heat", "fmm"], default="heat")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)

    t0 = time.perf_counter()
    mesh = load_tshirt_mesh()
    t1 = time.perf_counter()
    D = mesh_geodesics(mesh, args.method)
    t2 = time.perf_counter()
    print(
        f"mesh: {mesh.n_vertices} vertices, {len(mesh.faces)} faces, {len(mesh.marker_ids)} "
        f"markers, edge {mesh.edge_length * 100:.1f} cm (loaded in {t1 - t0:.2f} s)"
    )
    print(f"geodesic table ({args.method}): {D.shape[0]} x {D.shape[1]} in {t2 - t1:.2f} s")

    held = int(rng.integers(mesh.n_vertices)) if args.held_vertex is None else int(args.held_vertex)
    n_seen = min(max(MIN_MARKERS, args.markers), len(mesh.marker_ids))
    seen_ids = np.sort(rng.choice(mesh.marker_ids, n_seen, replace=False))
    seen_vertices = mesh.marker_vertex_array(seen_ids)
    obs = simulate_hanging_markers(D, held, seen_vertices, rng=rng)
    print(f"true held vertex: {held}; markers seen: {seen_ids.tolist()}")

    t3 = time.perf_counter()
    est = estimate_grasped_vertex(
        obs.marker_positions, obs.marker_vertices, obs.gripper_position, D[obs.marker_vertices]
    )
    t4 = time.perf_counter()
    error = float(D[held, est.vertex])
    top, prob = est.top(5)
    print(
        f"estimated vertex: {est.vertex} in {(t4 - t3) * 1e3:.2f} ms; next best: "
        f"{top[1:].tolist()}; posterior of the top 5: {np.round(prob, 2).tolist()}"
    )
    print(
        f"posterior mass within one edge of the estimate: "
        f"{est.mass_within(D, mesh.edge_length):.2f}; entropy {est.entropy:.2f} nats; the slack "
        f"(shrink) at the estimate: {est.shrink:.3f}"
    )
    print(f"geodesic error: {error:.4f} m ({error / mesh.edge_length:.2f} edge lengths)")
    d_sh = D[est.vertex, list(mesh.shoulder_vertices)]
    side = ("left", "right")[int(np.argmin(d_sh))]
    print(f"the estimate is {d_sh.min():.3f} m from the {side} shoulder")

    args.out.mkdir(parents=True, exist_ok=True)
    tris = _panel_triangulations(mesh, gap=0.1)
    fig, axes = plt.subplots(2, 1, figsize=(9, 8.5))
    _draw(
        axes[0],
        tris,
        D[held],
        f"geodesic distance from the held vertex {held} (front | back seen from behind)",
        "viridis",
        "m",
    )
    cost = np.log10(est.cost - est.cost.min() + 1e-3)
    _draw(
        axes[1],
        tris,
        cost,
        f"estimate's cost, log10(cost − min + 1e-3); {n_seen} markers; error {error * 100:.1f} cm",
        "magma_r",
        "log10",
    )
    for ax in axes:
        _mark(ax, mesh, tris, seen_vertices, c="w", edgecolors="k", s=25, label="markers seen")
        _mark(ax, mesh, tris, [held], marker="*", c="lime", edgecolors="k", s=160, label="true")
        _mark(ax, mesh, tris, [est.vertex], marker="x", c="r", s=80, label="estimate")
        _mark(
            ax,
            mesh,
            tris,
            list(mesh.shoulder_vertices),
            marker="s",
            facecolors="none",
            edgecolors="c",
            s=60,
            label="shoulders",
        )
    axes[0].legend(loc="lower center", ncol=4, fontsize=8, bbox_to_anchor=(0.5, -0.12))
    fig.tight_layout()
    path = args.out / "estimate.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"saved {path}")
    return {
        "held_vertex": held,
        "estimate": est.vertex,
        "error_m": error,
        "edge_length": float(mesh.edge_length),
        "figure": str(path),
    }


if __name__ == "__main__":
    main()
