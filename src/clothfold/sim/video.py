"""Episode videos: an MP4 of the simulated robot from a viewing camera, with the current step.

>>> from clothfold.sim import SimRobot                                   # doctest: +SKIP
>>> from clothfold.sim.video import EpisodeVideo
>>> robot = SimRobot(seed=0)                                             # doctest: +SKIP
>>> with EpisodeVideo(robot, "episode.mp4") as video:                    # doctest: +SKIP
...     procedure = clothfold.build_procedure(video.narrated, mesh)      # doctest: +SKIP
...     procedure.run(rng=0)                                             # doctest: +SKIP

Frames are rendered every ``1 / fps`` seconds of *robot* time through
:meth:`~clothfold.sim.SimRobot.add_step_callback`, so the video plays at robot speed. Writing MP4
needs the ``viz`` extra (imageio with its ffmpeg plugin).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import cv2
import mujoco
import numpy as np

from clothfold._validation import check_positive
from clothfold.errors import InvalidInputError

__all__ = ["EpisodeVideo"]

_PROTOCOL = (
    "pick_up_highest_point",
    "scan",
    "rotate_held",
    "grasp",
    "release",
    "present_for_verification",
    "fold",
)


class _Narrated:
    """The robot, with every protocol call written on the video as the current step."""

    def __init__(self, robot: Any, video: EpisodeVideo) -> None:
        self._robot = robot
        self._video = video

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._robot, name)
        if name not in _PROTOCOL:
            return attr

        def call(*args: Any, **kwargs: Any) -> Any:
            arm = next((a for a in args if a in ("left", "right")), "")
            self._video.label = f"{name.replace('_', ' ')} {arm}".strip()
            return attr(*args, **kwargs)

        return call

    @property
    def fault(self) -> str:
        return self._robot.fault

    @property
    def time(self) -> float:
        return self._robot.time


class EpisodeVideo:
    """Record a :class:`~clothfold.sim.SimRobot` to MP4 while it works.

    Parameters
    ----------
    robot : SimRobot
    path : str or path-like
        Output ``.mp4``.
    fps : float
        Frames per second of robot time.
    size : (2,) int
        Width and height [px].
    lookat, distance, azimuth, elevation
        The viewing camera (MuJoCo free camera; degrees).
    """

    def __init__(
        self,
        robot: Any,
        path: str | os.PathLike[str],
        *,
        fps: float = 10.0,
        size: tuple[int, int] = (640, 480),
        lookat: tuple[float, float, float] = (0.55, 0.0, 1.0),
        distance: float = 2.6,
        azimuth: float = 200.0,
        elevation: float = -20.0,
    ) -> None:
        check_positive(fps, "fps")
        w, h = (int(s) for s in size)
        if w < 16 or h < 16:
            raise InvalidInputError(f"size: expected (width, height) >= 16 px, got {size}")
        try:
            import imageio.v2 as imageio
        except ImportError as exc:  # pragma: no cover - depends on the install
            raise InvalidInputError(
                "path: writing MP4 needs the viz extra: pip install 'clothfold[viz]'"
            ) from exc
        self.robot = robot
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fps = float(fps)
        self.label = "start"
        self.n_frames = 0
        self._renderer = mujoco.Renderer(robot.model, height=h, width=w)
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera.lookat[:] = lookat
        self._camera.distance = float(distance)
        self._camera.azimuth = float(azimuth)
        self._camera.elevation = float(elevation)
        self._writer: Any = imageio.get_writer(
            str(self.path), fps=self.fps, codec="libx264", quality=7, macro_block_size=8
        )
        self.narrated = _Narrated(robot, self)
        """The robot to hand to the procedure: its calls name the step on the video."""
        robot.add_step_callback(self._frame, 1.0 / self.fps)
        self._frame(robot)

    def _frame(self, robot: Any) -> None:
        self._renderer.update_scene(robot.data, camera=self._camera)
        rgb = np.ascontiguousarray(self._renderer.render())
        text = f"t = {robot.time:6.1f} s   {self.label}"
        cv2.putText(rgb, text, (12, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (0, 0, 0), 4, cv2.LINE_AA)
        cv2.putText(
            rgb, text, (12, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 1, cv2.LINE_AA
        )
        self._writer.append_data(rgb)
        self.n_frames += 1

    def close(self) -> Path:
        """Stop recording and finish the file."""
        if self._writer is not None:
            self.robot.remove_step_callback(self._frame)
            self._writer.close()
            self._writer = None
            self._renderer.close()
        return self.path

    def __enter__(self) -> EpisodeVideo:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
