"""Self-checks that need MuJoCo, run by ``clothfold doctor`` in a child process.

``python -m clothfold.sim.probe render`` renders a tiny model offscreen with the current
``MUJOCO_GL`` (:mod:`clothfold.sim` makes it ``egl`` when unset); ``python -m clothfold.sim.probe
states`` loads the packaged state library and checks that it was saved from this scene. Each prints
one JSON object (``{"ok": ..., ...}``) on standard output and exits with 0 when ``ok``, else 1. A GL
backend that crashes takes only the child down, never the doctor that started it.
"""

from __future__ import annotations

import json
import os
import sys
import traceback
from collections.abc import Callable, Sequence
from typing import Any

import mujoco
import numpy as np

from clothfold.errors import InvalidInputError

__all__ = ["PROBES", "main", "probe_rendering", "probe_state_library"]

_TINY_SCENE = """
<mujoco>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1"/>
    <camera name="probe" pos="0 0 1" xyaxes="1 0 0 0 1 0"/>
    <geom type="sphere" size="0.2" rgba="1 0 0 1"/>
  </worldbody>
</mujoco>
"""
"""A red sphere lit from above, filling the centre of the ``probe`` camera's view."""


def probe_rendering(width: int = 32, height: int = 32) -> dict[str, Any]:
    """Render :data:`_TINY_SCENE` offscreen and check that the centre pixel shows the red sphere.

    Parameters
    ----------
    width, height : int
        Frame size [px], at least 8.

    Returns
    -------
    dict
        ``ok`` (the frame has the sphere), ``mujoco_gl`` (the backend), ``mujoco`` (its version),
        ``size`` and, when not ok, ``error``.

    Raises
    ------
    InvalidInputError
        If ``width`` or ``height`` is not an integer >= 8.
    """
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 8:
            raise InvalidInputError(f"{name}: expected an integer >= 8, got {value!r}")
    out: dict[str, Any] = {
        "mujoco_gl": os.environ.get("MUJOCO_GL", ""),
        "mujoco": mujoco.__version__,
        "size": [int(width), int(height)],
    }
    model = mujoco.MjModel.from_xml_string(_TINY_SCENE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    renderer = mujoco.Renderer(model, height=int(height), width=int(width))
    try:
        renderer.update_scene(data, camera="probe")
        frame = np.asarray(renderer.render())
    finally:
        renderer.close()
    centre = frame[height // 2, width // 2].astype(int)
    ok = frame.shape == (height, width, 3) and centre[0] > 100 and centre[0] > 2 * centre[1]
    out["ok"] = bool(ok)
    if not ok:
        out["error"] = (
            f"the frame {frame.shape} does not show the red test sphere (centre pixel "
            f"{centre.tolist()}): the GL backend renders, but wrongly"
        )
    return out


def probe_state_library() -> dict[str, Any]:
    """Load every state of the packaged library and compare its scene fingerprint with this scene's.

    Returns
    -------
    dict
        ``ok``, ``states`` (how many loaded), ``directory`` and, when not ok, ``error`` (the
        states that failed to load or were saved from another scene).
    """
    from clothfold.sim.scenarios import library_index, library_states
    from clothfold.sim.scene import build_scene
    from clothfold.sim.state import SimState

    index = library_index()
    fingerprint = build_scene().fingerprint
    problems = []
    paths = library_states()
    loaded = 0
    for path in paths:
        try:
            state = SimState.load(path)
        except (InvalidInputError, OSError) as exc:
            problems.append(f"{path.name}: {exc}")
            continue
        if state.fingerprint != fingerprint:
            problems.append(f"{path.name}: saved from another scene ({state.fingerprint[:12]})")
        else:
            loaded += 1
    if index.get("fingerprint") != fingerprint:
        problems.append(f"index.json: another scene's fingerprint ({index.get('fingerprint')})")
    out: dict[str, Any] = {
        "ok": not problems and len(paths) > 0,
        "states": loaded,
        "listed": len(paths),
        "directory": index["directory"],
        "fingerprint": fingerprint[:12],
    }
    if not paths:
        out["error"] = f"no states listed in {index['directory']}/index.json"
    elif problems:
        out["error"] = "; ".join(problems)
    return out


PROBES: dict[str, Callable[[], dict[str, Any]]] = {
    "render": probe_rendering,
    "states": probe_state_library,
}
"""The probes by name (the command's argument)."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run one probe (``render`` or ``states``), print its JSON result; 0 when ok, else 1."""
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 1 or args[0] not in PROBES:
        raise InvalidInputError(f"argv: expected one of {sorted(PROBES)}, got {args}")
    try:
        result = PROBES[args[0]]()
    except Exception as exc:  # the doctor reports it; the traceback goes to stderr
        traceback.print_exc()
        result = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
    print(json.dumps(result, default=str), flush=True)
    return 0 if result.get("ok") else 1


if __name__ == "__main__":
    raise SystemExit(main())
