"""Capturing views: render a camera of the scene into a :class:`~clothfold.interface.View`.

The images come from :class:`~clothfold.sim.cameras.CameraRig` (RGB, metric depth with optional
noise from the episode's generator, the cloth mask); the view records the camera pose and the
TCP pose of every gripper that holds cloth. The ground truth at each view goes only to the truth
observers (:mod:`clothfold.sim.truth`), never into the view.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, cast

import mujoco

from clothfold.errors import InvalidInputError
from clothfold.interface import ARMS, Arm, View

from .cameras import CameraRig, DepthNoise, Frame
from .physics import Physics
from .truth import GroundTruth

__all__ = ["Cameras"]

TruthObserver = Callable[[View, dict[str, Any]], Any]
"""Called with every captured view and the ground truth at it."""


class Cameras:
    """The scene's cameras (``"head"``, ``"left_forearm"``, ``"right_forearm"``).

    Parameters
    ----------
    physics : Physics
        The shared simulation state.
    rig : CameraRig
        The renderer.
    truth : GroundTruth
        Source of the truth handed to the observers.
    """

    def __init__(self, physics: Physics, rig: CameraRig, truth: GroundTruth) -> None:
        self.p = physics
        self.rig = rig
        self._truth = truth
        self._observers: list[TruthObserver] = []

    def add_truth_observer(self, observer: TruthObserver) -> None:
        """Call ``observer(view, truth)`` for every view captured from now on."""
        if not callable(observer):
            raise InvalidInputError(f"observer: expected a callable, got {type(observer).__name__}")
        self._observers.append(observer)

    def remove_truth_observer(self, observer: TruthObserver) -> None:
        """Stop calling ``observer`` (no error if it was not registered)."""
        self._observers = [o for o in self._observers if o is not observer]

    def head_frame(self) -> Frame:
        """Depth and mask of the head camera now (no RGB, no noise)."""
        p = self.p
        mujoco.mj_fwdPosition(p.model, p.data)
        return self.rig.render(p.data, p.ids.cameras["head"], rgb=False)

    def render_view(
        self,
        camera: str = "head",
        *,
        shadows: bool = False,
        noise: DepthNoise | None = None,
    ) -> View:
        """Capture one view from ``camera`` now (see :meth:`clothfold.sim.SimRobot.render_view`)."""
        if camera not in self.p.ids.cameras:
            raise InvalidInputError(
                f"camera: expected one of {sorted(self.p.ids.cameras)}, got {camera!r}"
            )
        return self.view(camera, shadows=shadows, noise=noise)

    def view(
        self,
        camera: str,
        *,
        shadows: bool = False,
        noise: DepthNoise | None = None,
        arm: str | None = None,
    ) -> View:
        """Render ``camera`` into a view.

        The view's :attr:`~clothfold.interface.View.arm` is ``arm`` (default: the first arm
        that holds cloth, or none).
        """
        frame = self._render(camera, shadows=shadows, shadowed_rgb=False, noise=noise)
        assert frame.rgb is not None  # rendered with rgb=True
        return self._as_view(frame, frame.rgb, camera, bool(shadows), arm)

    def view_pair(
        self, camera: str, *, noise: DepthNoise | None = None, arm: str | None = None
    ) -> tuple[View, View]:
        """The view of ``camera`` without and with cast shadows, at the same instant.

        One depth and one segmentation render serve both (they do not depend on the lighting),
        so depth noise is drawn once; otherwise as two calls of :meth:`view` (``shadows=False``,
        then ``True``) without the simulation moving in between.
        """
        frame = self._render(camera, shadows=False, shadowed_rgb=True, noise=noise)
        assert frame.rgb is not None and frame.rgb_shadows is not None
        plain = self._as_view(frame, frame.rgb, camera, False, arm)
        # the shadowed view owns its arrays: a consumer editing one view leaves the other alone
        own = dataclasses.replace(frame, depth=frame.depth.copy(), mask=frame.mask.copy())
        return plain, self._as_view(own, frame.rgb_shadows, camera, True, arm)

    def _render(
        self, camera: str, *, shadows: bool, shadowed_rgb: bool, noise: DepthNoise | None
    ) -> Frame:
        p = self.p
        if camera not in p.ids.cameras:
            raise InvalidInputError(
                f"camera: expected one of {sorted(p.ids.cameras)}, got {camera!r}"
            )
        mujoco.mj_fwdPosition(p.model, p.data)  # positions only: no solver warm start
        return self.rig.render(
            p.data,
            p.ids.cameras[camera],
            shadows=shadows,
            shadowed_rgb=shadowed_rgb,
            depth_noise=p.config.depth_noise if noise is None else noise,
            rng=p.rng,
        )

    def _as_view(self, frame: Frame, rgb: Any, camera: str, shadows: bool, arm: str | None) -> View:
        p = self.p
        holders: list[Arm] = [a for a in ARMS if p.arms[a].closed]
        holder = cast("Arm | None", arm)
        if holder is None:
            holder = holders[0] if holders else None
        poses = {a: p.gripper_pose(a) for a in holders}
        if holder is not None and holder not in poses:  # the named arm, though not holding
            poses[holder] = p.gripper_pose(holder)
        view = View(
            rgb=rgb,
            depth=frame.depth,
            mask=frame.mask,
            intrinsics=frame.intrinsics,
            camera_pose=frame.camera_pose,
            arm=holder,
            gripper_poses=poses,
            camera=camera,
            shadows=shadows,
        )
        if self._observers:
            truth = self._truth.at_view(frame)
            for observer in list(self._observers):
                observer(view, truth)
        return view
