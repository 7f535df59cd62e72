"""The grippers at work: reach, grasp (approach, close, sense), release (paper Sec. III-B step 6).

On the way in the finger pads and the palm collide with the cloth and push it away, so what is held
is decided from where the cloth is when the pads close, not where it was planned. On closing, the
cloth between the pads is attached to the gripper through its ``connect`` slots
(:mod:`clothfold.sim.grasp`); while the fingers close, the attached vertices are drawn into the jaw.
The default grasp model (``SimConfig.grasp_model="pads"``) is a fingertip pinch: the cloth must
cover at least ``min_pad_cover`` of the pad area (a grazed edge slips out, the fingers close on
nothing) and only the cloth the pads squeeze is held: one triangle per layer, the one the ray
nearest the pads' middle meets (3 vertices a layer); ``"space_box"`` holds every triangle crossing
the space box (the first model: 6–16 vertices, and any cloth in the box holds). The sensed opening
is ``layers × 2 radius``; success is an opening above ``SimConfig.success_opening``.

Deviation from the paper: the grasp is kinematic (equality constraints), not friction between
the pads.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from clothfold._validation import as_array, as_rotation, as_vector
from clothfold.errors import InvalidInputError
from clothfold.interface import GraspOutcome

from .grasp import ClosingRegionContents, cloth_in_closing_region, sensed_opening
from .motion import Motion
from .physics import Physics, SimFault, Unreachable, check_arm

__all__ = ["Hands", "grasp_truth", "held_patch"]


def grasp_truth(contents: ClosingRegionContents, held: NDArray) -> dict[str, Any]:
    """The ground truth of one closing (``SimRobot.truth()["grasp"][arm]``; evaluation only).

    ``held_vertices`` (attached), ``n_layers``, ``n_components``, ``crossing_faces`` (triangles
    crossing the space box), ``pad_cover`` (share of the pad area with cloth between the pads)
    and ``cause``: ``"held"``, ``"empty"`` (no cloth crossed the space box when the pads closed)
    or ``"grazed"`` (cloth crossed it, but too little lay under the pads to hold).
    """
    n = len(held)
    cause = "held" if n else ("empty" if contents.empty else "grazed")
    return {
        "held_vertices": [int(v) for v in held],
        "n_layers": contents.n_layers,
        "n_components": contents.n_components,
        "crossing_faces": contents.faces.tolist(),
        "pad_cover": float(contents.pad_cover),
        "cause": cause,
    }


def held_patch(contents: ClosingRegionContents, model: str, min_pad_cover: float) -> NDArray:
    """The vertices a closing gripper holds, by grasp model (``SkillConfig.grasp_model``).

    ``"space_box"``: every vertex of the triangles crossing the space box. ``"pads"``: the vertices
    of the pinched triangles (:attr:`ClosingRegionContents.pad_vertices`), provided the cloth covers
    at least ``min_pad_cover`` of the pad area (less is a grazed edge, which slips out: nothing
    held).
    """
    if not isinstance(contents, ClosingRegionContents):
        raise InvalidInputError(
            f"contents: expected a ClosingRegionContents, got {type(contents).__name__}"
        )
    if model not in ("pads", "space_box"):
        raise InvalidInputError(f"model: expected 'pads' or 'space_box', got {model!r}")
    if isinstance(min_pad_cover, bool) or not 0.0 <= float(min_pad_cover) <= 1.0:
        raise InvalidInputError(f"min_pad_cover: expected a share in [0, 1], got {min_pad_cover!r}")
    if model == "space_box":
        return contents.vertices
    if contents.empty or contents.pad_cover < min_pad_cover or contents.pad_vertices.size < 3:
        return np.zeros(0, np.int64)
    return contents.pad_vertices


class Hands:
    """Grasping and releasing with either gripper.

    Parameters
    ----------
    physics : Physics
        The shared simulation state.
    motion : Motion
        The arms' motions.
    """

    def __init__(self, physics: Physics, motion: Motion) -> None:
        self.p = physics
        self.motion = motion

    def check_pose(self, pose: Any) -> tuple[NDArray, NDArray, float]:
        """``(position (3,), rotation (3, 3), opening)`` of a PoseLike, validated."""
        for attr in ("position", "rotation", "opening"):
            if not hasattr(pose, attr):
                raise InvalidInputError(
                    f"pose: expected a PoseLike with .position, .rotation, .opening; "
                    f"{type(pose).__name__} has no .{attr}"
                )
        p = as_vector(pose.position, "pose.position")
        R = as_rotation(pose.rotation, "pose.rotation")
        o = float(as_array(pose.opening, "pose.opening", ()))
        max_opening = self.p.config.gripper.max_opening
        if not 0.0 < o <= max_opening + 1e-9:
            raise InvalidInputError(
                f"pose.opening: expected a value in (0, {max_opening}], got {o}"
            )
        return p, R, o

    def holding(self, arm: Any) -> bool:
        """Whether the gripper of ``arm`` is closed with its opening above the threshold."""
        a = check_arm(arm)
        st = self.p.arms[a]
        return bool(st.closed and st.sensed > self.p.config.success_opening)

    def reachable(self, arm: Any, pose: Any) -> bool:
        """Whether IK reaches ``pose`` and its pre-grasp pose with ``arm``."""
        a = check_arm(arm)
        p, R, _ = self.check_pose(pose)
        pre = p - self.p.config.pregrasp_distance * R[:, 0]
        k = self.p.kinematics
        q = self.p.arms[a].q
        rng = self.p.rng
        return bool(
            k.reachable(a, pre, R, q_init=q, rng=rng, roll_symmetric=True)
            and k.reachable(a, p, R, q_init=q, rng=rng, roll_symmetric=True)
        )

    def grasp(self, arm: Any, pose: Any) -> GraspOutcome:
        """Pre-grasp, approach, close, pull back a little, sense (``SimRobot.grasp``).

        The attempt's ground truth goes to ``Physics.grasp_truth[arm]``
        (``SimRobot.truth()["grasp"]``), never into the outcome.
        """
        a = check_arm(arm)
        p, R, o = self.check_pose(pose)
        ph = self.p
        ph.grasp_truth[a] = {}
        if ph.fault:
            return GraspOutcome(False, reason=f"robot fault: {ph.fault}")
        if ph.arms[a].closed:
            return GraspOutcome(False, reason="gripper already closed")
        t0 = ph.time
        try:
            return self._grasp(a, p, R, o, t0)
        except Unreachable as exc:
            return GraspOutcome(False, reason=str(exc), duration=ph.time - t0)
        except SimFault as exc:
            ph.fault = str(exc)
            ph.grasp_truth[a] = {"held_vertices": ph.slots[a].held.tolist()}
            return GraspOutcome(False, reason=ph.fault, duration=ph.time - t0)

    def _grasp(self, a: str, p: NDArray, R: NDArray, o: float, t0: float) -> GraspOutcome:
        ph, mo = self.p, self.motion
        cfg = ph.config
        pre = p - cfg.pregrasp_distance * R[:, 0]
        plan = mo.plan(a, pre, R, roll_symmetric=True)
        Rg = plan.tcp_poses([plan.duration])[0][:3, :3]  # the roll-symmetric choice
        approach = mo.plan_from(a, plan, p, Rg)
        mo.execute({a: plan}, {a: (ph.arms[a].opening, o)})
        if cfg.approach_speed is None:
            mo.execute({a: approach})
        else:
            mo.execute_path({a: approach}, cfg.approach_speed)
        contents = self.close(a)
        # Pull back a little along the approach axis (the cloth comes along if held).
        T = ph.gripper_pose(a)
        back = T[:3, 3] - cfg.pullback_distance * T[:3, 0]
        try:
            mo.move(a, back, T[:3, :3])
        except Unreachable:
            pass
        st = ph.arms[a]
        ph.grasp_truth[a] = grasp_truth(contents, ph.slots[a].held)
        ok = self.holding(a)
        if not ok:
            self.open_and_retreat(a)
        return GraspOutcome(
            success=ok,
            opening=st.sensed,
            reason="" if ok else "nothing between the pads",
            duration=ph.time - t0,
        )

    def close(self, a: str) -> ClosingRegionContents:
        """Close the gripper of ``a``: attach the cloth in its space box, squeeze, sense."""
        ph = self.p
        cfg = ph.config
        st = ph.arms[a]
        mujoco.mj_fwdPosition(ph.model, ph.data)
        T = ph.gripper_pose(a)
        g = cfg.gripper
        contents = cloth_in_closing_region(
            ph.vertices(),
            ph.faces,
            T[:3, 3],
            T[:3, :3],
            max(st.opening, 1e-4),
            finger_length=g.finger_length,
            finger_height=g.finger_height,
        )
        st.contents = contents
        verts = held_patch(contents, cfg.grasp_model, cfg.min_pad_cover)
        if verts.size == 0:
            st.sensed = 0.0
            self.motion.fingers(a, 0.0)
        else:
            if len(verts) > ph.slots[a].capacity:
                centre = T[:3, 3] - T[:3, 0] * g.finger_length / 2
                dist = np.linalg.norm(ph.vertices()[verts] - centre, axis=1)
                verts = np.sort(verts[np.argsort(dist, kind="stable")[: ph.slots[a].capacity]])
            slots = ph.slots[a]
            slots.attach(ph.data, verts, T)
            st.sensed = sensed_opening(
                contents.n_layers, cfg.layer_thickness, max_opening=g.max_opening
            )
            # The pads stop on the cloth; they no longer push it (the patch is attached). While
            # they close, the held vertices are drawn into the jaw: their anchors move to the
            # nearest point of the closed space box.
            ph.set_collisions(a, fingers=False, palm=True)
            a0 = slots.anchors
            final = min(st.sensed, st.opening)
            lo = np.array([-g.finger_length, -final / 2, -g.finger_height / 2])
            a1 = np.clip(a0, lo, -lo * np.array([0.0, 1.0, 1.0]))
            self._squeeze(a, a0, a1, st.opening, final)
        st.closed = True
        return contents

    def _squeeze(self, a: str, a0: NDArray, a1: NDArray, o0: float, o1: float) -> None:
        """Close the fingers from ``o0`` to ``o1`` while the anchors move from ``a0`` to ``a1``."""
        ph = self.p
        dt = ph.config.timestep
        n = max(1, int(np.ceil(ph.config.gripper_time / dt)))
        T = ph.gripper_pose(a)
        slots = ph.slots[a]
        for i in range(n):
            s = (i + 1) / n
            s = s * s * (3 - 2 * s)
            slots.set_anchors(a0 + s * (a1 - a0))
            ph.apply_gripper(a, T, o0 + s * (o1 - o0))
            mujoco.mj_step(ph.model, ph.data)
            if (i + 1) % 10 == 0:
                ph.check()
        ph.check()
        ph.arms[a].opening = float(o1)

    def open_and_retreat(self, a: str, direction: NDArray[np.float64] | None = None) -> None:
        """Release, open and move ``pregrasp_distance`` along ``direction``.

        The default direction is back along the approach axis; afterwards the gripper's geoms
        collide with the cloth again.
        """
        ph = self.p
        cfg = ph.config
        ph.slots[a].release(ph.data)
        st = ph.arms[a]
        st.closed = False
        st.sensed = 0.0
        st.contents = None
        self.motion.fingers(a, cfg.gripper.max_opening)
        T = ph.gripper_pose(a)
        step = -T[:3, 0] if direction is None else np.asarray(direction, float)
        try:
            self.motion.move(a, T[:3, 3] + cfg.pregrasp_distance * step, T[:3, :3])
        except Unreachable:
            pass
        ph.set_collisions(a, fingers=True, palm=True)

    def release(self, arm: Any) -> None:
        """Open the gripper of ``arm`` and move it back along its approach axis."""
        a = check_arm(arm)
        self.p.guard(None, self.open_and_retreat, a)
