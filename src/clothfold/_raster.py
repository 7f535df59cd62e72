"""Filling polygons into a mask as their union (OpenCV's ``fillPoly`` is even-odd across a list).

``cv2.fillPoly(mask, [a, b], 1)`` fills the polygons with one scanline pass over all their
edges, so where two of them overlap the overlap is left empty (the even-odd rule). A folded
shirt is overlapping triangles everywhere, adjacent marker quads grown by a margin overlap at
their borders: both want the union, which one ``fillConvexPoly`` (or ``fillPoly``) per polygon
gives.
"""

from __future__ import annotations

from collections.abc import Iterable

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = ["fill_union"]


def fill_union(
    mask: NDArray[np.uint8], polygons: Iterable[NDArray[np.int32]], value: int = 1
) -> NDArray[np.uint8]:
    """Fill the union of ``polygons`` (each (K, 2) int32 pixel corners) into ``mask`` in place.

    Convex polygons (triangles, quads) are filled with ``cv2.fillConvexPoly``, others with
    ``cv2.fillPoly`` one at a time. Returns ``mask``.
    """
    for poly in polygons:
        p = np.ascontiguousarray(poly, dtype=np.int32).reshape(-1, 2)
        if len(p) <= 3:
            cv2.fillConvexPoly(mask, p, value)
        else:
            cv2.fillPoly(mask, [p], value)
    return mask
