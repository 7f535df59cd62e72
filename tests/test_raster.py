"""The union fill used by the fold check and the fold detector's marker suppression."""

import cv2
import numpy as np

from clothfold._raster import fill_union


def test_overlapping_polygons_fill_their_union():
    a = np.array([[10, 10], [90, 10], [10, 90]], np.int32)
    b = np.array([[10, 10], [90, 10], [90, 90]], np.int32)
    sep = np.zeros((100, 100), np.uint8)
    cv2.fillConvexPoly(sep, a, 1)
    cv2.fillConvexPoly(sep, b, 1)
    got = fill_union(np.zeros((100, 100), np.uint8), [a, b])
    np.testing.assert_array_equal(got, sep)
    # OpenCV's one-call fillPoly leaves the overlap empty (the reason for fill_union)
    even_odd = np.zeros((100, 100), np.uint8)
    cv2.fillPoly(even_odd, [a, b], 1)
    assert even_odd.sum() < got.sum()
    # the same polygon twice is still filled
    twice = fill_union(np.zeros((100, 100), np.uint8), [a, a])
    np.testing.assert_array_equal(twice, fill_union(np.zeros((100, 100), np.uint8), [a]))


def test_quads_and_value():
    q = np.array([[5, 5], [40, 5], [40, 30], [5, 30]], np.int32)
    m = fill_union(np.zeros((50, 50), np.uint8), [q], 255)
    assert m[6:30, 6:40].min() == 255 and m[31:, :].max() == 0
