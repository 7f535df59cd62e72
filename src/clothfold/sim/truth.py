"""Ground truth of the simulation, for evaluation only: a channel the algorithms never see.

The algorithms get :class:`~clothfold.interface.View` and
:class:`~clothfold.interface.GraspOutcome`, which carry only what a robot senses. Evaluation
reads the simulator's truth apart from them:

* :meth:`GroundTruth.truth` (``SimRobot.truth()``): the cloth now, what each gripper holds, the
  latest grasp attempt of each arm, and (optionally) the markers the head camera sees;
* a truth observer (``SimRobot.add_truth_observer``, e.g. a :class:`TruthRecorder`) receives the
  truth at every captured view, together with the view, so that a benchmark can pair them.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from clothfold.garment import TshirtMesh
from clothfold.garment.markers import marker_square_points
from clothfold.interface import ARMS, View

from .cameras import CameraRig, Frame, project_points
from .physics import Physics

__all__ = ["GroundTruth", "TruthRecorder", "ViewTruth"]


class GroundTruth:
    """What the simulator knows and the robot does not.

    Parameters
    ----------
    physics : Physics
        The shared simulation state.
    rig : CameraRig
        The renderer (for the markers the head camera sees).
    """

    def __init__(self, physics: Physics, rig: CameraRig) -> None:
        self.p = physics
        self._rig = rig
        self._markers = self._marker_table()
        # depth test: a point is seen when the depth there is within one cloth radius of it (half
        # the separation of two touching layers), plus the radius the flex is drawn above its
        # mid-surface when the flex itself is rendered (the smooth surface is the mid-surface)
        r = float(physics.config.radius)
        self._depth_tol = r if physics.scene.surface is not None else 2 * r

    def _marker_table(self) -> tuple[NDArray[np.int64], Any, NDArray[np.int64], Any]:
        """Marker ids and the weights and faces that place the markers on the cloth.

        Returns the ids (M,), the (M, V) weights of their centres, the (M, 3) faces they lie in,
        and the (M * 9, V) weights of nine points of each printed square (corners, edge
        midpoints, centre; None for a mesh that is not a ``TshirtMesh``).

        With a render surface (``Scene.surface``) a point is where the texture shows it on the
        smooth surface; otherwise on the physics triangle.
        """
        mesh = self.p.scene.mesh
        n = len(self.p.scene.rest_vertices)
        surface = self.p.scene.surface
        faces_v = self.p.faces

        def weights(faces: NDArray[np.int64], bary: NDArray[np.float64]) -> Any:
            if surface is not None:
                return surface.point_weights(faces, bary)
            rows = np.repeat(np.arange(len(faces)), 3)
            return sp.csr_array((bary.ravel(), (rows, faces_v[faces].ravel())), (len(faces), n))

        if hasattr(mesh, "marker_faces") and hasattr(mesh, "marker_barycentric"):
            ids = np.asarray(mesh.marker_ids, dtype=np.int64)
            faces = np.asarray(mesh.marker_faces, dtype=np.int64)
            bary = np.asarray(mesh.marker_barycentric, dtype=np.float64)
            squares = None
            if isinstance(mesh, TshirtMesh):
                squares = weights(*marker_square_points(mesh))
            return ids, weights(faces, bary), faces_v[faces], squares
        mv = dict(getattr(mesh, "marker_vertices", {}))
        ids = np.array(sorted(mv), dtype=np.int64)
        cols = np.array([mv[i] for i in ids], dtype=np.int64)
        W = sp.csr_array((np.ones(len(ids)), (np.arange(len(ids)), cols)), (len(ids), n))
        return ids, W, np.zeros((len(ids), 3), dtype=np.int64), None

    def marker_positions(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Marker ids (M,) and their current centres on the cloth (M, 3), world [m]."""
        ids, W, _, _ = self._markers
        return ids.copy(), np.asarray(W @ self.p.vertices())

    def marker_normals(self) -> NDArray[np.float64]:
        """(M, 3) outward unit normals of the cloth at the markers now (their faces' normals).

        The mesh's faces are counter-clockwise seen from outside, so this is the side the marker
        is printed on; zero where the mesh gives no faces.
        """
        _, _, tri, _ = self._markers
        X = self.p.vertices()
        nrm = np.cross(X[tri[:, 1]] - X[tri[:, 0]], X[tri[:, 2]] - X[tri[:, 0]])
        length = np.linalg.norm(nrm, axis=1, keepdims=True)
        return np.divide(nrm, length, out=np.zeros_like(nrm), where=length > 0)

    def visible_markers(self, frame: Frame) -> dict[str, Any]:
        """The markers inside ``frame``, on cloth pixels and not occluded (depth test).

        Returns
        -------
        dict
            ``marker_ids`` (M,), ``marker_positions`` (M, 3) world [m], ``marker_pixels``
            (M, 2) ``(u, v)`` [px], ``marker_visible`` (M,) bool, ``visible_marker_ids``, and
            ``marker_facing`` (M,): the cosine between the printed side's normal and the
            direction to the camera (1 facing it squarely, <= 0 turned away), and
            ``marker_whole_visible`` (M,): the centre and the corners and edge midpoints of the
            printed square all pass that test (the whole marker is in view), and
            ``marker_square_pixels`` (M, 9, 2): those nine points' pixels, row by row on the
            printed square (:func:`clothfold.garment.markers.marker_square_points`; (M, 1, 2), the
            centre, for a mesh without squares).
        """
        ids, pos = self.marker_positions()
        uv, z = project_points(pos, frame.intrinsics, frame.camera_pose)
        vis = self._unoccluded(uv, z, frame)
        squares = self._markers[3]
        if squares is not None:
            sq_uv, sq_z = project_points(
                np.asarray(squares @ self.p.vertices()), frame.intrinsics, frame.camera_pose
            )
            whole = self._unoccluded(sq_uv, sq_z, frame).reshape(len(ids), -1).all(axis=1)
            sq_px = sq_uv.reshape(len(ids), -1, 2)
        else:
            whole = vis.copy()
            sq_px = uv[:, None, :].copy()
        to_cam = frame.camera_pose[:3, 3] - pos
        dist = np.linalg.norm(to_cam, axis=1)
        facing = np.einsum("md,md->m", self.marker_normals(), to_cam) / np.maximum(dist, 1e-12)
        return {
            "marker_ids": ids,
            "marker_positions": pos,
            "marker_pixels": uv,
            "marker_visible": vis,
            "visible_marker_ids": ids[vis],
            "marker_facing": facing,
            "marker_whole_visible": whole & vis,
            "marker_square_pixels": sq_px,
        }

    def _unoccluded(
        self, uv: NDArray[np.float64], z: NDArray[np.float64], frame: Frame
    ) -> NDArray[np.bool_]:
        """Which projected points are inside ``frame``, on cloth pixels and not occluded."""
        H, W = frame.mask.shape
        inside = np.isfinite(uv).all(axis=1)
        inside &= (uv[:, 0] >= 0) & (uv[:, 0] <= W - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= H - 1)
        vis = np.zeros(len(uv), dtype=bool)
        idx = np.flatnonzero(inside)
        if idx.size:
            r = np.round(uv[idx, 1]).astype(int)
            c = np.round(uv[idx, 0]).astype(int)
            vis[idx] = frame.mask[r, c] & (np.abs(frame.depth[r, c] - z[idx]) < self._depth_tol)
        return vis

    def held(self) -> dict[str, list[int]]:
        """Arm -> ids of the cloth vertices its gripper's slots hold."""
        return {a: self.p.slots[a].held.tolist() for a in ARMS}

    def at_view(self, frame: Frame) -> dict[str, Any]:
        """The truth at a captured view.

        ``cloth_vertices``, ``held_vertices`` and the markers of :meth:`visible_markers` in
        ``frame``.
        """
        truth = {"cloth_vertices": self.p.vertices(), "held_vertices": self.held()}
        truth.update(self.visible_markers(frame))
        return truth

    def truth(self, *, markers: bool = True) -> dict[str, Any]:
        """The simulator's ground truth now (evaluation only, never for the algorithms).

        Parameters
        ----------
        markers : bool
            Also render the head camera's depth and mask to tell which markers it sees. Without
            it no MuJoCo function is called (the simulation is the same either way).

        Returns
        -------
        dict
            ``cloth_vertices`` (V, 3) [m]; ``held_vertices`` {arm: list of vertex ids};
            ``n_layers`` {arm: layers held}; ``grasp`` {arm: truth of that arm's latest grasp
            attempt: ``held_vertices``, ``n_layers``, ``n_components``, ``crossing_faces``
            when the gripper closed, only ``held_vertices`` after a fault while closing, empty
            when it never closed} for the arms that tried a grasp since the reset; ``time``
            [s]; ``fault``. With ``markers``: ``marker_ids`` (M,), ``marker_positions``
            (M, 3), ``marker_pixels`` (M, 2), ``marker_visible`` (M,) bool and
            ``visible_marker_ids`` from the head camera now (or ``render_error``).
        """
        p = self.p
        out: dict[str, Any] = {
            "cloth_vertices": p.vertices(),
            "held_vertices": self.held(),
            "n_layers": {a: (c.n_layers if (c := p.arms[a].contents) else 0) for a in ARMS},
            "grasp": {a: dict(t) for a, t in p.grasp_truth.items()},
            "time": p.time,
            "fault": p.fault,
        }
        if not markers:
            return out
        try:
            mujoco.mj_fwdPosition(p.model, p.data)
            frame = self._rig.render(p.data, p.ids.cameras["head"], rgb=False)
            out.update(self.visible_markers(frame))
        except Exception as exc:  # rendering must never break evaluation
            out["render_error"] = repr(exc)
        return out


@dataclass(frozen=True, eq=False)
class ViewTruth:
    """The ground truth at one captured view."""

    index: int
    """Position of the view among those the recorder received (0, 1, ...)."""
    view: View
    """The view as the robot returned it."""
    truth: dict[str, Any]
    """``cloth_vertices``, ``held_vertices`` and the markers of
    :meth:`GroundTruth.visible_markers` when the view was captured."""


class TruthRecorder:
    """Collects the ground truth of every view a :class:`~clothfold.sim.SimRobot` captures.

    Register it with ``robot.add_truth_observer(recorder)``; afterwards ``recorder[view]`` is the
    truth of ``view`` (a dict, see :class:`ViewTruth`) and iterating gives every
    :class:`ViewTruth` in capture order.
    """

    def __init__(self) -> None:
        self.records: list[ViewTruth] = []
        self._by_view: dict[int, ViewTruth] = {}

    def __call__(self, view: View, truth: dict[str, Any]) -> None:
        """Record the truth of ``view`` (the robot calls this)."""
        rec = ViewTruth(len(self.records), view, truth)
        self.records.append(rec)
        self._by_view[id(view)] = rec

    def __getitem__(self, view: View) -> dict[str, Any]:
        rec = self._by_view.get(id(view))
        if rec is None or rec.view is not view:
            raise KeyError("view: not captured while this recorder was registered")
        return rec.truth

    def __contains__(self, view: object) -> bool:
        rec = self._by_view.get(id(view))
        return rec is not None and rec.view is view

    def __iter__(self) -> Iterator[ViewTruth]:
        return iter(self.records)

    def __len__(self) -> int:
        return len(self.records)

    def clear(self) -> None:
        """Forget every recorded view."""
        self.records.clear()
        self._by_view.clear()
