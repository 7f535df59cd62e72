"""clothfold: bimanual robotic T-shirt folding after Bersch, Pitzer & Kammel (IROS 2011).

The top level exposes the pure algorithms (numpy in, numpy / dataclasses out). The MuJoCo
simulator lives in :mod:`clothfold.sim` and is imported explicitly; importing :mod:`clothfold`
never imports :mod:`mujoco`.
"""

from __future__ import annotations

from .errors import ClothfoldError, InvalidInputError, SimulationError

__version__ = "0.1.0"

__all__ = [
    "__version__",
    "ClothfoldError",
    "InvalidInputError",
    "SimulationError",
]
