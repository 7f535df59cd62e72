"""Simulated grasping: what is between the pads, what gets attached, what the gripper senses.

Paper Sec. VI-B models the gripper as two finger boxes, a palm box and the *space box* between the
fingers, which must contain cloth for a grasp to work; Sec. VI-C / VII-A label real grasps from
the fingertip pressure sensors and the gripper opening after closing. The simulator does the same
with ground truth:

* :func:`cloth_in_closing_region` finds the cloth surface inside the space box. The mesh is coarse
  next to the pads (vertices a few centimetres apart), so the test is on triangles (an exact,
  vectorised separating-axis triangle–box test), not vertices; the vertices of the crossing
  triangles form the patch that gets attached (never a single vertex: a single ``connect`` carries
  no torque, ``docs/simulator.md``).
  It also counts the cloth layers: distinct sheets met by rays along the closing axis, and the
  connected components of the crossing triangles. For the default grasp model (a fingertip
  pinch, :mod:`clothfold.sim.hands`) it measures the share of the pad area with cloth between
  the pads (``pad_cover``: a grazed edge covers little) and finds the triangles the pads squeeze
  (one per layer, where the ray nearest the pads' middle meets the cloth).
* :func:`sensed_opening` is the gripper's opening after closing on those layers
  (layers × layer thickness), the PR2's success signal.
* :class:`GraspSlots` attaches the patch to the gripper through the pre-declared ``connect``
  equalities of the scene (retargeted at run time) and releases it.

Deviation from the paper: the grasp is kinematic (equality constraints), not friction between
pads; friction-only grasps of a flex needed per-case tuning (``docs/simulator.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from clothfold._validation import as_array, as_indices, as_rotation, as_vector, check_positive
from clothfold.errors import InvalidInputError

__all__ = [
    "ClosingRegionContents",
    "GraspSlots",
    "PAD_RAYS",
    "closing_region_box",
    "cloth_in_closing_region",
    "sensed_opening",
    "triangles_intersect_box",
]


def triangles_intersect_box(triangles: ArrayLike, half_extents: ArrayLike) -> NDArray[np.bool_]:
    """Which triangles intersect an axis-aligned box centred at the origin.

    Exact separating-axis test (Akenine-Möller 2001): the 3 box axes, the triangle normal and the
    9 cross products of triangle edges with box axes, vectorised over all triangles.

    Parameters
    ----------
    triangles : (F, 3, 3) array_like of float
        Triangle corners in the box frame [m].
    half_extents : (3,) array_like of float
        Box half sizes, all > 0 [m].

    Returns
    -------
    (F,) ndarray of bool
        True where the triangle and the (closed) box share a point.
    """
    T = as_array(triangles, "triangles", (None, 3, 3))
    h = as_vector(half_extents, "half_extents")
    if np.any(h <= 0):
        raise InvalidInputError(f"half_extents: expected values > 0, got {h.tolist()}")
    if len(T) == 0:
        return np.zeros(0, dtype=bool)
    e = np.stack([T[:, 1] - T[:, 0], T[:, 2] - T[:, 1], T[:, 0] - T[:, 2]], axis=1)  # (F,3,3)
    n = np.cross(e[:, 0], e[:, 1])  # (F,3)
    eye = np.eye(3)
    cross = np.cross(e[:, :, None, :], eye[None, None, :, :]).reshape(len(T), 9, 3)
    axes = np.concatenate([np.broadcast_to(eye, (len(T), 3, 3)), n[:, None, :], cross], axis=1)
    proj = np.einsum("fak,fvk->fav", axes, T)  # (F, 13, 3)
    r = np.abs(axes) @ h  # (F, 13)
    tol = 1e-12
    separated = (proj.min(axis=2) > r + tol) | (proj.max(axis=2) < -r - tol)
    return ~separated.any(axis=1)


def closing_region_box(
    opening: float, *, finger_length: float = 0.045, finger_height: float = 0.02
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The space box between the pads, in the gripper (TCP) frame.

    Parameters
    ----------
    opening : float
        Distance between the pads [m], > 0.
    finger_length, finger_height : float
        Finger box length along the approach axis ``x`` and height along ``z`` [m].

    Returns
    -------
    center : (3,) ndarray
        Box centre in the gripper frame, ``(-finger_length / 2, 0, 0)`` [m].
    half_extents : (3,) ndarray
        ``(finger_length / 2, opening / 2, finger_height / 2)`` [m].
    """
    o = check_positive(opening, "opening")
    L = check_positive(finger_length, "finger_length")
    H = check_positive(finger_height, "finger_height")
    return np.array([-L / 2, 0.0, 0.0]), np.array([L / 2, o / 2, H / 2])


@dataclass(frozen=True)
class ClosingRegionContents:
    """The cloth inside a gripper's closing region (ground truth)."""

    faces: NDArray[np.int64]
    """(K,) triangles crossing the space box."""
    vertices: NDArray[np.int64]
    """(N,) sorted unique vertices of those triangles (what gets attached, before slot limits)."""
    n_layers: int
    """Distinct cloth sheets met along the closing axis (max over a grid of rays)."""
    n_components: int
    """Connected components (shared vertices) of the crossing triangles."""
    pad_cover: float = 0.0
    """Share of the pad area with cloth between the pads (rays along the closing axis through a
    :data:`PAD_RAYS` grid of the pad rectangle that meet cloth), 0 to 1."""
    pad_vertices: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    """(M,) sorted unique vertices of the triangles pinched: those that the ray nearest the
    pads' middle which meets cloth passes through, one per layer — the cloth the pads squeeze, as
    fine as the mesh resolves it (what a ``"pads"`` grasp attaches,
    :class:`clothfold.sim.config.SkillConfig`)."""

    @property
    def empty(self) -> bool:
        """No cloth between the pads."""
        return self.faces.size == 0


def _ray_hits(
    tri: NDArray[np.float64], half: NDArray[np.float64], P: NDArray[np.float64]
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Rays along the box ``y`` axis through the points ``P`` (``(R, 2)`` as ``(x, z)``).

    Returns ``(hit, y)``, both ``(R, K)``: whether ray ``r`` meets triangle ``k`` between the
    pads (``|y| <= half[1]``) and where (box frame).
    """
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ax, az = a[:, 0], a[:, 2]
    d1 = b[:, [0, 2]] - a[:, [0, 2]]
    d2 = c[:, [0, 2]] - a[:, [0, 2]]
    det = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]  # (K,)
    ok = np.abs(det) > 1e-14
    px = P[:, None, 0] - ax[None]
    pz = P[:, None, 1] - az[None]
    eps = 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):  # edge-on triangles: det 0, not ok
        u = (px * d2[None, :, 1] - pz * d2[None, :, 0]) / det[None]
        v = (d1[None, :, 0] * pz - d1[None, :, 1] * px) / det[None]
        hit = ok[None] & (u >= -eps) & (v >= -eps) & (u + v <= 1 + eps)  # (R,K)
        y = a[None, :, 1] + u * (b[None, :, 1] - a[None, :, 1])
        y = y + v * (c[None, :, 1] - a[None, :, 1])
        hit &= np.abs(y) <= half[1] + 1e-9
    return hit, y


def _count_layers(
    tri: NDArray[np.float64], half: NDArray[np.float64], n_x: int = 5, n_z: int = 3
) -> int:
    """Max number of distinct sheets that rays along the box y axis meet (box frame)."""
    if len(tri) == 0:
        return 0
    xs = np.linspace(-half[0], half[0], n_x + 2)[1:-1]
    zs = np.linspace(-half[2], half[2], n_z + 2)[1:-1]
    P = np.stack(np.meshgrid(xs, zs, indexing="ij"), axis=-1).reshape(-1, 2)  # (R,2) as (x,z)
    hit, y = _ray_hits(tri, half, P)
    best = 0
    for r in range(len(P)):
        ys = np.sort(y[r, hit[r]])
        if ys.size:
            best = max(best, 1 + int(np.count_nonzero(np.diff(ys) > 1e-3)))
    return best


PAD_RAYS = (9, 5)
"""Rays across the pad area (along the approach axis, along the finger height) that measure
:attr:`ClosingRegionContents.pad_cover` and find the pinched triangles: one per 5 mm × 4 mm cell
of the default 45 × 20 mm pad."""


def _pad_cover(
    tri: NDArray[np.float64], half: NDArray[np.float64]
) -> tuple[float, NDArray[np.bool_]]:
    """Share of the pad area with cloth between the pads, and the triangles pinched.

    Rays along the closing axis through the centres of a :data:`PAD_RAYS` grid of cells over the
    pad rectangle (box frame). Returns ``(cover, pinched)``: the share of rays that meet a
    triangle between the pads, and which of ``tri`` the ray nearest the pads' middle that meets
    cloth passes through (one triangle per layer there: the cloth the pads squeeze).
    """
    if len(tri) == 0:
        return 0.0, np.zeros(0, dtype=bool)
    n_x, n_z = PAD_RAYS
    xs = -half[0] + (np.arange(n_x) + 0.5) * (2 * half[0] / n_x)
    zs = -half[2] + (np.arange(n_z) + 0.5) * (2 * half[2] / n_z)
    P = np.stack(np.meshgrid(xs, zs, indexing="ij"), axis=-1).reshape(-1, 2)
    hit, y = _ray_hits(tri, half, P)
    met = hit.any(axis=1)
    pinched = np.zeros(len(tri), dtype=bool)
    if not met.any():
        return 0.0, pinched
    r = int(np.argmin(np.where(met, np.einsum("rk,rk->r", P, P), np.inf)))
    k = np.flatnonzero(hit[r])
    k = k[np.argsort(y[r, k], kind="stable")]
    # One triangle per layer: a ray along a shared edge meets both of its triangles.
    first = np.concatenate([[True], np.diff(y[r, k]) > 1e-3])
    pinched[k[first]] = True
    return float(np.mean(met)), pinched


def cloth_in_closing_region(
    vertices: ArrayLike,
    faces: ArrayLike,
    tcp_position: ArrayLike,
    tcp_rotation: ArrayLike,
    opening: float,
    *,
    finger_length: float = 0.045,
    finger_height: float = 0.02,
) -> ClosingRegionContents:
    """The cloth surface inside the closing region of a gripper (paper Sec. VI-B space box).

    Parameters
    ----------
    vertices : (V, 3) array_like of float
        Cloth vertex positions, world [m].
    faces : (F, 3) array_like of int
        Cloth triangles.
    tcp_position : (3,) array_like of float
        Gripper TCP, world [m].
    tcp_rotation : (3, 3) array_like of float
        Columns: approach, closing and finger-height axes (world).
    opening : float
        Distance between the pads when closing starts [m].
    finger_length, finger_height : float
        Finger box size along the approach and height axes [m].

    Returns
    -------
    ClosingRegionContents
        Crossing triangles, their vertices, the number of layers and of components, the share of
        the pad area with cloth between the pads and the vertices of the cloth under the pads.
    """
    X = as_array(vertices, "vertices", (None, 3), min_len=1)
    F = as_indices(np.asarray(faces).reshape(-1), "faces", len(X))
    if np.asarray(faces).ndim != 2 or np.asarray(faces).shape[1] != 3:
        raise InvalidInputError(f"faces: expected shape (F, 3), got {np.asarray(faces).shape}")
    F = F.reshape(-1, 3)
    p = as_vector(tcp_position, "tcp_position")
    R = as_rotation(tcp_rotation, "tcp_rotation")
    center, half = closing_region_box(
        opening, finger_length=finger_length, finger_height=finger_height
    )
    local = (X - p) @ R - center  # box frame
    # Cheap prefilter: triangles whose bounding box misses the box cannot cross it.
    tri = local[F]
    near = np.all(tri.min(axis=1) <= half, axis=1) & np.all(tri.max(axis=1) >= -half, axis=1)
    cand = np.flatnonzero(near)
    hit = cand[triangles_intersect_box(tri[cand], half)]
    if hit.size == 0:
        return ClosingRegionContents(np.zeros(0, np.int64), np.zeros(0, np.int64), 0, 0)
    verts = np.unique(F[hit])
    cover, pinched = _pad_cover(tri[hit], half)
    pad_verts = np.unique(F[hit[pinched]]).astype(np.int64)
    # Components: faces joined through shared vertices.
    k = len(hit)
    rows = np.repeat(np.arange(k), 3)
    cols = np.searchsorted(verts, F[hit].reshape(-1))
    inc = coo_matrix((np.ones(3 * k), (rows, cols)), shape=(k, len(verts))).tocsr()
    n_comp, _ = connected_components(inc @ inc.T, directed=False)
    n_layers = max(_count_layers(tri[hit], half), 1)
    return ClosingRegionContents(
        hit.astype(np.int64), verts.astype(np.int64), n_layers, n_comp, cover, pad_verts
    )


def sensed_opening(n_layers: int, layer_thickness: float, *, max_opening: float = 0.09) -> float:
    """Opening of the gripper after closing on ``n_layers`` cloth layers [m].

    The PR2 senses a grasp from its gripper encoder (paper Sec. VI-C): the fingers stop on the
    cloth. ``n_layers * layer_thickness``, at most ``max_opening``; 0 for an empty grasp.
    """
    if isinstance(n_layers, bool) or int(n_layers) != n_layers or n_layers < 0:
        raise InvalidInputError(f"n_layers: expected an integer >= 0, got {n_layers!r}")
    t = check_positive(layer_thickness, "layer_thickness")
    mo = check_positive(max_opening, "max_opening")
    return float(min(int(n_layers) * t, mo))


class GraspSlots:
    """The pre-declared ``connect`` equalities of one gripper, retargeted at grasp time.

    Parameters
    ----------
    model : mujoco.MjModel
        The compiled scene.
    gripper_body : int
        Body id of the gripper (``body1`` of every slot).
    slots : (S,) array_like of int
        Equality ids of the gripper's ``connect`` slots.
    vert_body : (V,) array_like of int
        Body id of every cloth vertex.
    """

    def __init__(
        self, model: mujoco.MjModel, gripper_body: int, slots: ArrayLike, vert_body: ArrayLike
    ) -> None:
        self._m = model
        self._body = int(gripper_body)
        self._slots = as_indices(slots, "slots", model.neq, min_len=1)
        self._vert_body = as_indices(vert_body, "vert_body", model.nbody, min_len=1)
        self._held = np.zeros(0, np.int64)

    @property
    def capacity(self) -> int:
        """Number of slots (the most vertices one grasp holds)."""
        return len(self._slots)

    @property
    def held(self) -> NDArray[np.int64]:
        """(N,) cloth vertices attached now."""
        return self._held.copy()

    def attach(
        self, data: mujoco.MjData, vertices: ArrayLike, tcp: ArrayLike | None = None
    ) -> None:
        """Attach ``vertices`` where they are now to the gripper (replaces any earlier grasp).

        Parameters
        ----------
        data : mujoco.MjData
            Simulation state (positions up to date: after :func:`mujoco.mj_fwdPosition`).
        vertices : (N,) array_like of int
            Cloth vertices, ``3 <= N <= capacity`` (a patch, never one vertex).
        tcp : (4, 4) array_like of float, optional
            The gripper pose to anchor against (default: the body pose in ``data``).
        """
        v = as_indices(vertices, "vertices", len(self._vert_body))
        if not 3 <= len(v) <= self.capacity:
            raise InvalidInputError(
                f"vertices: expected between 3 and {self.capacity} vertices, got {len(v)}"
            )
        if tcp is None:
            p = np.array(data.xpos[self._body])
            R = np.array(data.xmat[self._body]).reshape(3, 3)
        else:
            T = as_array(tcp, "tcp", (4, 4))
            p, R = T[:3, 3], T[:3, :3]
        self.release(data)
        v = np.sort(v)
        pos = np.array(data.flexvert_xpos)[v]
        anchors = (pos - p) @ R
        eq = self._slots[: len(v)]
        self._m.eq_obj1id[eq] = self._body
        self._m.eq_obj2id[eq] = self._vert_body[v]
        self._m.eq_data[eq, :] = 0.0
        self._m.eq_data[eq, 0:3] = anchors
        data.eq_active[eq] = 1
        self._held = v

    @property
    def anchors(self) -> NDArray[np.float64]:
        """(N, 3) anchor of every held vertex in the gripper frame [m] (order of :attr:`held`)."""
        return np.array(self._m.eq_data[self._slots[: len(self._held)], 0:3])

    def set_anchors(self, anchors: ArrayLike) -> None:
        """Move the anchors of the held vertices (gripper frame, order of :attr:`held`) [m]."""
        A = as_array(anchors, "anchors", (len(self._held), 3))
        self._m.eq_data[self._slots[: len(self._held)], 0:3] = A

    def restore(self, held: ArrayLike) -> None:
        """Record ``held`` as attached, the model's slot equalities being restored already.

        For :func:`clothfold.sim.state.restore_state`: the equality targets, anchors and
        ``eq_active`` come back with the saved model fields and MuJoCo state.
        """
        v = as_indices(held, "held", len(self._vert_body))
        if len(v) > self.capacity:
            raise InvalidInputError(
                f"held: expected at most {self.capacity} vertices, got {len(v)}"
            )
        self._held = np.sort(v)

    def release(self, data: mujoco.MjData) -> None:
        """Deactivate every slot."""
        data.eq_active[self._slots] = 0
        self._held = np.zeros(0, np.int64)

    def tracking_error(self, data: mujoco.MjData) -> float:
        """Largest distance between a held vertex and its anchor on the gripper [m] (0 if none)."""
        n = len(self._held)
        if n == 0:
            return 0.0
        eq = self._slots[:n]
        p = np.array(data.xpos[self._body])
        R = np.array(data.xmat[self._body]).reshape(3, 3)
        target = p + np.array(self._m.eq_data[eq, 0:3]) @ R.T
        verts = np.array(data.xpos[self._m.eq_obj2id[eq]])
        return float(np.max(np.linalg.norm(target - verts, axis=1)))
