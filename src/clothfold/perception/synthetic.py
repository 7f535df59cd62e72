"""Procedural test scenes with ground truth for the perception modules.

Not part of the paper: these generators stand in for the camera images of Sec. IV/VI-A so that
marker detection, fold-line detection, lifting and segmentation can be checked against known
answers without a simulator (tests, examples, benchmarks).

* :func:`synthetic_cloth_image` — a flat, lightly textured cloth with ArUco markers (white quiet
  zones, ``DICT_4X4_100``) and thin shadow lines at known angles and offsets (Fig. 3(a)).
* :func:`accordion_curtain` / :func:`render_accordion` — a hanging sheet folded like an accordion
  curtain (vertical folds, a zig-zag seen from above, Fig. 3(c)), ray-cast into an RGB / depth /
  mask :class:`clothfold.interface.View`, with a crease shadow along every fold.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import as_array, as_rng, as_transform, check_positive
from clothfold.errors import InvalidInputError
from clothfold.interface import View
from clothfold.transforms import make_pose

__all__ = [
    "SyntheticImage",
    "SyntheticView",
    "AccordionCurtain",
    "marker_patch",
    "fold_line_endpoints",
    "synthetic_cloth_image",
    "accordion_curtain",
    "look_at",
    "default_intrinsics",
    "render_accordion",
]

_CLOTH_RGB = np.array([214.0, 206.0, 192.0])
_BACKGROUND = 45.0


def marker_patch(marker_id: int, side: int, *, dictionary: str = "DICT_4X4_100") -> NDArray:
    """(side, side) uint8 image of one ArUco marker (black border, 1-bit border width)."""
    from clothfold.perception.markers import aruco_dictionary

    side = int(side)
    if side < 6:
        raise InvalidInputError(f"side: expected >= 6 px, got {side}")
    return np.asarray(
        cv2.aruco.generateImageMarker(
            aruco_dictionary(dictionary), int(marker_id), side, borderBits=1
        )
    )


@dataclass(frozen=True, eq=False, init=False)
class SyntheticView(View):
    """A :class:`~clothfold.interface.View` of a synthetic scene, with the scene's ground truth.

    Test scenes only: the simulator's views carry no truth.
    """

    truth: dict[str, Any]
    """Ground truth of the synthetic scene."""

    def __init__(self, *args: Any, truth: dict[str, Any] | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        object.__setattr__(self, "truth", {} if truth is None else truth)


@dataclass(frozen=True, eq=False)
class SyntheticImage:
    """A synthetic cloth image and its ground truth."""

    image: NDArray[np.uint8]
    """(H, W, 3) RGB image."""
    mask: NDArray[np.bool_]
    """(H, W) cloth pixels."""
    marker_ids: NDArray[np.int64]
    """(K,) ids of the markers drawn."""
    marker_corners: NDArray[np.float64]
    """(K, 4, 2) true corners (top-left, top-right, bottom-right, bottom-left) [px]."""
    fold_lines: NDArray[np.float64]
    """(F, 2, 2) endpoints ``(p0, p1)`` of the drawn shadow lines, clipped to the cloth [px]."""
    fold_params: NDArray[np.float64]
    """(F, 2) ``(angle [deg], offset [px])`` of each line (see :func:`fold_line_endpoints`)."""
    marker_spacing: float = float("nan")
    """Centre-to-centre distance of the marker grid [px]."""
    marker_side: float = float("nan")
    """Marker side length [px]."""


def fold_line_endpoints(
    angle_deg: float, offset: float, shape: tuple[int, int], *, margin: float = 0.0
) -> NDArray[np.float64]:
    """Endpoints of the line with direction ``angle_deg`` and signed ``offset`` from the centre.

    The line passes through ``c + offset * n`` with ``c = ((W-1)/2, (H-1)/2)``, direction
    ``(cos a, sin a)`` in ``(u, v)`` pixels and normal ``n = (-sin a, cos a)``; it is clipped to
    the rectangle ``[margin, W-1-margin] x [margin, H-1-margin]``. Returns (2, 2) ``(p0, p1)``.
    """
    h, w = shape
    a = np.deg2rad(angle_deg)
    d = np.array([np.cos(a), np.sin(a)])
    n = np.array([-np.sin(a), np.cos(a)])
    q = np.array([(w - 1) / 2, (h - 1) / 2]) + offset * n
    lo = np.array([margin, margin])
    hi = np.array([w - 1 - margin, h - 1 - margin])
    crossings = []
    for k in range(2):
        if abs(d[k]) > 1e-12:
            crossings += [(lo[k] - q[k]) / d[k], (hi[k] - q[k]) / d[k]]
    ts = np.array(crossings)
    pts = q + ts[:, None] * d
    inside = np.all((pts >= lo - 1e-9) & (pts <= hi + 1e-9), axis=1)
    t_in = np.sort(ts[inside])
    if len(t_in) < 2:
        raise InvalidInputError(f"offset: the line ({angle_deg}°, {offset} px) misses the image")
    return np.stack([q + t_in[0] * d, q + t_in[-1] * d])


def synthetic_cloth_image(
    shape: tuple[int, int] = (480, 640),
    *,
    folds: Sequence[tuple[float, float]] = (),
    marker_ids: ArrayLike | None = None,
    marker_side: int = 30,
    marker_spacing: int = 84,
    cloth_margin: int = 24,
    shadow_depth: float = 0.35,
    shadow_width: float = 1.4,
    texture: float = 5.0,
    marker_rotation: float = 0.0,
    dictionary: str = "DICT_4X4_100",
    rng: np.random.Generator | int | None = None,
) -> SyntheticImage:
    """A flat textured cloth with ArUco markers and thin shadow lines (fold lines, Sec. VI-A).

    Parameters
    ----------
    shape : (int, int)
        Image size ``(H, W)`` [px].
    folds : sequence of (angle [deg], offset [px])
        Shadow lines, as :func:`fold_line_endpoints`.
    marker_ids : (K,) array_like of int, optional
        Ids drawn row by row on a regular grid (default ``0, 1, 2, ...`` filling the grid).
    marker_side, marker_spacing : int
        Marker side and grid pitch [px]; each marker sits on a white quiet zone.
    cloth_margin : int
        Width of the dark background frame around the cloth [px].
    shadow_depth : float
        Relative darkening at the centre of a shadow line, in (0, 1).
    shadow_width : float
        Standard deviation of the shadow line's Gaussian profile [px].
    texture : float
        Amplitude of the fabric texture noise [grey levels].
    marker_rotation : float
        Rotation of every marker about its centre [deg].
    dictionary : str
        ArUco dictionary.
    rng : numpy.random.Generator or int, optional
        Texture noise.

    Returns
    -------
    SyntheticImage
    """
    rng = as_rng(rng)
    h, w = (int(s) for s in shape)
    if h < 32 or w < 32:
        raise InvalidInputError(f"shape: expected at least (32, 32), got {(h, w)}")
    check_positive(shadow_width, "shadow_width")
    if not 0 <= shadow_depth < 1:
        raise InvalidInputError(f"shadow_depth: expected a value in [0, 1), got {shadow_depth}")
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float64)
    mask = np.zeros((h, w), bool)
    mask[cloth_margin : h - cloth_margin, cloth_margin : w - cloth_margin] = True
    # fabric: light colour, fine blurred noise, a gentle illumination gradient
    noise: NDArray[Any] = np.asarray(
        cv2.GaussianBlur(rng.normal(0.0, 1.0, (h, w)).astype(np.float32), (0, 0), 0.8)
    )
    noise = noise / max(float(noise.std()), 1e-9) * texture
    shade = 1.0 - 0.06 * (uu / w) - 0.04 * (vv / h)
    fabric = shade[..., None] * _CLOTH_RGB + noise[..., None]
    img = np.where(mask[..., None], fabric, _BACKGROUND)

    # markers on a grid, each on a white quiet zone of half a module ring
    cols = np.arange(
        cloth_margin + marker_spacing / 2, w - cloth_margin - marker_side / 2, marker_spacing
    )
    rows = np.arange(
        cloth_margin + marker_spacing / 2, h - cloth_margin - marker_side / 2, marker_spacing
    )
    centres = np.array([(c, r) for r in rows for c in cols], dtype=np.float64)
    if marker_ids is None:
        ids = np.arange(len(centres), dtype=np.int64)
    else:
        ids = np.asarray(marker_ids, dtype=np.int64).ravel()
        if len(ids) > len(centres):
            raise InvalidInputError(
                f"marker_ids: at most {len(centres)} markers fit the grid, got {len(ids)}"
            )
        centres = centres[: len(ids)]
    quiet = marker_side * 0.35
    rot = np.deg2rad(marker_rotation)
    Rm = np.array([[np.cos(rot), -np.sin(rot)], [np.sin(rot), np.cos(rot)]])
    half = marker_side / 2
    corner_offsets = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    corners = np.zeros((len(ids), 4, 2))
    for k, (mid, c) in enumerate(zip(ids, centres, strict=True)):
        patch = marker_patch(int(mid), marker_side, dictionary=dictionary).astype(np.float32)
        big = int(np.ceil(marker_side + 2 * quiet))
        canvas = np.full((big, big), 255.0, np.float32)
        o = (big - marker_side) // 2
        canvas[o : o + marker_side, o : o + marker_side] = patch
        cc = np.array([o + half - 0.5, o + half - 0.5])  # marker centre in the canvas
        # map canvas -> image: rotate about the canvas centre, translate to c; warp only into
        # the region of interest around the marker (premultiplied compositing, zero border)
        r = int(np.ceil(big * 0.75)) + 2
        x0, y0 = int(np.floor(c[0])) - r, int(np.floor(c[1])) - r
        xa, ya = max(x0, 0), max(y0, 0)
        xb, yb = min(x0 + 2 * r + 1, w), min(y0 + 2 * r + 1, h)
        if xb <= xa or yb <= ya:
            corners[k] = c + (corner_offsets @ Rm.T)
            continue
        A = np.hstack([Rm, (c - Rm @ cc - [xa, ya])[:, None]])
        size = (xb - xa, yb - ya)
        warped = cv2.warpAffine(canvas, A, size, flags=cv2.INTER_LINEAR, borderValue=0)
        alpha = cv2.warpAffine(np.ones_like(canvas), A, size, flags=cv2.INTER_LINEAR, borderValue=0)
        roi = img[ya:yb, xa:xb]
        sh = shade[ya:yb, xa:xb, None]
        roi[:] = warped[..., None] * (sh * 0.98) + (1.0 - alpha[..., None]) * roi
        corners[k] = c + (corner_offsets @ Rm.T)

    # shadow lines: multiplicative Gaussian darkening + a soft one-sided penumbra
    params = np.array([(float(a), float(o)) for a, o in folds], dtype=np.float64).reshape(-1, 2)
    lines = np.zeros((len(params), 2, 2))
    factor = np.ones((h, w))
    cx, cy = (w - 1) / 2, (h - 1) / 2
    for f, (ang, off) in enumerate(params):
        a = np.deg2rad(ang)
        t = -np.sin(a) * (uu - cx) + np.cos(a) * (vv - cy) - off
        factor *= 1.0 - shadow_depth * np.exp(-0.5 * (t / shadow_width) ** 2)
        factor *= 1.0 - 0.08 * np.exp(-np.clip(t, 0, None) / 12.0) * (t > 0)
        lines[f] = fold_line_endpoints(ang, off, (h, w), margin=cloth_margin)
    img = np.where(mask[..., None], img * factor[..., None], img)
    img = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    return SyntheticImage(
        image=img,
        mask=mask,
        marker_ids=ids,
        marker_corners=corners,
        fold_lines=lines,
        fold_params=params,
        marker_spacing=float(marker_spacing),
        marker_side=float(marker_side),
    )


# ----------------------------------------------------------------------------------------------
# accordion curtain (3D), ray-cast
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class AccordionCurtain:
    """A sheet hanging in vertical accordion folds (a zig-zag seen from above, Fig. 3(c)).

    Panel ``j`` is the vertical rectangle between the fold columns ``vertices[j]`` and
    ``vertices[j + 1]`` (x-y plane), from ``z_top - height`` to ``z_top``. Folds are the interior
    columns ``vertices[1:-1]``.
    """

    vertices: NDArray[np.float64]
    """(P + 1, 2) x-y positions of the panel edges [m]."""
    z_top: float
    """Height of the top edge [m]."""
    height: float
    """Panel height [m]."""
    panel_width: float
    """Width of each panel along the sheet [m]."""
    marker_ids: dict[int, int] = field(default_factory=dict)
    """Panel index -> id of the marker printed at the panel's centre."""
    marker_side: float = 0.05
    """Marker side length [m]."""

    @property
    def n_panels(self) -> int:
        """Number of panels."""
        return len(self.vertices) - 1

    @property
    def fold_lines(self) -> NDArray[np.float64]:
        """(P - 1, 2, 3) the folds as ``(a_j, b_j)`` rows: a point at the top, direction -z."""
        v = self.vertices[1:-1]
        a = np.column_stack([v, np.full(len(v), self.z_top)])
        b = np.tile([0.0, 0.0, -1.0], (len(v), 1))
        return np.stack([a, b], axis=1)

    def sample(
        self, n_per_panel: int = 400, *, rng: np.random.Generator | int | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Random surface points: (N, 3) positions [m] and (N,) panel index."""
        rng = as_rng(rng)
        pts, lab = [], []
        for j in range(self.n_panels):
            s = rng.uniform(0, 1, n_per_panel)
            z = self.z_top - rng.uniform(0, self.height, n_per_panel)
            xy = self.vertices[j] + s[:, None] * (self.vertices[j + 1] - self.vertices[j])
            pts.append(np.column_stack([xy, z]))
            lab.append(np.full(n_per_panel, j, np.int64))
        return np.concatenate(pts), np.concatenate(lab)

    def panel_point(self, j: int, s: float = 0.5, h: float = 0.5) -> NDArray[np.float64]:
        """Point at fraction ``s`` across panel ``j`` and fraction ``h`` down from the top [m]."""
        xy = self.vertices[j] + s * (self.vertices[j + 1] - self.vertices[j])
        return np.array([xy[0], xy[1], self.z_top - h * self.height])


def accordion_curtain(
    n_panels: int = 5,
    *,
    panel_width: float = 0.12,
    panel_angle: float = 30.0,
    height: float = 0.5,
    z_top: float = 1.2,
    x0: float | None = None,
    marker_ids: Sequence[int] | None = None,
    marker_side: float = 0.05,
) -> AccordionCurtain:
    """An accordion curtain: ``n_panels`` vertical panels at ±``panel_angle`` [deg] to the x axis.

    The curtain is centred on x = 0 (unless ``x0`` gives its left edge) and zig-zags in y between
    0 and ``panel_width * sin(panel_angle)``; the fold angle between neighbouring panels is
    ``180 - 2 * panel_angle`` degrees. ``marker_ids`` puts one marker at each panel's centre.
    """
    if n_panels < 1:
        raise InvalidInputError(f"n_panels: expected >= 1, got {n_panels}")
    wdt = check_positive(panel_width, "panel_width")
    b = np.deg2rad(panel_angle)
    dx, dy = wdt * np.cos(b), wdt * np.sin(b)
    xs = np.arange(n_panels + 1) * dx
    xs = xs - xs[-1] / 2 if x0 is None else xs + x0
    ys = np.where(np.arange(n_panels + 1) % 2 == 0, 0.0, dy)
    ids = {} if marker_ids is None else {j: int(m) for j, m in enumerate(marker_ids)}
    return AccordionCurtain(
        np.column_stack([xs, ys]),
        float(z_top),
        check_positive(height, "height"),
        wdt,
        ids,
        float(marker_side),
    )


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)) -> NDArray:
    """``T_world_camera`` (4, 4) of a camera at ``eye`` looking at ``target`` (along its -z)."""
    e = as_array(eye, "eye", (3,))
    t = as_array(target, "target", (3,))
    u = as_array(up, "up", (3,))
    f = t - e
    if np.linalg.norm(f) < 1e-12:
        raise InvalidInputError("target: must differ from eye")
    z = -f / np.linalg.norm(f)
    x = np.cross(u, z)
    if np.linalg.norm(x) < 1e-9:
        raise InvalidInputError("up: must not be parallel to the viewing direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_pose(np.column_stack([x, y, z]), e)


def default_intrinsics(shape: tuple[int, int] = (480, 640), fovy: float = 45.0) -> NDArray:
    """(3, 3) MuJoCo-style pinhole matrix for an image of ``shape`` and vertical FOV [deg]."""
    h, w = shape
    f = 0.5 * h / np.tan(np.deg2rad(fovy) / 2)
    return np.array([[f, 0.0, (w - 1) / 2], [0.0, f, (h - 1) / 2], [0.0, 0.0, 1.0]])


def render_accordion(
    curtain: AccordionCurtain,
    camera_pose: ArrayLike,
    *,
    intrinsics: ArrayLike | None = None,
    shape: tuple[int, int] = (480, 640),
    light_direction: ArrayLike = (0.3, -1.0, 0.6),
    crease_shadow: float = 0.45,
    crease_width: float = 0.004,
    gripper_pose: ArrayLike | None = None,
    dictionary: str = "DICT_4X4_100",
    rng: np.random.Generator | int | None = None,
) -> SyntheticView:
    """Ray-cast the curtain into a :class:`SyntheticView` (RGB, depth, mask).

    Lambertian shading from ``light_direction`` (towards the light) plus ambient, a crease shadow
    (Gaussian darkening of ``crease_shadow`` and width ``crease_width`` [m] along the sheet) at
    every fold, fabric noise, and the panels' markers. ``truth`` holds ``panel`` (H, W) int (-1 =
    background) and ``fold_lines`` (F, 2, 3).

    Parameters
    ----------
    curtain : AccordionCurtain
        The scene, in its own frame.
    camera_pose : (4, 4) array_like of float
        ``T_curtain_camera``, the camera in the curtain's frame (e.g. from :func:`look_at`).
    intrinsics : (3, 3) array_like of float, optional
        Pinhole matrix [px] (no skew); default :func:`default_intrinsics` of ``shape``.
    shape : (int, int)
        Image size ``(H, W)`` [px].
    light_direction : (3,) array_like of float
        Direction towards the light (normalised here).
    crease_shadow, crease_width : float
        Relative darkening at a fold and its Gaussian width along the sheet [m].
    gripper_pose : (4, 4) array_like of float, optional
        Recorded as the left gripper's pose (``View.gripper_poses["left"]``).
    dictionary : str
        ArUco dictionary of the markers.
    rng : numpy.random.Generator or int, optional
        Fabric noise.

    Returns
    -------
    View
        ``rgb`` (H, W, 3), ``depth`` (H, W) [m] (0 off the curtain), ``mask`` (H, W), the
        intrinsics and the two poses.
    """
    rng = as_rng(rng)
    T_curtain_camera = as_transform(camera_pose, "camera_pose")
    h, w = shape
    K = (
        default_intrinsics(shape)
        if intrinsics is None
        else as_array(intrinsics, "intrinsics", (3, 3))
    )
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float64)
    yn = (vv - K[1, 2]) / K[1, 1]
    xn = (uu - K[0, 2]) / K[0, 0]
    d_cam = np.stack([xn, -yn, -np.ones_like(xn)], -1)
    d = d_cam @ T_curtain_camera[:3, :3].T  # ray directions, curtain frame
    o = T_curtain_camera[:3, 3]
    best_t = np.full((h, w), np.inf)
    panel = np.full((h, w), -1, np.int64)
    s_along = np.zeros((h, w))
    z_hit = np.zeros((h, w))
    normals = np.zeros((curtain.n_panels, 3))
    for j in range(curtain.n_panels):
        p0, p1 = curtain.vertices[j], curtain.vertices[j + 1]
        e = p1 - p0
        n = np.array([-e[1], e[0], 0.0]) / np.linalg.norm(e)
        if n @ (o - np.array([p0[0], p0[1], 0])) < 0:
            n = -n
        normals[j] = n
        q = np.array([p0[0], p0[1], curtain.z_top])
        den = d @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((q - o) @ n) / den
        X = o + t[..., None] * d
        s = ((X[..., :2] - p0) @ e) / (e @ e)
        ok = (t > 0) & (s >= 0) & (s <= 1) & (X[..., 2] <= curtain.z_top)
        ok &= X[..., 2] >= curtain.z_top - curtain.height
        ok &= t < best_t
        best_t = np.where(ok, t, best_t)
        panel = np.where(ok, j, panel)
        s_along = np.where(ok, s, s_along)
        z_hit = np.where(ok, X[..., 2], z_hit)
    mask = panel >= 0
    depth = np.where(mask, best_t, 0.0)  # d_cam has z = -1, so t is the depth
    light = as_array(light_direction, "light_direction", (3,))
    light = light / np.linalg.norm(light)
    lam = np.clip(normals @ light, 0, None)
    shade = np.where(mask, 0.55 + 0.45 * lam[np.clip(panel, 0, None)], 0.0)
    # distance along the sheet to the nearest interior fold [m]
    wdt = curtain.panel_width
    dist_fold = np.full((h, w), np.inf)
    dist_fold = np.where(mask & (panel > 0), s_along * wdt, dist_fold)
    right = mask & (panel < curtain.n_panels - 1)
    dist_fold = np.where(right, np.minimum(dist_fold, (1 - s_along) * wdt), dist_fold)
    crease = 1.0 - crease_shadow * np.exp(-0.5 * (dist_fold / crease_width) ** 2)
    albedo = np.ones((h, w))
    # markers at panel centres (sheet coordinates: across s*wdt, down from the top)
    for j, mid in curtain.marker_ids.items():
        patch = marker_patch(mid, 60, dictionary=dictionary).astype(np.float64) / 255.0
        a = (s_along - 0.5) * wdt / curtain.marker_side + 0.5
        b = (curtain.z_top - curtain.height / 2 - z_hit) / curtain.marker_side + 0.5
        on = mask & (panel == j)
        quiet = on & (np.abs(a - 0.5) < 0.85) & (np.abs(b - 0.5) < 0.85)
        albedo[quiet] = 1.12
        inside = on & (a >= 0) & (a < 1) & (b >= 0) & (b < 1)
        ia = np.clip((a[inside] * 60).astype(int), 0, 59)
        ib = np.clip((b[inside] * 60).astype(int), 0, 59)
        albedo[inside] = 0.08 + 1.04 * patch[ib, ia]
    noise = cv2.GaussianBlur(rng.normal(0, 1, (h, w)).astype(np.float32), (0, 0), 0.8) * 4.0
    grey = shade * crease * albedo
    rgb = grey[..., None] * _CLOTH_RGB + noise[..., None]
    rgb = np.where(mask[..., None], rgb, _BACKGROUND)
    rgb = np.clip(np.rint(rgb), 0, 255).astype(np.uint8)
    T_world_gripper = None if gripper_pose is None else as_transform(gripper_pose, "gripper_pose")
    return SyntheticView(
        rgb=rgb,
        depth=depth,
        mask=mask,
        intrinsics=K,
        camera_pose=T_curtain_camera,
        gripper_pose=T_world_gripper,
        arm=None if T_world_gripper is None else "left",
        camera="synthetic",
        shadows=True,
        truth={"panel": panel, "fold_lines": curtain.fold_lines},
    )
