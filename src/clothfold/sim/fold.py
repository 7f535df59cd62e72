"""Skill: the open-loop fold onto the table (Sec. III-B step 8).

Both grippers hold the shoulders, spread to ``SimConfig.hold_width``. The paper gives no more
detail than "the sleeves and shirt sides are rotated inwards and the shirt is placed on a table
with one folding motion"; the motions are clothfold's (``SimConfig.fold_style``):

* ``"lay"`` (default): the shirt is carried slowly over the point where the hem is to lie
  (``fold_x``) and comes to rest; the head camera measures how far it hangs below the grippers;
  the hem is set down, the grippers draw back towards the robot and down at 45° by half that
  length, laying the lower half out from the hem, and swing the upper half over it on a quarter
  circle about the fold line (one steady motion each, ``Motion.execute_path``), the fingers
  pointing forwards and tilting down (``fold_hold="forward"``). ``fold_hold="upright"`` keeps the
  verification's orientation (fingers up, leaning forwards by ``fold_lean``) until the swing and
  turns the grippers with the upper half about the fold line during it: a grasp holds its patch
  rigidly, and turning the fingers forwards turns the cloth that leaves it (the shirt hangs
  slanted). Optional shakes before it comes to rest (``fold_shakes``, off by default).
  Deviation: the sleeves and sides are not turned in.
* ``"compact"``: sides turned inwards (each gripper turns 60° towards the other while they close
  in), the hem touched down far out (``fold_x``, ``fold_hem_height``), back towards the robot
  and down (``fold_near_x``), forwards again just above the table.

Then they let go and lift straight up (backing out along the approach axis would drag the laid
shirt with the palm). ``docs/simulator.md`` compares the two on labelled states.
"""

from __future__ import annotations

import numpy as np

from clothfold.garment import tshirt_dimensions
from clothfold.interface import ARMS
from clothfold.transforms import frame_from_axes, rot_z

from .motion import Motion
from .physics import Physics, Unreachable
from .pickup import cloud
from .verification import hold_width
from .views import Cameras

__all__ = ["Fold", "fold_length"]

_UP = np.array([0.0, 0.0, 1.0])


class Fold:
    """The fold skill.

    Parameters
    ----------
    physics, motion, cameras
        The simulator's layers.
    """

    def __init__(self, physics: Physics, motion: Motion, cameras: Cameras) -> None:
        self.p = physics
        self.motion = motion
        self.cameras = cameras

    def fold(self) -> bool:
        """Run the fold; whether the motion ran (False when a key pose is out of reach)."""
        cfg = self.p.config
        try:
            if cfg.fold_style == "lay":
                self._lay_and_fold()
            else:
                self._compact()
        except Unreachable:
            return False
        self._release()
        return True

    def _frames(self) -> dict[str, np.ndarray]:
        return {
            "left": frame_from_axes([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            "right": frame_from_axes([1.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
        }

    def _path(
        self,
        points: list[np.ndarray],
        frames: list[dict[str, np.ndarray]],
        width: float,
        speed: float | None = None,
    ) -> None:
        """Both grippers through ``points`` (the pair's centre) without stopping.

        ``frames``: each point's gripper rotations by arm (:meth:`_turns`). ``speed``: peak TCP
        speed [m/s], default ``SimConfig.fold_speed``.
        """
        mo = self.motion
        off = np.array([0.0, width / 2, 0.0])
        plans = {}
        for a, sign in (("left", 1.0), ("right", -1.0)):
            keys = [(c + sign * off, f[a]) for c, f in zip(points, frames, strict=True)]
            plans[a] = mo.plan(a, keys[-1][0], keys[-1][1], via=keys[:-1] or None)
        mo.execute_path(plans, self.p.config.fold_speed if speed is None else speed)

    def _turns(self, turns: list[float] | np.ndarray) -> list[dict[str, np.ndarray]]:
        """Gripper rotations by arm for each of ``turns`` [rad] (``SimConfig.fold_hold``).

        ``"upright"``: the verification's frame (fingers up, closing along x) turned by the
        angle about the fold line's direction (y), forwards: at π/2 the fingers point forwards
        (+x) and the closing axis down. ``"forward"``: fingers forwards (+x), closing along ±y,
        tilted down by the angle.
        """
        if self.p.config.fold_hold == "upright":
            return [{a: _turned_up(float(t)) for a in ARMS} for t in turns]
        return [{a: _tilted(a, float(t)) for a in ARMS} for t in turns]

    def _lay_and_fold(self) -> None:
        """Lay the shirt out on the table by its hem, then fold the upper half over it.

        The grippers carry the shirt slowly over the point where the hem is to lie
        (``SimConfig.fold_x``), high enough for the model's body length
        (:func:`fold_length`), and let it come to rest; the head camera then measures how far
        the shirt hangs below the grippers (its lowest sensed points), ``l``. The grippers lower
        it until the hem touches, draw back towards the robot and down at 45° by ``l / 2`` — the
        lower half is laid flat from the hem back to the fold line, the upper half hangs straight
        up from it — and swing the upper half forwards over the lower one on a quarter circle
        about the fold line, so that the shoulders come down onto the hem. Each stage is one
        steady motion at ``SimConfig.fold_speed``; the grippers' orientation is
        ``SimConfig.fold_hold``'s (:meth:`_turns`; upright, leaning further where the arms do not
        reach, :meth:`_leaning_path`). With ``SimConfig.fold_shakes`` the shirt is shaken
        (:meth:`_shake`) before it comes to rest.
        """
        ph = self.p
        cfg = ph.config
        top = cfg.table_top
        width = hold_width(ph)
        far = cfg.fold_x
        upright = cfg.fold_hold == "upright"
        tilt = np.deg2rad(cfg.fold_tilt)
        lean = np.deg2rad(cfg.fold_lean) if upright else 0.0
        # upright, the arms reach fold_x up to about 1.35 m: the carry is 6 cm lower
        above = np.array([far, 0.0, top + fold_length(ph) + (0.02 if upright else 0.08)])
        if upright:
            lean = self._leaning_path([above], lean, width)
        else:
            self._path([above], self._turns([0.0]), width)
        self._shake(above, width, lean)
        ph.settle(cfg.fold_settle_time, min_time=0.2, speed=cfg.hang_settle_speed, rms_window=0.2)
        hang = self._hanging_length(above)
        # the hem touches down, then the lower half is laid out towards the robot
        half = hang / 2
        back = cfg.fold_lay_back * half
        # the swing ends over fold_x: it starts half - back behind (at 45°, over fold_x)
        touch = np.array([far - (half - back), 0.0, top + hang - 0.01])
        d = np.linspace(0.0, 1.0, 7)
        lay = [touch - np.array([back * di, 0.0, half * di]) for di in d]
        if upright:
            lean = self._leaning_path([touch, *lay[1:]], lean, width)
        else:
            self._path([touch, *lay[1:]], self._turns(tilt * d), width)
        # the upper half over the lower: a quarter circle about the fold line
        pivot = np.array([touch[0] - back, 0.0, top])
        r = half - 0.01
        t = np.linspace(np.pi / 12, np.pi / 2, 6)
        arc = [
            pivot + np.array([r * np.sin(ti), 0.0, max(r * np.cos(ti), cfg.fold_release_height)])
            for ti in t
        ]
        # upright: the grippers turn on with the upper half about the fold line, to forwards
        u = (t - t[0]) / (t[-1] - t[0])
        turns = lean + (np.pi / 2 - lean) * u if upright else tilt * (1.0 - u)
        self._path(arc, self._turns(turns), width)

    def _leaning_path(self, points: list[np.ndarray], lean: float, width: float) -> float:
        """:meth:`_path` with the ``"upright"`` hold leaning forwards; the lean used [rad].

        ``lean`` [rad] at every point, or the next of 45°, 60°, 75°, 90° that the arms reach.

        Raises
        ------
        Unreachable
            If no lean reaches every point.
        """
        for a in [lean, *(x for x in np.deg2rad([45.0, 60.0, 75.0, 90.0]) if x > lean)]:
            try:
                self._path(points, self._turns(np.full(len(points), a)), width)
            except Unreachable:
                continue
            return float(a)
        raise Unreachable("no lean of the upright hold reaches the fold's path")

    def _shake(self, centre: np.ndarray, width: float, lean: float = 0.0) -> None:
        """Drop the hanging shirt and catch it, ``SimConfig.fold_shakes`` times.

        Each drop (``fold_shake_drop``) and return is one steady motion at ``fold_shake_speed``.
        Extension (not in the paper); see ``SimConfig.fold_shakes``.
        """
        cfg = self.p.config
        low = centre - np.array([0.0, 0.0, cfg.fold_shake_drop])
        for _ in range(cfg.fold_shakes):
            self._path([low], self._turns([lean]), width, cfg.fold_shake_speed)
            self._path([centre], self._turns([lean]), width, cfg.fold_shake_speed)

    def _hanging_length(self, grippers: np.ndarray) -> float:
        """How far the shirt hangs below ``grippers`` (3,) [m], from the head camera's cloud.

        The ``SimConfig.fold_hang_percentile`` of the sensed cloth heights (default the lowest
        sensed point) plus ``fold_hang_margin``, at most the model's body length plus 15 cm;
        the body length when the camera sees too little of the shirt.
        """
        ph = self.p
        cfg = ph.config
        ph.look_at(grippers - np.array([0.0, 0.0, 0.45]))
        pts = cloud(self.cameras.head_frame())
        if len(pts) < 50:
            return fold_length(ph)
        low = float(np.percentile(pts[:, 2], cfg.fold_hang_percentile))
        hang = grippers[2] - low + cfg.fold_hang_margin
        return float(np.clip(hang, 0.2, fold_length(ph) + 0.15))

    def _compact(self) -> None:
        """The compact fold (``SimConfig.fold_style="compact"``), clothfold's first.

        Sides turned in, the hem touching down far out, back and down, forwards again low over it.
        """
        ph, mo = self.p, self.motion
        cfg = ph.config
        top = cfg.table_top
        width = hold_width(ph)
        fwd = self._frames()
        c = np.array([cfg.fold_near_x, 0.0, cfg.fold_height])
        mo.execute(mo.pair_plans(c, width, 0.0, fwd))
        ph.settle_hanging()
        turn = np.deg2rad(60.0)
        plans = {
            "left": mo.plan(
                "left", c + np.array([0.0, 0.35 * width, 0.0]), rot_z(-turn) @ fwd["left"]
            ),
            "right": mo.plan(
                "right", c - np.array([0.0, 0.35 * width, 0.0]), rot_z(turn) @ fwd["right"]
            ),
        }
        mo.execute(plans)
        ph.settle(0.3, min_time=0.3)
        far, near = cfg.fold_x, cfg.fold_near_x
        keys = (
            np.array([far, 0.0, top + cfg.fold_hem_height]),
            np.array([near, 0.0, top + 0.5 * cfg.fold_hem_height]),
            np.array([far, 0.0, top + 0.08]),
        )
        for target in keys:
            mo.execute(mo.pair_plans(target, 0.7 * width, 0.0, fwd))

    def _release(self) -> None:
        """Let go and lift straight up (backing out would drag the laid shirt with the palm)."""
        ph, mo = self.p, self.motion
        cfg = ph.config
        for a in ARMS:
            ph.slots[a].release(ph.data)
            ph.arms[a].closed = False
            ph.arms[a].sensed = 0.0
            ph.arms[a].contents = None
            ph.set_collisions(a, fingers=False, palm=False)
        mo.execute(
            {},
            {a: (ph.arms[a].opening, cfg.gripper.max_opening) for a in ARMS},
            min_duration=cfg.gripper_time,
        )
        try:
            mo.execute(
                {
                    a: mo.plan(
                        a, ph.gripper_pose(a)[:3, 3] + 0.15 * _UP, ph.gripper_pose(a)[:3, :3]
                    )
                    for a in ARMS
                }
            )
        except Unreachable:
            pass
        for a in ARMS:
            ph.set_collisions(a, fingers=True, palm=True)
        ph.settle(cfg.settle_time, min_time=0.2)
        ph.look_at(ph.table_point())


def _turned_up(angle: float) -> np.ndarray:
    """The verification's gripper frame (fingers up, closing along +x) turned about +y.

    ``angle`` [rad]: at π/2 the fingers point forwards (+x), the closing axis down.
    """
    c, s = np.cos(angle), np.sin(angle)
    return frame_from_axes([s, 0.0, c], [c, 0.0, -s])


def _tilted(arm: str, tilt: float) -> np.ndarray:
    """Fingers forwards (+x) tilted down by ``tilt`` [rad], the closing axis along ±y."""
    a = [np.cos(tilt), 0.0, -np.sin(tilt)]
    return frame_from_axes(a, [0.0, 1.0 if arm == "left" else -1.0, 0.0])


def fold_length(physics: Physics) -> float:
    """The shirt's hanging length from the shoulders the fold plans with [m].

    ``SimConfig.fold_length``, else the body length of the garment model's size
    (:func:`clothfold.garment.tshirt_dimensions`) — what the robot knows of the shirt, not the
    simulator's state.
    """
    cfg = physics.config
    if cfg.fold_length is not None:
        return float(cfg.fold_length)
    size = getattr(physics.scene.mesh, "size", "M")
    return float(tshirt_dimensions(size).body_length)
