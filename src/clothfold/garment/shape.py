"""T-shirt sizes and the flat outline of a panel (paper Sec. IV-A, Fig. 2; an extension).

The paper measures its one shirt; clothfold derives the outline from an adult size chart. The
outline lies in the x–z plane of the mesh rest frame (``docs/conventions.md``): z up with the hem at
``z = 0``, the wearer's left at +x. It has 12 corners, counter-clockwise from the left hem corner;
the chains between consecutive corners are either seams (shared by the front and back panels) or
openings (neck, hem, cuffs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from clothfold._validation import check_choice, check_nonnegative
from clothfold.errors import InvalidInputError

__all__ = [
    "SIZE_CHART",
    "TSHIRT_SIZES",
    "DEFAULT_SIZE",
    "SHOULDER_GRASP_OFFSET",
    "OUTLINE_CHAINS",
    "TshirtDimensions",
    "check_size",
    "tshirt_dimensions",
    "outline_corners",
    "neck_curve",
    "panel_outline",
    "shoulder_points",
]

SIZE_CHART: dict[str, tuple[float, float, float]] = {
    "S": (0.457, 0.711, 0.419),
    "M": (0.508, 0.737, 0.457),
    "L": (0.559, 0.762, 0.495),
    "XL": (0.610, 0.787, 0.533),
}
"""Adult unisex T-shirt chart (Gildan classic fit, measured flat) [m]: chest width pit to pit,
body length from the shoulder high point to the hem, sleeve length from the centre-back neck to
the sleeve hem."""

TSHIRT_SIZES: tuple[str, ...] = tuple(SIZE_CHART)
"""The known sizes, smallest first."""

DEFAULT_SIZE = "M"
"""Size of the packaged default mesh."""

SHOULDER_GRASP_OFFSET = 0.04
"""Distance along the shoulder seam from the neck opening to the shoulder grasp point [m] (the
points "on the shoulder parts next to the collar" where the robot holds the shirt, Sec. VIII)."""


@dataclass(frozen=True, slots=True)
class TshirtDimensions:
    """Dimensions of the flat T-shirt outline [m] (extension: the paper gives none).

    The chart gives ``chest_width``, ``body_length`` and the centre-back sleeve length; the other
    dimensions are typical values for size M scaled by the chest width.
    """

    chest_width: float
    """Armpit to armpit, measured flat."""
    body_length: float
    """Shoulder high point (where the shoulder seam meets the neck) to hem."""
    sleeve_length: float
    """Along the sleeve top, from the shoulder seam to the cuff."""
    hem_width: float
    """Width of the body at the hem."""
    shoulder_width: float
    """Shoulder point to shoulder point (ends of the shoulder seams)."""
    shoulder_drop: float
    """How far the shoulder point lies below the shoulder high point."""
    neck_width: float
    """Shoulder high point to shoulder high point."""
    front_neck_drop: float
    """Depth of the front neckline below the shoulder high points."""
    back_neck_drop: float
    """Depth of the back neckline below the shoulder high points."""
    armhole_depth: float
    """Vertical distance from the shoulder point down to the armpit."""
    sleeve_opening: float
    """Width of the flat cuff."""
    sleeve_angle: float
    """Angle of the sleeve top below the horizontal [rad]."""


def check_size(size: Any) -> str:
    """``size`` if it is one of :data:`TSHIRT_SIZES`, else :class:`InvalidInputError`."""
    if not isinstance(size, str):
        raise InvalidInputError(
            f"size: expected one of {list(TSHIRT_SIZES)}, got {type(size).__name__} {size!r}"
        )
    return check_choice(size, "size", TSHIRT_SIZES)


def _check_dims(dims: Any) -> TshirtDimensions:
    if not isinstance(dims, TshirtDimensions):
        raise InvalidInputError(f"dims: expected a TshirtDimensions, got {type(dims).__name__}")
    return dims


def _check_side(side: Any) -> int:
    if isinstance(side, bool) or side not in (0, 1):
        raise InvalidInputError(f"side: expected 0 (front) or 1 (back), got {side!r}")
    return int(side)


def tshirt_dimensions(size: str = DEFAULT_SIZE) -> TshirtDimensions:
    """The outline dimensions of a T-shirt size.

    Parameters
    ----------
    size : {"S", "M", "L", "XL"}
        Size from :data:`SIZE_CHART`.

    Returns
    -------
    TshirtDimensions
        Chest width and body length from the chart; the sleeve length from the shoulder seam is the
        chart's centre-back sleeve length minus the path from the centre-back neck along the back
        neckline and the shoulder seam; everything else is scaled from size M by chest width.
    """
    check_size(size)
    chest, length, sleeve_cb = SIZE_CHART[size]
    k = chest / SIZE_CHART["M"][0]
    neck_w, back_drop = 0.17 * k, 0.02 * k
    shoulder_w, shoulder_drop = 0.46 * k, 0.04 * k
    # Centre-back neck -> shoulder high point (quarter ellipse) -> shoulder point (straight).
    t = np.linspace(0.0, 0.5 * math.pi, 257)
    arc = np.stack([0.5 * neck_w * np.sin(t), -back_drop * np.cos(t)], axis=1)
    neck_path = float(np.sum(np.linalg.norm(np.diff(arc, axis=0), axis=1)))
    seam = math.hypot(0.5 * (shoulder_w - neck_w), shoulder_drop)
    return TshirtDimensions(
        chest_width=chest,
        body_length=length,
        sleeve_length=sleeve_cb - neck_path - seam,
        hem_width=chest,
        shoulder_width=shoulder_w,
        shoulder_drop=shoulder_drop,
        neck_width=neck_w,
        front_neck_drop=0.08 * k,
        back_neck_drop=back_drop,
        armhole_depth=0.21 * k,
        sleeve_opening=0.17 * k,
        sleeve_angle=math.radians(20.0),
    )


def neck_curve(dims: TshirtDimensions, drop: float, n: int = 257) -> NDArray[np.float64]:
    """Dense neckline from the left shoulder high point (+x) to the right one (−x).

    Parameters
    ----------
    dims : TshirtDimensions
        The outline.
    drop : float
        Depth of the neckline below the shoulder high points [m] (half ellipse).
    n : int, optional
        Number of points, both ends included.

    Returns
    -------
    (n, 2) float64
        Points (x, z) [m]; the ends are exactly the shoulder high points.
    """
    _check_dims(dims)
    check_nonnegative(drop, "drop")
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise InvalidInputError(f"n: expected an integer >= 2, got {n!r}")
    a, top = 0.5 * dims.neck_width, dims.body_length
    t = np.linspace(0.5 * math.pi, -0.5 * math.pi, n)
    pts = np.column_stack([a * np.sin(t), top - drop * np.cos(t)])
    pts[0] = (a, top)
    pts[-1] = (-a, top)
    return pts


def outline_corners(dims: TshirtDimensions) -> NDArray[np.float64]:
    """The 12 outline corners (x, z) [m], counter-clockwise from the left hem corner (+x).

    Left half: hem corner, armpit, cuff bottom, cuff top, shoulder point, shoulder high point;
    the right half mirrors it in x. Returns a (12, 2) float64 array.
    """
    _check_dims(dims)
    hw, cw = 0.5 * dims.hem_width, 0.5 * dims.chest_width
    top = dims.body_length
    sx, sz = 0.5 * dims.shoulder_width, top - dims.shoulder_drop
    ca, sa = math.cos(dims.sleeve_angle), math.sin(dims.sleeve_angle)
    cuff_top = (sx + dims.sleeve_length * ca, sz - dims.sleeve_length * sa)
    cuff_bot = (cuff_top[0] - dims.sleeve_opening * sa, cuff_top[1] - dims.sleeve_opening * ca)
    pit = (cw, sz - dims.armhole_depth)
    left = [(hw, 0.0), pit, cuff_bot, cuff_top, (sx, sz), (0.5 * dims.neck_width, top)]
    right = [(-x, z) for x, z in reversed(left)]
    return np.array(left + right, dtype=np.float64)


OUTLINE_CHAINS: tuple[tuple[str, str], ...] = (
    ("left_side", "seam"),
    ("left_underarm", "seam"),
    ("left_cuff", "left_sleeve"),
    ("left_sleeve_top", "seam"),
    ("left_shoulder", "seam"),
    ("neck", "neck"),
    ("right_shoulder", "seam"),
    ("right_sleeve_top", "seam"),
    ("right_cuff", "right_sleeve"),
    ("right_underarm", "seam"),
    ("right_side", "seam"),
    ("hem", "hem"),
)
"""``(name, kind)`` of the chain from corner i to corner i + 1 of :func:`outline_corners`,
counter-clockwise; ``kind`` is ``"seam"`` (points shared by both panels) or the name of the
opening the chain borders (points of one panel only)."""


def panel_outline(dims: TshirtDimensions, side: int) -> NDArray[np.float64]:
    """The exact outline (M, 2) of the front (``side`` 0) or back (1) panel [m].

    Counter-clockwise (x, z) points: the corners of :func:`outline_corners` with the dense
    neckline of :func:`neck_curve` (the front one is deeper) between the shoulder high points.
    """
    _check_dims(dims)
    _check_side(side)
    corners = outline_corners(dims)
    neck = neck_curve(dims, dims.front_neck_drop if side == 0 else dims.back_neck_drop)
    return np.vstack([corners[:6], neck[1:-1], corners[6:]])


def shoulder_points(dims: TshirtDimensions) -> NDArray[np.float64]:
    """(2, 2) the (left, right) shoulder grasp points (x, z).

    On each shoulder seam, :data:`SHOULDER_GRASP_OFFSET` from the neck opening [m].
    """
    _check_dims(dims)
    c = outline_corners(dims)
    pts = []
    for neck, shoulder in ((5, 4), (6, 7)):
        d = c[shoulder] - c[neck]
        pts.append(c[neck] + SHOULDER_GRASP_OFFSET * d / np.linalg.norm(d))
    return np.array(pts)
