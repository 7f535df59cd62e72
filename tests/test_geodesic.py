import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from clothfold.errors import InvalidInputError
from clothfold.geodesic import (
    GeodesicSolver,
    check_mesh,
    clear_geodesic_cache,
    geodesic_distances,
    geodesic_table,
    mesh_geodesics,
)


def grid(n=15, size=1.0, jitter=0.0, rng=0):
    """Flat n×n vertex grid in the x–y plane, split into right triangles."""
    rng = np.random.default_rng(rng)
    t = np.linspace(0.0, size, n)
    X, Y = np.meshgrid(t, t, indexing="ij")
    V = np.stack([X.ravel(), Y.ravel(), np.zeros(n * n)], axis=1)
    if jitter:
        inner = (V[:, 0] > 0) & (V[:, 0] < size) & (V[:, 1] > 0) & (V[:, 1] < size)
        V[inner, :2] += rng.uniform(-jitter, jitter, (inner.sum(), 2)) * size / (n - 1)
    idx = np.arange(n * n).reshape(n, n)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    F = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return V, F


def sphere(level=3):
    m = trimesh.creation.icosphere(level)
    return np.asarray(m.vertices), np.asarray(m.faces, dtype=np.int64)


class _Mesh:
    def __init__(self, V, F):
        self.vertices, self.faces = V, F


# --- known answers -------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["heat", "fmm"])
def test_sphere_great_circle_distance(method):
    V, F = sphere(3)
    src = [0, 17, 300]
    D = geodesic_distances(V, F, src, method=method)
    exact = np.arccos(np.clip(V[src] @ V.T, -1.0, 1.0))  # unit sphere
    far = exact > 0.2
    rel = np.abs(D - exact)[far] / exact[far]
    assert D.shape == (3, len(V)) and D.dtype == np.float64
    assert rel.mean() < 0.02
    assert np.all(D[np.arange(3), src] == 0.0)


@pytest.mark.parametrize("method", ["heat", "fmm"])
def test_flat_grid_is_euclidean(method):
    V, F = grid(15)
    src = [0, 7 * 15 + 7]  # a corner and the centre
    D = geodesic_distances(V, F, src, method=method)
    exact = np.linalg.norm(V[src][:, None] - V[None], axis=2)
    far = exact > 3 * (1.0 / 14)
    rel = np.abs(D - exact)[far] / exact[far]
    assert rel.mean() < 0.04  # a coarse 15 × 15 grid: measured 3.2 % heat, 1.7 % fmm


def test_heat_and_fmm_agree_and_solver_reuse():
    V, F = sphere(3)
    heat = GeodesicSolver(V, F, "heat")
    fmm = GeodesicSolver(V, F, "fmm")
    a = heat.distances([3, 4, 5])
    b = fmm.distances(np.array([3, 4, 5]))
    assert heat.n_vertices == len(V)
    far = b > 0.2
    assert np.mean(np.abs(a - b)[far] / b[far]) < 0.05  # heat is low, fmm high (notes §1.2)
    # a second query on the same solver gives the same field
    np.testing.assert_allclose(heat.distances([4])[0], a[1], rtol=1e-12, atol=1e-12)
    # a scalar source works too
    assert fmm.distances(5).shape == (1, len(V))


def test_rigid_motion_and_scale_invariance():
    V, F = sphere(2)
    R = Rotation.random(random_state=np.random.default_rng(3)).as_matrix()
    D0 = geodesic_distances(V, F, [1, 2])
    D1 = geodesic_distances(2.0 * V @ R.T + [1.0, -2.0, 0.5], F, [1, 2])
    np.testing.assert_allclose(D1, 2.0 * D0, rtol=1e-6, atol=1e-9)


def test_mesh_geodesics_cached_symmetric_read_only():
    clear_geodesic_cache()
    V, F = grid(6)
    mesh = _Mesh(V, F)
    T = mesh_geodesics(mesh)
    assert T.shape == (36, 36)
    assert mesh_geodesics(mesh) is T
    assert mesh_geodesics(mesh, "fmm") is not T
    np.testing.assert_array_equal(T, T.T)
    assert np.all(np.diag(T) == 0.0)
    with pytest.raises(ValueError):
        T[0, 1] = 1.0
    # equals the mean of the two directions of the solver's rows
    raw = GeodesicSolver(V, F).distances(np.arange(36))
    np.testing.assert_allclose(T, 0.5 * (raw + raw.T))
    assert geodesic_table(mesh) is T
    clear_geodesic_cache()
    assert mesh_geodesics(mesh) is not T


# --- bad meshes and inputs -----------------------------------------------------------------------


def test_check_mesh_accepts_good_mesh_and_converts():
    V, F = grid(4)
    V2, F2 = check_mesh(V.tolist(), F.astype(np.int32))
    assert V2.dtype == np.float64 and F2.dtype == np.int64
    np.testing.assert_array_equal(F2, F)


def test_disconnected_parts():
    V, F = sphere(1)
    V2 = np.concatenate([V, V + np.array([5.0, 0.0, 0.0])])
    F2 = np.concatenate([F, F + len(V)])
    with pytest.raises(InvalidInputError, match="2 disconnected parts"):
        geodesic_distances(V2, F2, [0])


@pytest.mark.parametrize("where", ["trailing", "middle"])
def test_unreferenced_vertex(where):
    V, F = sphere(1)
    if where == "trailing":
        V2, F2 = np.concatenate([V, [[3.0, 3.0, 3.0]]]), F
        first = len(V)
    else:
        V2, F2 = np.concatenate([[[3.0, 3.0, 3.0]], V]), F + 1
        first = 0
    with pytest.raises(InvalidInputError, match=f"not referenced.*vertex {first}"):
        GeodesicSolver(V2, F2, "fmm")


def test_non_manifold_edge():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], float)
    F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    with pytest.raises(InvalidInputError, match=r"non-manifold edge \[0, 1\].*3 faces"):
        check_mesh(V, F)


def test_degenerate_repeated_and_duplicate_faces():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]], float)
    with pytest.raises(InvalidInputError, match="degenerate"):
        check_mesh(V, [[0, 1, 2], [0, 1, 3]])  # 0, 1, 3 are collinear
    with pytest.raises(InvalidInputError, match="three distinct vertices"):
        check_mesh(V, [[0, 1, 2], [1, 3, 3]])
    with pytest.raises(InvalidInputError, match="duplicate faces"):
        check_mesh(V, [[0, 1, 2], [2, 1, 0], [1, 3, 2]])


def test_bad_arrays():
    V, F = grid(3)
    with pytest.raises(
        InvalidInputError, match=r"faces: expected vertex indices in \[0, 9\), got 9"
    ):
        check_mesh(V, np.where(F == 8, 9, F))
    with pytest.raises(InvalidInputError, match=r"faces: expected vertex indices.*got -1"):
        check_mesh(V, np.where(F == 8, -1, F))
    Vn = V.copy()
    Vn[2, 1] = np.nan
    with pytest.raises(InvalidInputError, match="vertices: contains 1 NaN"):
        check_mesh(Vn, F)
    with pytest.raises(InvalidInputError, match=r"vertices: expected shape \(N, 3\)"):
        check_mesh(V[:, :2], F)
    with pytest.raises(InvalidInputError, match="faces: expected at least 1 row"):
        check_mesh(V, np.zeros((0, 3), int))
    with pytest.raises(InvalidInputError, match="faces: expected integer"):
        check_mesh(V, F + 0.5)


@pytest.mark.parametrize("method", ["heat", "fmm"])
def test_bad_sources(method):
    V, F = grid(3)
    s = GeodesicSolver(V, F, method)
    with pytest.raises(InvalidInputError, match=r"sources: expected indices in \[0, 9\), got 9"):
        s.distances([0, 9])
    with pytest.raises(InvalidInputError, match="sources: expected indices >= 0, got -1"):
        s.distances([-1])
    with pytest.raises(InvalidInputError, match="sources: expected at least 1 row"):
        s.distances([])
    with pytest.raises(InvalidInputError, match="sources: expected integer"):
        s.distances([1.5])


def test_bad_options():
    V, F = grid(3)
    with pytest.raises(InvalidInputError, match=r"method: expected one of \['heat', 'fmm'\]"):
        GeodesicSolver(V, F, "dijkstra")
    with pytest.raises(InvalidInputError, match="t_coef: expected a finite value > 0"):
        GeodesicSolver(V, F, t_coef=0.0)
    with pytest.raises(InvalidInputError, match="mesh: expected an object with 'vertices'"):
        mesh_geodesics(np.zeros((3, 3)))
    with pytest.raises(InvalidInputError, match=r"geodesics: expected a square \(V, V\)"):
        geodesic_table(np.zeros((2, 3)))
    with pytest.raises(InvalidInputError, match="geodesics: expected distances >= 0"):
        geodesic_table(-np.ones((3, 3)))


@pytest.mark.parametrize("method", ["heat", "fmm"])
def test_refinement_improves_coarse_sphere(method):
    V, F = sphere(2)  # 162 vertices, coarse
    exact = np.arccos(np.clip(V[[0, 50]] @ V.T, -1.0, 1.0))
    far = exact > 0.4
    err = []
    for refine in (0, 1, 2):
        D = geodesic_distances(V, F, [0, 50], method=method, refine=refine)
        assert D.shape == (2, len(V))
        err.append(np.mean(np.abs(D - exact)[far] / exact[far]))
    assert err[2] < err[1] < err[0]


def test_refine_argument():
    V, F = grid(3)
    for bad in (-1, 4, 1.5, True):
        with pytest.raises(InvalidInputError, match=r"refine: expected an integer in \[0, 3\]"):
            GeodesicSolver(V, F, refine=bad)


# --- the default T-shirt mesh --------------------------------------------------------------------


@pytest.fixture(scope="module")
def tshirt():
    from clothfold.garment import load_tshirt_mesh

    return load_tshirt_mesh()


@pytest.fixture(scope="module")
def tshirt_exact(tshirt):
    from pygeodesic.geodesic import PyGeodesicAlgorithmExact

    rng = np.random.default_rng(11)
    sources = np.concatenate(
        [list(tshirt.shoulder_vertices), rng.choice(tshirt.n_vertices, 4, replace=False)]
    )
    oracle = PyGeodesicAlgorithmExact(tshirt.vertices, tshirt.faces)
    exact = np.stack([oracle.geodesicDistances(np.array([s]), None)[0] for s in sources])
    return sources, exact


@pytest.mark.parametrize("method", ["heat", "fmm"])
def test_default_mesh_accuracy_against_exact(tshirt, tshirt_exact, method):
    sources, exact = tshirt_exact
    D = geodesic_distances(tshirt.vertices, tshirt.faces, sources, method=method)
    far = exact > 3 * tshirt.edge_length
    rel = np.abs(D - exact)[far] / exact[far]
    assert rel.mean() <= 0.02


def test_default_mesh_table(tshirt, tshirt_exact):
    check_mesh(tshirt.vertices, tshirt.faces)
    T = mesh_geodesics(tshirt)
    n = tshirt.n_vertices
    assert T.shape == (n, n) and T.dtype == np.float64
    assert mesh_geodesics(tshirt) is T
    sources, exact = tshirt_exact
    far = exact > 3 * tshirt.edge_length
    assert np.mean(np.abs(T[sources] - exact)[far] / exact[far]) <= 0.02
    left, right = tshirt.shoulder_vertices
    assert sources[0] == left
    np.testing.assert_allclose(T[left, right], exact[0, right], rtol=0.02)


def test_inconsistent_winding_rejected_by_fmm_only():
    V, F = sphere(2)
    flipped = F.copy()
    flipped[::2] = flipped[::2, ::-1]
    with pytest.raises(InvalidInputError, match="inconsistent winding"):
        GeodesicSolver(V, flipped, "fmm")
    with pytest.raises(InvalidInputError, match="inconsistent winding"):
        check_mesh(V, flipped, consistent_winding=True)
    heat = geodesic_distances(V, flipped, [0], method="heat")
    np.testing.assert_allclose(heat, geodesic_distances(V, F, [0], method="heat"), atol=1e-9)


# --- issue 18: fast marching on tiny meshes, non-manifold vertices -------------------------------

TRIANGLE = (np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), np.array([[0, 1, 2]]))
SQUARE = (
    np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]),
    np.array([[0, 1, 2], [1, 3, 2]]),
)


@pytest.mark.parametrize("refine", [0, 1])  # finer, fast marching's own O(h) error shows
@pytest.mark.parametrize("mesh", [TRIANGLE, SQUARE], ids=["triangle", "square"])
@pytest.mark.parametrize("flip", [False, True])
def test_fmm_is_exact_on_tiny_flat_meshes(mesh, refine, flip):
    V, F = mesh
    F = F[:, ::-1] if flip else F
    exact = np.linalg.norm(V[:, None] - V[None], axis=2)  # flat and convex: straight lines
    D = geodesic_distances(V, F, np.arange(len(V)), "fmm", refine=refine)
    np.testing.assert_allclose(D, exact, atol=1e-9)


def test_fmm_on_a_strip_along_its_boundary():
    # a 1 x 0.1 strip of 10 squares: every vertex on the boundary
    n = 11
    x = np.linspace(0.0, 1.0, n)
    V = np.concatenate([np.c_[x, np.zeros(n), np.zeros(n)], np.c_[x, np.full(n, 0.1), np.zeros(n)]])
    i = np.arange(n - 1)
    F = np.concatenate([np.c_[i, i + 1, i + n], np.c_[i + 1, i + n + 1, i + n]])
    exact = np.linalg.norm(V - V[0], axis=1)
    for refine in (0, 1):
        D = geodesic_distances(V, F, [0], "fmm", refine=refine)[0]
        np.testing.assert_allclose(D[:n], exact[:n], atol=1e-9)  # along the boundary edge
        np.testing.assert_allclose(D, exact, rtol=0.1, atol=1e-9)  # across it: measured <= 8 %


def test_bowtie_vertex_is_rejected_before_the_backends():
    # two triangles that share only vertex 0: fast marching refuses it inside potpourri3d
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    F = np.array([[0, 1, 2], [0, 3, 4]])
    with pytest.raises(InvalidInputError, match=r"faces: non-manifold vertex 0 .*2 separate fans"):
        check_mesh(V, F)
    for method in ("heat", "fmm"):
        with pytest.raises(InvalidInputError, match="non-manifold vertex 0"):
            GeodesicSolver(V, F, method)


def test_two_cones_touching_at_a_vertex_are_rejected():
    # two closed fans around vertex 0 (each a pyramid without base): edge counts look manifold
    ring = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    up, down = ring + np.array([0, 0, 1]), ring - np.array([0, 0, 1])
    V = np.concatenate([[[0.0, 0.0, 0.0]], up, down])
    F = [[0, 1 + k, 1 + (k + 1) % 4] for k in range(4)]
    F += [[0, 5 + (k + 1) % 4, 5 + k] for k in range(4)]
    with pytest.raises(InvalidInputError, match="non-manifold vertex 0"):
        check_mesh(V, np.array(F))


def test_manifold_meshes_still_pass_the_vertex_check():
    for V, F in (grid(5), sphere(1), TRIANGLE, SQUARE):
        check_mesh(V, F)


def test_default_tshirt_mesh_passes_the_vertex_check(tshirt):
    check_mesh(tshirt.vertices, tshirt.faces, consistent_winding=True)
