"""Save and load :class:`~clothfold.interface.View` objects as plain files (observation export).

One view is one directory, in the spirit of the ICRA 2024 Cloth Competition data set (images,
camera intrinsics and pose as JSON, a point cloud)::

    view_0007_scan/
        rgb.png        (H, W) 8-bit RGB
        depth.png      (H, W) 16-bit depth [mm], 0 = missing (what RGB-D drivers write)
        depth.npy      (H, W) depth [m], float32 / float64 as in the view (lossless; NaN missing)
        mask.png       (H, W) 8-bit, 255 = cloth, 0 = not
        camera.json    camera name, image size, intrinsics (3, 3), camera_pose (4, 4), convention
        grippers.json  TCP pose (4, 4) of each gripper, the arm, shadows, meta (step, seed, ...)
        cloud.ply      the cloth points (depth + mask) in the world frame with their RGB colour

:func:`save_view` writes such a directory, :func:`load_view` reads it back into a ``View`` equal
to the one saved (``rgb``, ``mask``, ``depth`` from the ``.npy`` exactly; intrinsics and poses to
the bit), so the algorithms run on saved (or real) data as on the robot's own views.
:class:`ViewRecorder` saves every view a robot captures during an episode
(``clothfold fold --save-views DIR``) into ``view_<k>_<step kind>/`` directories plus an
``index.json``; :func:`load_views` reads them in order. A view carries no ground truth, and
neither do these files.

Writing is atomic per view: the files go to a hidden temporary directory that is renamed into
place when complete, so an interrupted run never leaves a view that :func:`load_view` accepts
half-written. The layout is documented in ``docs/real-robot.md`` ("Saved observations").

This module needs numpy, OpenCV (PNG) and trimesh (PLY) only; it never imports the simulator.
"""

from __future__ import annotations

import io
import json
import os
import shutil
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, cast

import cv2
import numpy as np
from numpy.typing import NDArray

from clothfold._atomic import write_text_atomic
from clothfold._validation import MAX_COORDINATE, as_array, as_image, as_mask, as_transform
from clothfold.errors import InvalidInputError
from clothfold.interface import ARMS, Arm, View
from clothfold.perception.cloud import _as_intrinsics, depth_to_points, valid_depth

__all__ = [
    "CAMERA_CONVENTION",
    "VIEW_FILES",
    "ViewRecorder",
    "load_view",
    "load_views",
    "save_view",
]

FORMAT = "clothfold.view/1"
"""The ``format`` entry of ``camera.json`` and ``grippers.json``."""
INDEX_FORMAT = "clothfold.views/1"
"""The ``format`` entry of ``index.json``."""
VIEW_FILES = (
    "rgb.png",
    "depth.png",
    "depth.npy",
    "mask.png",
    "camera.json",
    "grippers.json",
    "cloud.ply",
)
"""The files :func:`save_view` writes into a view directory."""
CAMERA_CONVENTION = "opengl"
"""How ``camera.json``'s ``camera_pose`` is meant (that of :class:`~clothfold.interface.View`)."""
_CONVENTION_TEXT = (
    "OpenGL / MuJoCo: the camera looks along its -z axis, +y up in the image, +x to the right; "
    "camera_pose is T_world_camera (camera to world coordinates) [m]; pixel (u, v) = (column, "
    "row), v down; depth is the distance along the optical axis. An OpenCV camera (+z forward, "
    "y down) is T_world_camera @ diag(1, -1, -1, 1)."
)
_TCP_TEXT = (
    "TCP pose T_world_gripper [m]: origin midway between the fingertips; columns x approach, "
    "y closing, z = x cross y (finger height)."
)
_DEPTH_TEXT = (
    "depth along the optical axis; depth.npy in metres (the view's float dtype, NaN / inf / <= 0 "
    "missing), depth.png uint16 millimetres (0 missing, also beyond 65.535 m)."
)
INDEX_FILE = "index.json"
"""The file of a directory of views that lists them in order (:class:`ViewRecorder`)."""
_MAX_MM = np.iinfo(np.uint16).max


# ----------------------------------------------------------------------------------------------
# writing
# ----------------------------------------------------------------------------------------------


def _write_bytes(path: Path, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def _png(image: NDArray[Any], name: str) -> bytes:
    ok, buf = cv2.imencode(".png", image)
    if not ok:  # pragma: no cover - OpenCV encodes every uint8 / uint16 array
        raise InvalidInputError(f"{name}: OpenCV could not encode it as PNG")
    return bytes(buf.tobytes())


def _as_view_depth(depth: Any, shape: tuple[int, int]) -> NDArray[np.floating]:
    """The view's depth in metres as it will be stored in ``depth.npy`` (float32 or float64)."""
    try:
        d = np.asarray(depth)
    except Exception as exc:  # ragged lists and such
        raise InvalidInputError(f"view.depth: cannot be converted to an array ({exc})") from None
    if d.dtype.kind not in "fiu":
        raise InvalidInputError(f"view.depth: expected a real-valued (H, W) array, got {d.dtype}")
    if d.shape != shape:
        raise InvalidInputError(
            f"view.depth: expected shape {shape} (the rgb image's), got {tuple(d.shape)}"
        )
    if d.dtype == np.uint16:  # millimetres, 0 = missing (interface.View)
        m = d.astype(np.float32) / np.float32(1000.0)
        m[d == 0] = np.nan
        return m
    if d.dtype in (np.float32, np.float64):
        return d
    return d.astype(np.float32 if d.dtype == np.float16 else np.float64)


def _depth_png(depth: NDArray[np.floating]) -> NDArray[np.uint16]:
    """uint16 millimetres, rounded; 0 where missing or beyond the 16-bit range."""
    with np.errstate(invalid="ignore", over="ignore"):
        mm = np.rint(depth.astype(np.float64) * 1000.0)
        ok = np.isfinite(mm) & (mm > 0) & (mm <= _MAX_MM)
    out = np.zeros(depth.shape, dtype=np.uint16)
    out[ok] = mm[ok].astype(np.uint16)
    return out


def _ply(points: NDArray[np.float64], colours: NDArray[np.uint8]) -> bytes:
    """Binary little-endian PLY of coloured points (trimesh; a header alone when empty)."""
    if len(points) == 0:  # trimesh cannot export an empty cloud
        header = (
            "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\n"
            "property float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
            "property uchar blue\nproperty uchar alpha\nend_header\n"
        )
        return header.encode("ascii")
    import trimesh

    rgba = np.concatenate([colours, np.full((len(colours), 1), 255, np.uint8)], axis=1)
    return bytes(trimesh.PointCloud(points, colors=rgba).export(file_type="ply"))


def _json(data: Any) -> bytes:
    return (json.dumps(data, indent=1, allow_nan=False) + "\n").encode("utf-8")


def _check_meta(meta: Mapping[str, Any] | None) -> dict[str, Any]:
    if meta is None:
        return {}
    if not isinstance(meta, Mapping):
        raise InvalidInputError(f"meta: expected a mapping or None, got {type(meta).__name__}")
    try:
        return dict(json.loads(json.dumps(dict(meta), allow_nan=False)))
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"meta: expected JSON-serialisable values ({exc})") from None


def _is_view_dir(path: Path) -> bool:
    return (path / "camera.json").is_file()


def save_view(
    view: View, directory: str | os.PathLike[str], *, meta: Mapping[str, Any] | None = None
) -> Path:
    """Write one view into ``directory`` (created; its parent too), atomically.

    Parameters
    ----------
    view : View
        The view to save. Its arrays are checked as :class:`~clothfold.interface.View` documents
        them: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) [m] (uint16: [mm]), ``mask`` (H, W) bool,
        ``intrinsics`` (3, 3), ``camera_pose`` and every gripper pose (4, 4) rigid transforms.
    directory : str or path-like
        The view's directory (e.g. ``views/view_0000_scan``). An existing saved view there is
        replaced; any other existing directory is refused.
    meta : mapping of str to JSON value, optional
        Written as ``meta`` into ``grippers.json`` (e.g. the step, its kind, the seed).

    Returns
    -------
    pathlib.Path
        ``directory``.

    Raises
    ------
    InvalidInputError
        If ``view`` is not a View or one of its arrays is malformed (the message names it, e.g.
        ``view.depth``), ``meta`` is not JSON-serialisable, or ``directory`` is an existing
        directory that is not a saved view (or a file).
    """
    if not isinstance(view, View):
        raise InvalidInputError(f"view: expected a clothfold.View, got {type(view).__name__}")
    rgb = as_image(view.rgb, "view.rgb", channels=(3,))
    shape = (int(rgb.shape[0]), int(rgb.shape[1]))
    depth = _as_view_depth(view.depth, shape)
    mask = as_mask(view.mask, "view.mask", shape)
    K = _as_intrinsics(as_array(view.intrinsics, "view.intrinsics", (3, 3)), "view.intrinsics")
    T_world_camera = as_transform(
        view.camera_pose, "view.camera_pose", max_translation=MAX_COORDINATE
    )
    if not isinstance(view.gripper_poses, Mapping):
        raise InvalidInputError(
            f"view.gripper_poses: expected a mapping of arm to (4, 4) pose, "
            f"got {type(view.gripper_poses).__name__}"
        )
    grippers: dict[str, list[list[float]]] = {}
    for arm, pose in view.gripper_poses.items():
        if arm not in ARMS:
            raise InvalidInputError(f"view.gripper_poses: expected arms {list(ARMS)}, got {arm!r}")
        grippers[arm] = as_transform(pose, f"view.gripper_poses[{arm!r}]").tolist()
    extra = _check_meta(meta)
    target = Path(directory)
    if target.exists() and not (target.is_dir() and _is_view_dir(target)):
        what = "a file" if not target.is_dir() else "a directory that is not a saved view"
        raise InvalidInputError(
            f"directory: {target} exists and is {what} (no camera.json); expected a new path or "
            "a saved view to replace"
        )
    valid = valid_depth(depth, mask=mask)
    v, u = np.nonzero(valid)
    points = depth_to_points(depth, K, mask=mask, camera_pose=T_world_camera)
    files = {
        "rgb.png": _png(cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR), "view.rgb"),
        "depth.png": _png(_depth_png(depth), "view.depth"),
        "mask.png": _png(np.where(mask, 255, 0).astype(np.uint8), "view.mask"),
        "camera.json": _json(
            {
                "format": FORMAT,
                "camera": str(view.camera),
                "image_size": {"width": shape[1], "height": shape[0]},
                "intrinsics": K.tolist(),
                "fx": float(K[0, 0]),
                "fy": float(K[1, 1]),
                "cx": float(K[0, 2]),
                "cy": float(K[1, 2]),
                "camera_pose": T_world_camera.tolist(),
                "convention": CAMERA_CONVENTION,
                "convention_text": _CONVENTION_TEXT,
                "depth": _DEPTH_TEXT,
            }
        ),
        "grippers.json": _json(
            {
                "format": FORMAT,
                "arm": view.arm,
                "shadows": bool(view.shadows),
                "gripper_poses": grippers,
                "tcp": _TCP_TEXT,
                "meta": extra,
            }
        ),
        "cloud.ply": _ply(points, rgb[v, u]),
    }
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(depth), allow_pickle=False)
    files["depth.npy"] = buf.getvalue()
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    old = target.with_name(f".{target.name}.{os.getpid()}.old")
    for stale in (tmp, old):
        if stale.exists():
            shutil.rmtree(stale)
    try:
        tmp.mkdir()
        for name in VIEW_FILES:
            _write_bytes(tmp / name, files[name])
        if target.exists():  # a saved view: swap it out (rename cannot replace a full directory)
            os.replace(target, old)
        os.replace(tmp, target)
    finally:
        for stale in (tmp, old):
            if stale.exists():
                shutil.rmtree(stale)
    return target


# ----------------------------------------------------------------------------------------------
# reading
# ----------------------------------------------------------------------------------------------


def _file(directory: Path, name: str) -> Path:
    path = directory / name
    if not path.is_file():
        raise InvalidInputError(f"directory: {path} is missing (a saved view has {name})")
    return path


def _read_json(directory: Path, name: str) -> dict[str, Any]:
    path = _file(directory, name)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"directory: {path}: expected JSON ({exc})") from None
    if not isinstance(data, dict):
        raise InvalidInputError(f"directory: {path}: expected a JSON object, got {data!r:.60}")
    return data


def _read_png(directory: Path, name: str, flags: int) -> NDArray[Any]:
    path = _file(directory, name)
    image = cv2.imread(str(path), flags)
    if image is None:
        raise InvalidInputError(f"directory: {path}: expected a PNG image OpenCV can read")
    return cast("NDArray[Any]", image)


def _check_shape(path: Path, array: NDArray[Any], shape: tuple[int, ...]) -> None:
    if tuple(array.shape) != shape:
        raise InvalidInputError(
            f"directory: {path}: expected shape {shape} (camera.json's image size), "
            f"got {tuple(array.shape)}"
        )


def _entry(data: Mapping[str, Any], key: str, path: Path) -> Any:
    if key not in data:
        raise InvalidInputError(f"directory: {path}: expected the entry {key!r}")
    return data[key]


def _matrix(data: Mapping[str, Any], key: str, path: Path, shape: tuple[int, int]) -> Any:
    value = _entry(data, key, path)
    try:
        m = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        m = np.empty(0)
    if m.shape != shape:
        raise InvalidInputError(
            f"directory: {path}: {key}: expected a {shape[0]}x{shape[1]} array of numbers, "
            f"got {value!r:.80}"
        )
    return m


def _read_depth(directory: Path, shape: tuple[int, int]) -> NDArray[np.floating]:
    npy = directory / "depth.npy"
    if npy.is_file():
        try:
            d = np.load(npy, allow_pickle=False)
        except (ValueError, OSError, EOFError) as exc:
            raise InvalidInputError(
                f"directory: {npy}: expected a NumPy .npy array ({exc})"
            ) from None
        if not isinstance(d, np.ndarray) or d.dtype not in (np.float32, np.float64):
            raise InvalidInputError(
                f"directory: {npy}: expected float32 or float64 depth [m], "
                f"got {getattr(d, 'dtype', type(d).__name__)}"
            )
        _check_shape(npy, d, shape)
        return d
    png = _read_png(directory, "depth.png", cv2.IMREAD_UNCHANGED)
    if png.dtype != np.uint16 or png.ndim != 2:
        raise InvalidInputError(
            f"directory: {directory / 'depth.png'}: expected a 16-bit single-channel PNG [mm], "
            f"got {png.dtype} of shape {tuple(png.shape)}"
        )
    _check_shape(directory / "depth.png", png, shape)
    metres = png.astype(np.float32) / np.float32(1000.0)
    metres[png == 0] = np.nan
    return metres


def load_view(directory: str | os.PathLike[str]) -> View:
    """Read a view written by :func:`save_view` (or laid out the same way from a real camera).

    ``depth`` comes from ``depth.npy`` when present (exactly as saved), else from ``depth.png``
    (uint16 millimetres → float32 metres, 0 → NaN). ``mask`` is ``mask.png > 0``. ``cloud.ply``
    is not read (it is derived from the others).

    Parameters
    ----------
    directory : str or path-like
        A view directory: ``rgb.png``, ``mask.png``, ``depth.npy`` or ``depth.png``,
        ``camera.json`` and ``grippers.json``.

    Returns
    -------
    View

    Raises
    ------
    InvalidInputError
        If ``directory`` is not a saved view, a file is missing or unreadable, or an image's shape
        differs from ``camera.json``'s image size (the message names the file).
    """
    path = Path(directory)
    if not path.is_dir():
        raise InvalidInputError(f"directory: expected a saved view directory, got {path}")
    if not _is_view_dir(path):
        raise InvalidInputError(
            f"directory: {path} is not a saved view (no camera.json; expected {list(VIEW_FILES)})"
        )
    camera = _read_json(path, "camera.json")
    cam_path = path / "camera.json"
    convention = camera.get("convention", CAMERA_CONVENTION)
    if convention != CAMERA_CONVENTION:
        raise InvalidInputError(
            f"directory: {cam_path}: convention: expected {CAMERA_CONVENTION!r} (camera looking "
            f"along -z, y up), got {convention!r}"
        )
    size = _entry(camera, "image_size", cam_path)
    try:
        shape = (int(size["height"]), int(size["width"]))
    except (TypeError, KeyError, ValueError):
        raise InvalidInputError(
            f"directory: {cam_path}: image_size: expected {{'width': W, 'height': H}}, "
            f"got {size!r:.80}"
        ) from None
    K = _matrix(camera, "intrinsics", cam_path, (3, 3))
    T_world_camera = _matrix(camera, "camera_pose", cam_path, (4, 4))
    try:
        K = _as_intrinsics(K, "intrinsics")
        T_world_camera = as_transform(T_world_camera, "camera_pose")
    except InvalidInputError as exc:
        raise InvalidInputError(f"directory: {cam_path}: {exc}") from None
    grip = _read_json(path, "grippers.json")
    grip_path = path / "grippers.json"
    arm = grip.get("arm")
    if arm is not None and arm not in ARMS:
        raise InvalidInputError(
            f"directory: {grip_path}: arm: expected one of {list(ARMS)} or null, got {arm!r}"
        )
    poses_in = grip.get("gripper_poses", {})
    if not isinstance(poses_in, dict) or any(a not in ARMS for a in poses_in):
        raise InvalidInputError(
            f"directory: {grip_path}: gripper_poses: expected an object of arm to 4x4 pose, "
            f"got {poses_in!r:.80}"
        )
    poses: dict[Arm, NDArray[np.float64]] = {}
    for a in ARMS:
        if a in poses_in:
            pose = _matrix(poses_in, a, grip_path, (4, 4))
            try:
                poses[a] = as_transform(pose, f"gripper_poses[{a!r}]")
            except InvalidInputError as exc:
                raise InvalidInputError(f"directory: {grip_path}: {exc}") from None
    shadows = grip.get("shadows", False)
    if not isinstance(shadows, bool):
        raise InvalidInputError(f"directory: {grip_path}: shadows: expected true or false")
    bgr = _read_png(path, "rgb.png", cv2.IMREAD_COLOR)
    _check_shape(path / "rgb.png", bgr, (*shape, 3))
    mask_png = _read_png(path, "mask.png", cv2.IMREAD_GRAYSCALE)
    _check_shape(path / "mask.png", mask_png, shape)
    depth = _read_depth(path, shape)
    return View(
        rgb=np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)),
        depth=depth,
        mask=mask_png > 0,
        intrinsics=K,
        camera_pose=T_world_camera,
        arm=cast("Arm | None", arm),
        gripper_poses=poses,
        camera=str(camera.get("camera", "head")),
        shadows=shadows,
    )


def _index_entries(directory: Path) -> list[str]:
    data = _read_json(directory, INDEX_FILE)
    views = data.get("views")
    entries = views if isinstance(views, list) else []
    ok = isinstance(views, list) and all(isinstance(e, dict) for e in entries)
    names = [e.get("directory") for e in entries] if ok else []
    plain = all(isinstance(n, str) and n not in ("", "..") and Path(n).name == n for n in names)
    if not ok or not plain:
        raise InvalidInputError(
            f"directory: {directory / INDEX_FILE}: views: expected a list of "
            '{"directory": NAME, ...} entries'
        )
    return cast("list[str]", names)


def load_views(directory: str | os.PathLike[str]) -> list[View]:
    """Read the views of one directory of views, in order.

    Parameters
    ----------
    directory : str or path-like
        A directory of view directories: those listed in its ``index.json`` (what
        :class:`ViewRecorder` and ``clothfold fold --save-views`` write, one per episode:
        ``DIR/seed_<s>``), in that order; without an index, every subdirectory holding a
        ``camera.json`` (hidden ones, e.g. unfinished writes, excepted), sorted by name. A view
        directory itself gives a list of one.

    Returns
    -------
    list of View

    Raises
    ------
    InvalidInputError
        If ``directory`` is not a directory, holds no views, or a listed view is missing or
        malformed (:func:`load_view`).
    """
    path = Path(directory)
    if not path.is_dir():
        raise InvalidInputError(f"directory: expected a directory of saved views, got {path}")
    if (path / INDEX_FILE).is_file():
        return [load_view(path / name) for name in _index_entries(path)]
    if _is_view_dir(path):
        return [load_view(path)]
    subdirs = sorted(
        p for p in path.iterdir() if p.is_dir() and not p.name.startswith(".") and _is_view_dir(p)
    )
    if not subdirs:
        raise InvalidInputError(
            f"directory: {path} holds no saved views (no {INDEX_FILE} and no subdirectory with "
            "a camera.json)"
        )
    return [load_view(p) for p in subdirs]


# ----------------------------------------------------------------------------------------------
# recording an episode
# ----------------------------------------------------------------------------------------------


class _RecordingRobot:
    """The robot, with the views of ``scan`` and ``present_for_verification`` handed on."""

    def __init__(self, robot: Any, recorder: ViewRecorder) -> None:
        self._robot = robot
        self._recorder = recorder

    def __getattr__(self, name: str) -> Any:
        return getattr(self._robot, name)

    @property
    def fault(self) -> str:
        return str(self._robot.fault)

    @property
    def time(self) -> float:
        return float(self._robot.time)

    def scan(self, arm: Arm, n_views: int) -> list[View]:
        views = list(self._robot.scan(arm, n_views))
        self._recorder._captured(views, "scan", self._robot)
        return views

    def present_for_verification(self) -> list[View]:
        views = list(self._robot.present_for_verification())
        self._recorder._captured(views, "verify", self._robot)
        return views


class ViewRecorder:
    """Saves every view a robot captures during an episode (scan stops, verification).

    Hand :attr:`robot` to the procedure instead of the robot and pass the recorder as its
    ``on_step``: the views of a step are saved when the step ends, as
    ``directory/view_<k:04d>_<kind>/`` (:func:`save_view`; ``k`` counts the episode's views,
    ``kind`` is the step's: ``scan``, ``look``, ``verify``), and ``directory/index.json`` lists
    them in order (rewritten atomically after each). Each view's ``grippers.json`` ``meta`` holds
    ``view`` (k), ``step`` (the step's index in the episode record), ``kind``, ``capture`` (the
    robot call: ``scan`` or ``verify``), ``robot_time`` [s] just after the capture, and ``meta``.

    Parameters
    ----------
    robot : Robot
        The robot whose views to save.
    directory : str or path-like
        Created if needed. Views and an index left there by an earlier run (an interrupted
        episode) are removed first; nothing else in it is touched.
    meta : mapping of str to JSON value, optional
        Written into every view's meta and the index (e.g. ``{"seed": 3}``).
    then : callable, optional
        Called with each step after its views are saved (another ``on_step`` hook).

    Examples
    --------
    >>> recorder = ViewRecorder(my_robot, "views/run_1", meta={"seed": 0})  # doctest: +SKIP
    >>> build_procedure(recorder.robot, mesh).run(rng=0, on_step=recorder)  # doctest: +SKIP
    >>> recorder.close()                                                    # doctest: +SKIP
    >>> views = load_views("views/run_1")                                   # doctest: +SKIP
    """

    def __init__(
        self,
        robot: Any,
        directory: str | os.PathLike[str],
        *,
        meta: Mapping[str, Any] | None = None,
        then: Callable[[Any], None] | None = None,
    ) -> None:
        if then is not None and not callable(then):
            raise InvalidInputError(f"then: expected a callable or None, got {type(then).__name__}")
        self.meta = _check_meta(meta)
        self.directory = Path(directory)
        if self.directory.exists() and not self.directory.is_dir():
            raise InvalidInputError(f"directory: expected a directory, got the file {directory}")
        self.directory.mkdir(parents=True, exist_ok=True)
        for p in self.directory.iterdir():  # an earlier (interrupted) run's views
            if p.is_dir() and p.name.startswith(("view_", ".view_")):
                shutil.rmtree(p)
            elif p.is_file() and (p.name == INDEX_FILE or p.name.startswith(f".{INDEX_FILE}.")):
                p.unlink()
        self.then = then
        self.robot: Any = _RecordingRobot(robot, self)
        """The robot to hand to the procedure."""
        self.saved: list[Path] = []
        """The view directories written so far, in order."""
        self._entries: list[dict[str, Any]] = []
        self._pending: list[tuple[View, str, float | None]] = []
        self._steps = 0

    def _captured(self, views: list[View], capture: str, robot: Any) -> None:
        t = getattr(robot, "time", None)
        t = float(t) if isinstance(t, int | float) and np.isfinite(t) else None
        self._pending += [(v, capture, t) for v in views if isinstance(v, View)]

    def __call__(self, step: Any) -> None:
        """The ``on_step`` hook: save the views the step captured, then call ``then``."""
        self._flush(str(step.kind), self._steps)
        self._steps += 1
        if self.then is not None:
            self.then(step)

    def close(self) -> list[Path]:
        """Save views captured by a step that never ended (an exception); return :attr:`saved`."""
        self._flush(None, self._steps)
        return self.saved

    def _flush(self, kind: str | None, step: int) -> None:
        if not self._pending:
            return
        pending, self._pending = self._pending, []
        for view, capture, robot_time in pending:
            k = len(self.saved)
            name = f"view_{k:04d}_{kind or capture}"
            meta = {
                **self.meta,
                "view": k,
                "step": step,
                "kind": kind,
                "capture": capture,
                "robot_time": robot_time,
            }
            self.saved.append(save_view(view, self.directory / name, meta=meta))
            self._entries.append(
                {
                    "directory": name,
                    "view": k,
                    "step": step,
                    "kind": kind,
                    "capture": capture,
                    "camera": str(view.camera),
                    "arm": view.arm,
                    "shadows": bool(view.shadows),
                }
            )
            index = {"format": INDEX_FORMAT, "meta": self.meta, "views": self._entries}
            write_text_atomic(self.directory / INDEX_FILE, json.dumps(index, indent=1) + "\n")
