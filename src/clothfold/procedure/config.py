"""Limits and settings of one folding episode (paper Fig. 1, Sec. III-B)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from numbers import Real
from typing import Any

import numpy as np

from clothfold._validation import as_array, check_int
from clothfold.errors import InvalidInputError
from clothfold.estimation import DEFAULT_SHOULDER_TOLERANCE

__all__ = ["AIM_SHIFT_REACH", "ProcedureConfig"]


def _count(v: Any, name: str) -> None:
    check_int(v, name, 1)


def _count0(v: Any, name: str) -> None:
    check_int(v, name, 0)


def _real(v: Any, name: str, want: str) -> float:
    if isinstance(v, bool | np.bool_) or not isinstance(v, Real):
        raise InvalidInputError(f"{name}: expected {want}, got {v!r}")
    return float(v)


def _positive(v: Any, name: str) -> None:
    want = "a finite value > 0"
    x = _real(v, name, want)
    if not (np.isfinite(x) and x > 0):
        raise InvalidInputError(f"{name}: expected {want}, got {v!r}")


def _nonnegative(v: Any, name: str, want: str = "a finite value >= 0") -> None:
    x = _real(v, name, want)
    if not (np.isfinite(x) and x >= 0):
        raise InvalidInputError(f"{name}: expected {want}, got {v!r}")


def _optional_nonnegative(v: Any, name: str) -> None:
    if v is not None:
        _nonnegative(v, name, "a finite value >= 0 or None")


def _flag(v: Any, name: str) -> None:
    if not isinstance(v, bool | np.bool_):
        raise InvalidInputError(f"{name}: expected a bool, got {v!r}")


def _locate_mode(v: Any, name: str) -> None:
    if v not in ("near", "front", "stop", "off"):
        raise InvalidInputError(f"{name}: expected 'near', 'front', 'stop' or 'off', got {v!r}")


def _verify_model(v: Any, name: str) -> None:
    if v not in ("pair", "single"):
        raise InvalidInputError(f"{name}: expected 'pair' or 'single', got {v!r}")


def _probability(v: Any, name: str) -> None:
    want = "a probability in (0, 1]"
    x = _real(v, name, want)
    if not 0 < x <= 1:
        raise InvalidInputError(f"{name}: expected {want}, got {v!r}")


def _angles(v: Any, name: str) -> None:
    as_array(v, name, (None,))  # finite, one dimension; may be empty (no turns)


AIM_SHIFT_REACH = 0.1
"""``ProcedureConfig.aim_shift`` moves a grasp point at a marker only when the target shoulder lies
within this distance [m] of the marker's centre on the rest shape (the shoulder markers: 4.4 cm;
the grid's nearest: 12 cm), where the marker's plane still describes the cloth."""

_RULES: dict[str, Callable[[Any, str], None]] = {
    "n_views": _count,
    "max_grasps": _count,
    "max_robot_time": _positive,
    "max_wall_time": _positive,
    "max_candidates": _count,
    "max_pickups": _count,
    "max_verifications": _count,
    "max_failed_scans": _count,
    "max_idle_cycles": _count,
    "shoulder_tolerance": _positive,
    "turn_angles": _angles,
    "max_reach_checks": _count,
    "reobserve": _flag,
    "locate_by_cloud": _locate_mode,
    "occlusion_gap": _positive,
    "fresh_radius": _positive,
    "fresh_min_points": _count,
    "face_min_angle": _nonnegative,
    "candidate_tolerance": _optional_nonnegative,
    "relocate_tolerance": _optional_nonnegative,
    "aim_shift": _nonnegative,
    "keep_shoulder": _flag,
    "max_futile_cycles": _count0,
    "max_point_failures": _count0,
    "target_tolerance": _positive,
    "verify_model": _verify_model,
    "verify_threshold": _probability,
    "verify_tolerance": _positive,
    "verify_prior": _flag,
}
"""One check per field of :class:`ProcedureConfig` (as :mod:`clothfold.sim.config`)."""


@dataclass(frozen=True)
class ProcedureConfig:
    """Limits and settings of one folding episode.

    The limits (grasp budget, time limits, attempt counts) are extensions: the paper ran until
    the shirt was folded. ``reobserve``, ``keep_shoulder`` and ``target_tolerance`` are
    extensions of the paper's loop, on by default; ``docs/procedure.md`` says why.

    Every field is checked on construction (counts are integers >= 1, not bools; times,
    distances and tolerances finite and > 0, ``face_min_angle`` >= 0, ``max_futile_cycles`` and
    ``max_point_failures`` integers >= 0, ``aim_shift`` >= 0, ``candidate_tolerance`` and
    ``relocate_tolerance`` >= 0 or None; flags bools; ``locate_by_cloud`` and ``verify_model``
    one of their modes;
    ``turn_angles`` finite), raising :class:`~clothfold.errors.InvalidInputError` naming it.
    """

    n_views: int = 8
    """Stops of the 360° scan (Sec. IV-B)."""
    max_grasps: int = 20
    """Grasp budget per episode (the paper's worst run needed 15, Sec. VII-B)."""
    max_robot_time: float = 3600.0
    """Robot-time limit per episode [s]."""
    max_wall_time: float = 3600.0
    """Wall-clock limit per episode [s]."""
    max_candidates: int = 8
    """Grasp points tried per cycle before rescanning (Sec. III-B step 5)."""
    max_pickups: int = 3
    """Pick-up attempts (first one and after drops)."""
    max_verifications: int = 6
    """Verification attempts before giving up (an extension: the paper verified until folded).
    A rejected pair costs the walk about two grasps, and about half the truly held pairs are
    rejected (``docs/procedure.md``); within the grasp budget the walk tries again."""
    max_failed_scans: int = 3
    """Consecutive scans without an estimate before giving up."""
    max_idle_cycles: int = 3
    """Consecutive scan cycles without any reachable valid pose before giving up."""
    shoulder_tolerance: float = DEFAULT_SHOULDER_TOLERANCE
    """Geodesic distance [m] within which a held vertex counts as a shoulder."""
    turn_angles: tuple[float, ...] = (np.pi / 2, -np.pi / 2, np.pi)
    """Turns of the held shirt tried when a pose is out of reach (Sec. III-B step 6) [rad]."""
    max_reach_checks: int = 25
    """Best-ranked poses of a grasp point whose reachability is checked, per turn (each check
    is an inverse-kinematics problem; see :func:`~clothfold.procedure.first_reachable_pose`)."""
    reobserve: bool = True
    """Plan each grasp on what the camera sees now rather than on the cloud registered from all
    scan stops (an extension). The grasp point is planned on the scan's last stop (the shirt as
    it hangs when the grasp starts) when that view sees the point's marker or has cloud around
    its fused position; otherwise the held shirt is first turned so that the point faces the
    camera and looked at again (a one-stop ``robot.scan(arm, 1)``); a point still neither seen
    nor covered is skipped (the step records ``located="lost"``). After a turn for reach
    (Sec. III-B step 6) the point is looked at and planned again. ``False``: the paper's single
    plan on the scan's observation."""
    locate_by_cloud: str = "near"
    """``reobserve``: when a point whose marker the last view does not see counts as located
    there. ``"near"``: that view has cloud around its fused position (``fresh_radius``,
    ``fresh_min_points``). ``"front"``: that, and no more than ``fresh_min_points`` of the view's
    cloud lie in front of it towards the camera (within ``fresh_radius`` of the line of sight,
    closer by more than ``occlusion_gap``): cloth between it and the camera is another layer or
    part of the shirt that would be grasped instead. ``"stop"``: as ``"near"`` on the scan's
    last stop, but on a look after a turn only the marker itself locates the point: the scan's
    positions do not say where the turned cloth hangs (after a turn for reach the turned first
    plan is then kept). ``"off"``:
    only a point whose marker is seen now is planned on. Otherwise the shirt is turned to face
    the camera and looked at, and a marker still unseen is ``"lost"``. Cloud around a fused
    position is often something else (``docs/procedure.md`` has the measured rates). An
    extension."""
    occlusion_gap: float = 0.02
    """``locate_by_cloud="front"``: cloud closer to the camera than the point by more than this
    [m] is in front of it (the panels of the hanging shirt are 1-5 cm apart)."""
    fresh_radius: float = 0.03
    """``reobserve``: the last view "covers" a point with ``fresh_min_points`` cloud points
    within this distance of it [m]."""
    fresh_min_points: int = 10
    """``reobserve``: see ``fresh_radius``."""
    face_min_angle: float = np.deg2rad(20.0)
    """``reobserve``: smaller turns towards the camera are not worth a new look [rad]."""
    candidate_tolerance: float | None = 0.06
    """A seen marker farther from the holding gripper than its geodesic distance from the
    estimated held vertex plus this [m] is not a grasp point (Sec. III-B step 4): cloth does not
    stretch, so it is a wrong decode or a marker located on another surface, and the greedy rule
    would prefer exactly the wrong decodes that claim a shoulder. An extension; ``None``: every
    seen marker is a candidate (the paper)."""
    relocate_tolerance: float | None = 0.05
    """``reobserve``: a point's marker seen in the latest view farther than this [m] from where
    the scan located it (both in the holding gripper's frame) is a wrong decode there; the point
    is then located as if its marker were not seen. An extension; ``None``: every detection is
    trusted."""
    aim_shift: float = 0.0
    """Move the grasp point at a marker next to the walk's target shoulder this far [m] towards
    the shoulder, along the marker's plane as its corners are seen now
    (:attr:`~clothfold.perception.Observation.marker_corners`,
    :meth:`~clothfold.garment.TshirtMesh.marker_frame_coordinates`), at most
    to the shoulder itself. No marker is printed on the shoulder seam; the nearest are 4.4 cm
    from it, so a pinch at the marker holds the shoulder only when it lands on the shoulder's
    side. The corners are those of the view the grasp is planned on when it sees the marker,
    else the scan's (a point located by the cloud, ``reobserve``); applied when they are known
    and the shoulder is within :data:`AIM_SHIFT_REACH` of the marker on the rest shape; the
    target is the shoulder nearest to the point other than the one the holder is believed at.
    An extension; 0: the paper's grasp at the marker."""
    keep_shoulder: bool = True
    """When the holding gripper is believed at a shoulder and the new grasp is not believed at
    the other one, release the *new* grasp instead, keep the shoulder, and do not try that point
    again while the same gripper holds the shirt (an extension). ``False``: the paper, which
    releases the other gripper after every successful grasp."""
    max_futile_cycles: int = 3
    """``keep_shoulder``: at most this many cycles in a row that release the new grasp; the next
    one hands over as the paper does (the shoulder is let go, the shirt hangs from the new grasp
    and shows other points). It bounds the loop of near misses around a shoulder that cannot be
    grasped from where the shirt hangs (Sec. VII-B: grasps "very close but not close enough to
    the target positions" prevent them from being grasped; "grasping of points further away may
    lead to a reduced number of regrasps"), and recovers from a holder wrongly believed at a
    shoulder. An extension; 0: no bound."""
    max_point_failures: int = 2
    """A grasp point whose grasps failed this many times while the same gripper holds the shirt
    is not tried again until the holder changes (an extension: the greedy rule would aim at the
    same unreachable point after every failed grasp). 0: no limit, the paper's rule."""
    target_tolerance: float = 0.15
    """While one gripper is believed at a shoulder, a successful grasp *aimed* within this
    geodesic distance [m] of the other shoulder goes to verification (Sec. III-B step 7), which
    estimates both held points and decides (an extension: a grasp holds a patch around its aim,
    so the aim alone says too little; the paper's test is the aim at the shoulder)."""
    verify_model: str = "pair"
    """How verification (Sec. III-B step 7) estimates the two held points: ``"pair"`` jointly,
    cloth hanging between both grippers (:func:`clothfold.estimation.estimate_held_pair`, when
    the estimator offers ``estimate_pair``), passed when the posterior probability that they are
    two different shoulders (within ``verify_tolerance``) reaches ``verify_threshold``;
    ``"single"``: one Sec. V estimate per gripper from the markers nearer to it, passed when both
    are at different shoulders (an extension either way; the paper does not say how)."""
    verify_threshold: float = 0.5
    """``verify_model="pair"``: the posterior probability of "both shoulders held" that passes:
    more likely than not. Calibrated on labelled two-gripper states and on the loop's own
    verifications (``docs/procedure.md``): 0.05 passed as many truly held pairs on both and more
    near misses (7 against 2 of 28 labelled, 4 against 2 of 15 in the loop)."""
    verify_tolerance: float = 0.075
    """Geodesic distance [m] within which verification (Sec. III-B step 7) counts an estimated
    held vertex as a shoulder: the ``"pair"`` posterior's mass and the ``"single"`` rule. Its
    own setting, calibrated with ``verify_threshold`` on labelled two-gripper states
    (``docs/procedure.md``); the walk's beliefs use ``shoulder_tolerance``."""
    verify_prior: bool = False
    """``verify_model="pair"``: the held vertex of a gripper that was scanned holding the shirt
    alone, and has held it since, gets that scan's estimate as its prior (its cost,
    :attr:`~clothfold.estimation.VertexEstimate.cost`): the scan saw the shirt from all sides,
    the presentation from three (an extension; the paper estimates both anew)."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _RULES[f.name](getattr(self, f.name), f.name)

    @classmethod
    def paper_walk(cls, **changes: Any) -> ProcedureConfig:
        """The paper's greedy walk (Sec. III-B steps 4-6), other fields default or ``changes``.

        After every successful grasp not believed at the other shoulder the holding gripper lets
        go (``keep_shoulder=False``), and a point is aimed at again however often its grasp failed
        (``max_point_failures=0``); ``max_futile_cycles`` is then moot. For comparing the walk
        with clothfold's bounded one on the same seeds (``clothfold fold --paper-walk``).

        >>> ProcedureConfig.paper_walk(max_grasps=10).keep_shoulder
        False
        """
        walk: dict[str, Any] = {"keep_shoulder": False, "max_point_failures": 0}
        return cls(**{**walk, **changes})


if {f.name for f in dataclasses.fields(ProcedureConfig)} != set(_RULES):  # pragma: no cover
    raise RuntimeError("ProcedureConfig fields and _RULES differ")
