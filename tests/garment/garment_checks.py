"""Mesh checks shared by the garment tests (topology, boundary loops)."""

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from clothfold.garment import MIN_TRIANGLE_QUALITY, TshirtMesh, triangle_quality

FLEX_RADIUS = 0.004
"""The simulator's flex collision radius [m] (``SimConfig.radius``)."""


def boundary_loops(faces):
    """Boundary loops as vertex sequences following the faces' boundary half-edges."""
    he = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    pairs = {tuple(e) for e in he.tolist()}
    nxt = {}
    for a, b in he.tolist():
        if (b, a) not in pairs:
            assert a not in nxt, "boundary vertex with two outgoing boundary edges"
            nxt[a] = b
    loops, seen = [], set()
    for start in sorted(nxt):
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen:
            seen.add(v)
            loop.append(v)
            v = nxt[v]
        assert v == start
        loops.append(loop)
    return loops


def same_cycle(a, b):
    a, b = list(a), list(b)
    if len(a) != len(b) or b[0] not in a:
        return False
    i = a.index(b[0])
    return a[i:] + a[:i] == b


def check_topology(m: TshirtMesh):
    V, F = m.vertices, m.faces
    assert V.dtype == np.float64 and V.shape[1] == 3
    assert F.dtype == np.int64 and F.shape[1] == 3
    assert np.array_equal(np.unique(F), np.arange(len(V))), "every vertex is used"
    # one connected component
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    adj = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(len(V), len(V)))
    assert connected_components(adj, directed=False)[0] == 1
    # manifold edges, consistent winding: each directed half-edge once, each edge <= 2 faces
    assert len({tuple(x) for x in e.tolist()}) == len(e)
    und, counts = np.unique(np.sort(e, axis=1), axis=0, return_counts=True)
    assert counts.max() == 2
    assert m.to_trimesh().is_winding_consistent
    # genus 0 with 4 holes: Euler characteristic 2 - 4
    assert len(V) - len(und) + len(F) == -2
    # outward normals: front towards -y, back towards +y
    p = V[F]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert np.all(n[m.face_side == 0, 1] < 0) and np.all(n[m.face_side == 1, 1] > 0)
    # exactly four boundary loops, equal to the openings (same cyclic order)
    loops = boundary_loops(F)
    assert len(loops) == 4
    assert sorted(m.openings) == ["hem", "left_sleeve", "neck", "right_sleeve"]
    for name, opening in m.openings.items():
        assert sum(same_cycle(lp, opening.tolist()) for lp in loops) == 1, name
    # quality, near-uniform edges
    q = triangle_quality(V, F)
    assert q.min() >= MIN_TRIANGLE_QUALITY
    assert q.min() > 0.5
    lengths = np.linalg.norm(V[und[:, 0]] - V[und[:, 1]], axis=1)
    assert abs(np.median(lengths) / m.edge_length - 1) < 0.2
