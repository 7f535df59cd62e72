"""Numbers of the algorithms calibrated on the simulator's cloth, and the estimator using them.

The pure algorithm modules default to the paper's models (:mod:`clothfold.estimation`: the
idealised hanging shirt); the simulated cloth bends and bunches more, and the simulator passes
these values in (:func:`marker_estimator`, used by :func:`clothfold.sim.run_episode`).
``docs/procedure.md`` says how they were measured. This module imports no MuJoCo itself.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from clothfold.errors import InvalidInputError
from clothfold.estimation import MarkerEstimator
from clothfold.garment import TshirtMesh
from clothfold.geodesic import mesh_geodesics

__all__ = [
    "SIM_SIGMA0",
    "SIM_SIGMA_SLOPE",
    "SIM_SHRINK",
    "SIM_STRETCH_TOLERANCE",
    "SIM_PAIR_MODEL",
    "marker_estimator",
]

SIM_SIGMA0 = 0.01
"""``sigma0`` [m] of the Sec. V likelihood on the simulated hanging shirt: the residual
``‖x_i − x_g‖ − d_geod`` has a standard deviation of about ``0.01 + 0.1 d``."""

SIM_SIGMA_SLOPE = 0.1
"""``sigma_slope`` [m/m] on the simulated hanging shirt (see :data:`SIM_SIGMA0`)."""

SIM_SHRINK = 0.0
"""``shrink``: mean relative shortening of the marker distance on the simulated hanging shirt.

The paper's model (the Euclidean distance equals the geodesic one): the simulated shirt hangs
straight and stretches a little under its weight, which the shortening of its folds about cancels
(measured on the loop's own scans, ``benchmarks/bench_estimation_states.py``)."""

SIM_STRETCH_TOLERANCE = 0.06
"""``stretch_tolerance`` [m] of the inextensibility check: the simulated fabric stretches (a few
per cent when hanging) and two markers' located positions are each off by about 1.5 cm, so two
consistent markers may be up to a few centimetres farther apart than their geodesic distance."""

SIM_PAIR_MODEL: dict[str, object] = {}
"""``pair_model`` of the two-gripper estimate (verification,
:func:`~clothfold.estimation.estimate_held_pair`); empty: that function's defaults."""


def marker_estimator(
    mesh: TshirtMesh, geodesics: NDArray[np.floating] | None = None
) -> MarkerEstimator:
    """The :class:`~clothfold.estimation.MarkerEstimator` of ``mesh``, simulator-calibrated.

    Its noise model is :data:`SIM_SIGMA0`, :data:`SIM_SIGMA_SLOPE`, :data:`SIM_SHRINK`, its
    inextensibility check :data:`SIM_STRETCH_TOLERANCE`; the other settings are the estimator's
    defaults.

    Parameters
    ----------
    mesh : TshirtMesh
    geodesics : (V, V) array, optional
        Geodesic table of ``mesh`` [m]; default :func:`~clothfold.geodesic.mesh_geodesics`.
    """
    if not isinstance(mesh, TshirtMesh):
        raise InvalidInputError(f"mesh: expected a TshirtMesh, got {type(mesh).__name__}")
    D = mesh_geodesics(mesh) if geodesics is None else np.asarray(geodesics)
    return MarkerEstimator(
        mesh,
        D,
        sigma0=SIM_SIGMA0,
        sigma_slope=SIM_SIGMA_SLOPE,
        shrink=SIM_SHRINK,
        stretch_tolerance=SIM_STRETCH_TOLERANCE,
        pair_model=SIM_PAIR_MODEL or None,
    )
