"""Simulated cameras: RGB (shadows switchable), metric depth with noise, cloth mask, intrinsics.

Paper Sec. IV-B: while the held shirt turns, the head's stereo pair records point clouds and the
mono cameras of the head and of the forearms detect the fiducial markers; images for fold
detection come from distinct positions. Here every camera is a MuJoCo camera rendered through
:class:`mujoco.Renderer` (EGL): RGB, depth from the depth buffer (metric, along the optical axis)
and the cloth mask from segmentation (the shirt's render object: its smooth skin, or the flex).
Fold detection needs cast shadows, so RGB can be rendered with them; without them rendering is
several times faster on a software renderer (``docs/simulator.md``).

Conventions (:mod:`clothfold.interface`): the camera looks along its ``-z``, ``y`` up, ``x``
right; ``camera_pose`` is camera-to-world (4, 4). The pinhole ``K`` maps a camera-frame point
``(x, y, z)`` (``z < 0`` in front) to the pixel ``u = cx + fx * x / -z``, ``v = cy - fy * y / -z``
(row ``v`` grows downwards), with ``fx = fy = (H / 2) / tan(fovy / 2)`` and
``(cx, cy) = ((W - 1) / 2, (H - 1) / 2)``.

Deviation: a stereo pair is replaced by the depth buffer plus an optional noise model
(:class:`DepthNoise`; depth-dependent Gaussian noise and dropout, Kinect-like).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import as_array, as_rng, as_transform, check_nonnegative, check_positive
from clothfold.errors import InvalidInputError

__all__ = [
    "CameraRig",
    "DepthNoise",
    "Frame",
    "camera_pose",
    "intrinsics_from_fovy",
    "project_points",
]


def intrinsics_from_fovy(width: int, height: int, fovy: float) -> NDArray[np.float64]:
    """Pinhole matrix of a MuJoCo camera.

    Parameters
    ----------
    width, height : int
        Image size [px].
    fovy : float
        Vertical field of view [deg].

    Returns
    -------
    (3, 3) ndarray
        ``[[f, 0, (W-1)/2], [0, f, (H-1)/2], [0, 0, 1]]`` with ``f = H / 2 / tan(fovy / 2)``.
    """
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or int(v) != v or v < 1:
            raise InvalidInputError(f"{name}: expected an integer >= 1, got {v!r}")
    fy = check_positive(fovy, "fovy")
    if fy >= 180:
        raise InvalidInputError(f"fovy: expected degrees in (0, 180), got {fovy!r}")
    f = 0.5 * height / np.tan(np.deg2rad(fy) / 2)
    return np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])


def camera_pose(data: mujoco.MjData, camera: int) -> NDArray[np.float64]:
    """(4, 4) camera-to-world transform of camera id ``camera`` (after kinematics)."""
    if isinstance(camera, bool) or not 0 <= int(camera) < len(data.cam_xpos):
        raise InvalidInputError(
            f"camera: expected an id in [0, {len(data.cam_xpos)}), got {camera!r}"
        )
    T = np.eye(4)
    T[:3, :3] = np.array(data.cam_xmat[camera]).reshape(3, 3)
    T[:3, 3] = data.cam_xpos[camera]
    return T


def project_points(
    points: ArrayLike, intrinsics: ArrayLike, camera_pose: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Project world points into an image (convention of this module's docstring).

    Parameters
    ----------
    points : (N, 3) array_like of float
        World points [m].
    intrinsics : (3, 3) array_like of float
        Pinhole matrix.
    camera_pose : (4, 4) array_like of float
        Camera-to-world transform.

    Returns
    -------
    pixels : (N, 2) ndarray
        ``(u, v)`` pixel coordinates (column, row); ``nan`` behind the camera.
    depth : (N,) ndarray
        Depth along the optical axis (``-z`` in the camera frame) [m].
    """
    P = as_array(points, "points", (None, 3))
    K = as_array(intrinsics, "intrinsics", (3, 3))
    T = as_transform(camera_pose, "camera_pose")
    pc = (P - T[:3, 3]) @ T[:3, :3]
    z = -pc[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 2] + K[0, 0] * pc[:, 0] / z
        v = K[1, 2] - K[1, 1] * pc[:, 1] / z
    uv = np.stack([u, v], axis=1)
    uv[z <= 0] = np.nan
    return uv, z


@dataclass(frozen=True)
class DepthNoise:
    """Depth noise: ``sigma(z) = sigma0 + sigma2 * z**2`` Gaussian, plus random dropout.

    Parameters
    ----------
    sigma0 : float
        Constant noise [m].
    sigma2 : float
        Quadratic coefficient [1/m] (Kinect-like: ~0.0025).
    dropout : float
        Fraction of valid pixels set to ``nan``, in [0, 1).
    """

    sigma0: float = 0.0005
    sigma2: float = 0.0025
    dropout: float = 0.0

    def __post_init__(self) -> None:
        check_nonnegative(self.sigma0, "sigma0")
        check_nonnegative(self.sigma2, "sigma2")
        if not 0.0 <= float(self.dropout) < 1.0:
            raise InvalidInputError(f"dropout: expected a value in [0, 1), got {self.dropout!r}")

    def apply(
        self, depth: ArrayLike, rng: np.random.Generator | int | None = None
    ) -> NDArray[np.float64]:
        """Noisy copy of ``depth`` (H, W) [m]; ``nan`` stays ``nan``."""
        d = as_array(depth, "depth", (None, None), finite=False)
        gen = as_rng(rng)
        sigma = self.sigma0 + self.sigma2 * np.nan_to_num(d) ** 2
        out = d + gen.standard_normal(d.shape) * sigma
        if self.dropout > 0:
            out[gen.random(d.shape) < self.dropout] = np.nan
        return out


@dataclass(frozen=True, eq=False)
class Frame:
    """The images of one camera at one instant."""

    rgb: NDArray[np.uint8] | None
    """(H, W, 3) RGB, or None when not asked for."""
    depth: NDArray[np.float64]
    """(H, W) metric depth along the optical axis [m]; ``nan`` where nothing was hit."""
    mask: NDArray[np.bool_]
    """(H, W) cloth pixels."""
    intrinsics: NDArray[np.float64]
    """(3, 3) pinhole matrix."""
    camera_pose: NDArray[np.float64]
    """(4, 4) camera-to-world."""
    rgb_shadows: NDArray[np.uint8] | None = None
    """(H, W, 3) RGB rendered with cast shadows (fold detection), or None."""


class CameraRig:
    """Renders every camera of a scene with one offscreen renderer (created lazily).

    Parameters
    ----------
    model : mujoco.MjModel
        The compiled scene.
    width, height : int
        Image size [px] (at most the model's offscreen buffer).
    cloth : int or (int, int)
        What the mask shows: ``(object type, id)`` of the cloth's render object
        (``Scene.ids.cloth_render``: the skin or the flex), or a flex id.
    """

    def __init__(
        self, model: mujoco.MjModel, width: int, height: int, cloth: int | tuple[int, int]
    ) -> None:
        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise InvalidInputError(
                f"width, height: expected at most the offscreen buffer "
                f"({model.vis.global_.offwidth}, {model.vis.global_.offheight}), "
                f"got ({width}, {height})"
            )
        self._m = model
        self._w, self._h = int(width), int(height)
        if isinstance(cloth, tuple):
            self._cloth = (int(cloth[0]), int(cloth[1]))
        else:  # a flex id
            self._cloth = (int(mujoco.mjtObj.mjOBJ_FLEX), int(cloth))
        self._renderer: mujoco.Renderer | None = None
        self._far = float(model.vis.map.zfar * model.stat.extent)

    def _get(self) -> mujoco.Renderer:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self._m, height=self._h, width=self._w)
        return self._renderer

    def close(self) -> None:
        """Free the GL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def intrinsics(self, camera: int) -> NDArray[np.float64]:
        """(3, 3) pinhole matrix of camera id ``camera``."""
        return intrinsics_from_fovy(self._w, self._h, float(self._m.cam_fovy[camera]))

    def render(
        self,
        data: mujoco.MjData,
        camera: int,
        *,
        rgb: bool = True,
        shadows: bool = False,
        shadowed_rgb: bool = False,
        depth_noise: DepthNoise | None = None,
        rng: np.random.Generator | int | None = None,
    ) -> Frame:
        """Render one camera.

        Parameters
        ----------
        data : mujoco.MjData
            State to render (after kinematics).
        camera : int
            Camera id.
        rgb : bool
            Render the RGB image (with shadows if ``shadows``).
        shadows : bool
            Cast shadows in the ``rgb`` image.
        shadowed_rgb : bool
            Also render an RGB image with shadows into ``Frame.rgb_shadows``.
        depth_noise : DepthNoise, optional
            Noise added to the depth image (randomness from ``rng`` only).
        rng : numpy.random.Generator or int or None
            Random source of the depth noise.

        Returns
        -------
        Frame
            The images, intrinsics and camera pose.
        """
        if isinstance(camera, bool) or not 0 <= int(camera) < self._m.ncam:
            raise InvalidInputError(
                f"camera: expected an id in [0, {self._m.ncam}), got {camera!r}"
            )
        r = self._get()
        r.update_scene(data, camera=int(camera))
        shadow = mujoco.mjtRndFlag.mjRND_SHADOW
        img = img_sh = None
        if rgb:
            r.scene.flags[shadow] = bool(shadows)
            img = r.render().copy()
        if shadowed_rgb:
            r.scene.flags[shadow] = True
            img_sh = img if (rgb and shadows) else r.render().copy()
        r.scene.flags[shadow] = False
        r.enable_depth_rendering()
        try:
            dep = r.render().astype(np.float64)
        finally:
            r.disable_depth_rendering()
        r.enable_segmentation_rendering()
        try:
            seg = r.render()
        finally:
            r.disable_segmentation_rendering()
        mask = (seg[..., 1] == self._cloth[0]) & (seg[..., 0] == self._cloth[1])
        dep[(seg[..., 0] < 0) | (dep >= 0.99 * self._far)] = np.nan
        if depth_noise is not None:
            dep = depth_noise.apply(dep, rng)
        return Frame(
            rgb=img,
            depth=dep,
            mask=mask,
            intrinsics=self.intrinsics(int(camera)),
            camera_pose=camera_pose(data, int(camera)),
            rgb_shadows=img_sh,
        )
