"""Saved simulator states: the complete state of a :class:`~clothfold.sim.SimRobot` at a moment.

A :class:`SimState` holds everything the next step of an episode depends on: MuJoCo's integration
state (time, ``qpos``, ``qvel``, warm start, mocap bodies, active equalities), the parts of the
model the simulator changes while it runs (the grasp slots' equality targets and anchors, the
finger and palm collision flags), each arm's state (joint configuration, opening, what the
gripper closed on), the held vertices, the episode's random generator, the robot-time origin, the
fault, the ground truth of the latest grasps and the robot kinematics' own joint state (IK warm
starts read it). Loaded into a fresh :class:`~clothfold.sim.SimRobot` built with the same scene,
the simulation continues bit-identically: the same calls give the same states, images and
decisions as in the run that saved it.

States are saved as ``.npz`` files (arrays plus one JSON metadata entry; no pickles), small enough
to ship as test and benchmark fixtures (tens of kB on the default shirt). A state records the
scene's fingerprint (:attr:`clothfold.sim.scene.Scene.fingerprint`) and is refused by a robot
whose scene differs.

>>> robot = SimRobot(config, seed=3)                         # doctest: +SKIP
>>> arm = robot.pick_up_highest_point()                      # doctest: +SKIP
>>> robot.save_state("after_pickup.npz", name="after pickup")  # doctest: +SKIP
>>> other = SimRobot(config)                                 # doctest: +SKIP
>>> other.load_state("after_pickup.npz")                     # doctest: +SKIP
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from clothfold.errors import InvalidInputError
from clothfold.interface import ARMS

from .grasp import ClosingRegionContents
from .physics import ArmState

if TYPE_CHECKING:
    from .physics import Physics

__all__ = ["STATE_FORMAT", "SimState", "capture_state", "restore_state"]

STATE_FORMAT = 1
"""Version of the saved-state layout."""

_SPEC = int(mujoco.mjtState.mjSTATE_INTEGRATION)


@dataclass(frozen=True, eq=False)
class SimState:
    """The complete state of a simulated robot at one moment (see the module docstring).

    Attributes
    ----------
    name : str
        What the moment is (e.g. ``"after pickup"``, ``"before grasp 2"``).
    fingerprint : str
        The scene's fingerprint; only a robot with the same scene loads the state.
    arrays : dict of str to ndarray
        The numeric state (MuJoCo state vector, model fields, arm and kinematics state).
    meta : dict
        The rest (JSON-compatible): arm flags, random generator state, fault, grasp truth,
        versions, and whatever the caller adds (``info``).
    """

    name: str
    fingerprint: str
    arrays: dict[str, NDArray[Any]] = field(repr=False)
    meta: dict[str, Any] = field(repr=False)

    @property
    def info(self) -> dict[str, Any]:
        """What the saver added (seed, step, truth labels ...)."""
        return dict(self.meta.get("info", {}))

    @property
    def time(self) -> float:
        """Robot time of the episode at the saved moment [s]."""
        return float(self.meta["robot_time"])

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the state to ``path`` (``.npz``) atomically and return the path."""
        p = Path(path)
        meta = {"name": self.name, "fingerprint": self.fingerprint, **self.meta}
        buf = io.BytesIO()
        entries: dict[str, Any] = {
            "__meta__": np.frombuffer(json.dumps(meta).encode(), np.uint8),
            **self.arrays,
        }
        np.savez_compressed(buf, **entries)
        tmp = p.with_name(f".{p.name}.tmp")
        tmp.write_bytes(buf.getvalue())
        tmp.replace(p)
        return p

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SimState:
        """Read a state written by :meth:`save`.

        Raises
        ------
        InvalidInputError
            If the file is not a saved state of this format.
        """
        p = Path(path)
        try:
            with np.load(p, allow_pickle=False) as z:
                arrays = {k: np.array(z[k]) for k in z.files}
        except (OSError, ValueError) as exc:
            raise InvalidInputError(
                f"path: expected a saved simulator state, got {p} ({exc})"
            ) from None
        raw = arrays.pop("__meta__", None)
        if raw is None:
            raise InvalidInputError(
                f"path: expected a saved simulator state, got {p} (no metadata)"
            )
        meta = json.loads(raw.tobytes().decode())
        if meta.get("format") != STATE_FORMAT:
            raise InvalidInputError(
                f"path: expected state format {STATE_FORMAT}, got {meta.get('format')!r} in {p}"
            )
        name = str(meta.pop("name"))
        fingerprint = str(meta.pop("fingerprint"))
        return cls(name=name, fingerprint=fingerprint, arrays=arrays, meta=meta)


def _contents_arrays(arm: str, c: ClosingRegionContents | None) -> dict[str, NDArray[Any]]:
    if c is None:
        return {}
    return {
        f"{arm}/contents_faces": c.faces.copy(),
        f"{arm}/contents_vertices": c.vertices.copy(),
        f"{arm}/contents_pad_vertices": c.pad_vertices.copy(),
    }


def capture_state(physics: Physics, name: str = "", info: dict[str, Any] | None = None) -> SimState:
    """The :class:`SimState` of ``physics`` now (nothing is changed).

    Raises
    ------
    InvalidInputError
        If ``name`` is not a string or ``info`` not a JSON-compatible dict.
    """
    if not isinstance(name, str):
        raise InvalidInputError(f"name: expected a str, got {type(name).__name__}")
    if info is not None and not isinstance(info, dict):
        raise InvalidInputError(f"info: expected a dict or None, got {type(info).__name__}")
    try:
        json.dumps(info or {})
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"info: expected JSON-compatible values, got {exc}") from None
    m, d = physics.model, physics.data
    size = mujoco.mj_stateSize(m, _SPEC)
    vec = np.empty(size)
    mujoco.mj_getState(m, d, vec, _SPEC)
    arrays: dict[str, NDArray[Any]] = {
        "mj_state": vec,
        "eq_obj1id": np.array(m.eq_obj1id),
        "eq_obj2id": np.array(m.eq_obj2id),
        "eq_data": np.array(m.eq_data),
        "geom_contype": np.array(m.geom_contype),
        "geom_conaffinity": np.array(m.geom_conaffinity),
        "kinematics_qpos": np.array(physics.kinematics.data.qpos),
    }
    arms: dict[str, Any] = {}
    for a in ARMS:
        st = physics.arms[a]
        arrays[f"{a}/q"] = np.array(st.q)
        arrays[f"{a}/held"] = physics.slots[a].held
        arrays.update(_contents_arrays(a, st.contents))
        arms[a] = {
            "opening": float(st.opening),
            "closed": bool(st.closed),
            "sensed": float(st.sensed),
            "contents": None
            if st.contents is None
            else {
                "n_layers": int(st.contents.n_layers),
                "n_components": st.contents.n_components,
                "pad_cover": float(st.contents.pad_cover),
            },
        }
    meta: dict[str, Any] = {
        "format": STATE_FORMAT,
        "mujoco": mujoco.__version__,
        "arms": arms,
        "rng": physics.rng.bit_generator.state,
        "rng_kind": type(physics.rng.bit_generator).__name__,
        "fault": physics.fault,
        "t0": float(physics.t0),
        "robot_time": physics.time,
        "warn_excess": int(physics.warnings() - physics.warn0),
        "grasp_truth": physics.grasp_truth,
        "info": dict(info or {}),
    }
    return SimState(name=name, fingerprint=physics.scene.fingerprint, arrays=arrays, meta=meta)


def restore_state(physics: Physics, state: SimState) -> None:
    """Put ``physics`` into ``state`` (the robot must have been built with the same scene).

    Raises
    ------
    InvalidInputError
        If ``state`` was saved from another scene.
    """
    if not isinstance(state, SimState):
        raise InvalidInputError(f"state: expected a SimState, got {type(state).__name__}")
    if state.fingerprint != physics.scene.fingerprint:
        raise InvalidInputError(
            "state: expected a state of this robot's scene (fingerprint "
            f"{physics.scene.fingerprint[:12]}), got one of {state.fingerprint[:12]} "
            "(another mesh or SimConfig scene field)"
        )
    m, d, A, meta = physics.model, physics.data, state.arrays, state.meta
    mujoco.mj_resetData(m, d)
    m.eq_obj1id[:] = A["eq_obj1id"]
    m.eq_obj2id[:] = A["eq_obj2id"]
    m.eq_data[:] = A["eq_data"]
    m.geom_contype[:] = A["geom_contype"]
    m.geom_conaffinity[:] = A["geom_conaffinity"]
    mujoco.mj_setState(m, d, np.asarray(A["mj_state"], dtype=np.float64), _SPEC)
    for a in ARMS:
        s = meta["arms"][a]
        contents = None
        if s["contents"] is not None:
            contents = ClosingRegionContents(
                faces=np.asarray(A[f"{a}/contents_faces"], dtype=np.int64),
                vertices=np.asarray(A[f"{a}/contents_vertices"], dtype=np.int64),
                n_layers=int(s["contents"]["n_layers"]),
                n_components=int(s["contents"]["n_components"]),
                # States saved before the pad model (``grasp_model``) lack these two.
                pad_cover=float(s["contents"].get("pad_cover", 0.0)),
                pad_vertices=np.asarray(
                    A.get(f"{a}/contents_pad_vertices", np.zeros(0)), dtype=np.int64
                ),
            )
        physics.arms[a] = ArmState(
            q=np.array(A[f"{a}/q"], dtype=np.float64),
            opening=float(s["opening"]),
            closed=bool(s["closed"]),
            sensed=float(s["sensed"]),
            contents=contents,
        )
        physics.slots[a].restore(np.asarray(A[f"{a}/held"], dtype=np.int64))
    kind = meta.get("rng_kind", "PCG64")
    bitgen = getattr(np.random, kind)()
    bitgen.state = meta["rng"]
    physics.rng = np.random.Generator(bitgen)
    physics.kinematics.data.qpos[:] = A["kinematics_qpos"]
    physics.kinematics.forward()
    physics.fault = str(meta["fault"])
    physics.t0 = float(meta["t0"])
    physics.warn0 = physics.warnings() - int(meta["warn_excess"])
    physics.grasp_truth = json.loads(json.dumps(meta["grasp_truth"]))
    mujoco.mj_forward(m, d)
