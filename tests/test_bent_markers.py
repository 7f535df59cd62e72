"""Markers bent on cloth, decoded on the curved outline of their square (bent_markers)."""

import cv2
import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.perception import detect_markers
from clothfold.perception.bent_markers import decode_bent_marker, find_bent_markers
from clothfold.perception.markers import _quad_centres

DICT = "DICT_4X4_250"


def _dictionary():
    return cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_250)


def _bits(marker_id):
    """(6, 6) 0/1 cells of a marker (border included)."""
    return cv2.aruco.generateImageMarker(_dictionary(), marker_id, 6) // 255


def _render(markers, shape=(240, 320), supersample=4):
    """Grey image of markers drawn cell by cell through ``warp(u, v) -> (x, y)`` maps.

    ``markers``: (id, warp) pairs, ``u``, ``v`` in [0, 1] across the printed square (``u`` along
    its top edge). Each cell is the quadrilateral of its warped corners, filled at
    ``supersample`` times the resolution and averaged down (antialiased edges). A white quiet zone
    of one cell surrounds each marker on a light grey cloth. Returns the image and each
    marker's true corners (top-left, top-right, bottom-right, bottom-left of the printed square).
    """
    H, W = shape
    s = supersample
    img = np.full((H * s, W * s), 170, np.uint8)
    truth = []
    for marker_id, warp in markers:
        bits = _bits(marker_id)
        n = 8  # quiet zone, 6 cells, quiet zone
        grid = np.array(
            [[warp((j - 1) / 6.0, (i - 1) / 6.0) for j in range(n + 1)] for i in range(n + 1)]
        )
        for i in range(n):
            for j in range(n):
                inside = 1 <= i <= 6 and 1 <= j <= 6
                colour = 255 if not inside else 255 * int(bits[i - 1, j - 1])
                q = np.array([grid[i, j], grid[i, j + 1], grid[i + 1, j + 1], grid[i + 1, j]])
                cv2.fillConvexPoly(img, np.round(q * s).astype(np.int32), int(colour))
        truth.append(np.array([warp(0, 0), warp(1, 0), warp(1, 1), warp(0, 1)]))
    img = cv2.resize(img, (W, H), interpolation=cv2.INTER_AREA)
    return img, truth


def _flat(x0, y0, side, angle=0.0):
    c, s = np.cos(angle), np.sin(angle)

    def warp(u, v):
        p = np.array([u - 0.5, v - 0.5]) * side
        return np.array([x0 + c * p[0] - s * p[1], y0 + s * p[0] + c * p[1]])

    return warp


def _folded(x0, y0, side):
    """A marker across a fold at u = 1/2: the right half turned away (foreshortened, sheared)
    and the whole square bowed, as a marker lies over a fold of a hanging shirt."""

    def warp(u, v):
        if u <= 0.5:
            x = x0 + side * u
            y = y0 + side * v
        else:
            x = x0 + side * 0.5 + 0.75 * side * (u - 0.5)
            y = y0 + side * v + 0.6 * side * (u - 0.5) * (v - 0.5) - 0.25 * side * (u - 0.5)
        return np.array([x, y + 0.1 * side * np.sin(np.pi * u)])

    return warp


def test_a_folded_marker_that_aruco_misses_is_read_with_its_id_and_corners():
    img, (truth,) = _render([(37, _folded(90.0, 60.0, 110.0))])
    plain = detect_markers(img, dictionary=DICT)
    assert 37 not in plain.ids  # the homography of its corners reads the wrong cells
    det = detect_markers(img, dictionary=DICT, bent=True)
    assert list(det.ids) == [37]
    # corners in OpenCV order, on the printed square's outline (blurred by one pixel)
    assert np.abs(det.corners[0] - truth).max() < 3.0
    # the centre is the patch's, not the diagonals' (the fold moves the true centre)
    true_centre = _folded(90.0, 60.0, 110.0)(0.5, 0.5)
    diagonals = _quad_centres(truth[None])[0]
    assert np.linalg.norm(diagonals - true_centre) > 20.0
    assert np.linalg.norm(det.centres[0] - true_centre) < 0.05 * 110.0


@pytest.mark.parametrize("angle", [0.0, 0.6, 1.9, -2.8])
def test_flat_markers_read_like_aruco_in_every_rotation(angle):
    img, (truth,) = _render([(11, _flat(160.0, 120.0, 90.0, angle))])
    aruco = detect_markers(img, dictionary=DICT)
    ids, corners, centres = find_bent_markers(img, _dictionary())
    assert list(ids) == [11] == list(aruco.ids)
    # the same corner order as ArUco's (the marker's top-left first), close to the truth
    assert np.abs(corners[0] - aruco.corners[0]).max() < 2.0
    assert np.abs(corners[0] - truth).max() < 2.5
    assert np.linalg.norm(centres[0] - aruco.centres[0]) < 1.0


def test_known_ids_and_exclude_select_the_blobs_that_are_read():
    img, truths = _render(
        [(5, _folded(20.0, 40.0, 80.0)), (60, _folded(170.0, 60.0, 100.0))], shape=(240, 320)
    )
    ids, _, _ = find_bent_markers(img, _dictionary())
    assert list(ids) == [5, 60]
    ids, _, _ = find_bent_markers(img, _dictionary(), known_ids=[60, 61])
    assert list(ids) == [60]
    # a pixel inside marker 5 (an ArUco detection there, say) skips its blob
    inside = truths[0].mean(axis=0)
    ids, _, _ = find_bent_markers(img, _dictionary(), exclude=[inside])
    assert list(ids) == [60]
    # detect_markers passes its own detections and known ids on
    det = detect_markers(img, dictionary=DICT, known_ids=[5], bent=True)
    assert list(det.ids) == [5]


def test_cloth_without_markers_gives_nothing():
    rng = np.random.default_rng(0)
    img = np.clip(170 + 25 * rng.standard_normal((240, 320)), 0, 255).astype(np.uint8)
    img = cv2.GaussianBlur(img, (0, 0), 2.0)
    cv2.rectangle(img, (100, 80), (180, 160), 20, -1)  # a dark square: a border, no bits
    ids, corners, centres = find_bent_markers(img, _dictionary())
    assert ids.shape == (0,) and corners.shape == (0, 4, 2) and centres.shape == (0, 2)


def test_decode_bent_marker_reads_one_outline_in_either_direction():
    img, (truth,) = _render([(42, _folded(90.0, 60.0, 110.0))])
    binary = cv2.adaptiveThreshold(
        img, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV, 13, 7
    )
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    outline = max(contours, key=cv2.contourArea).reshape(-1, 2).astype(float)
    for c in (outline, outline[::-1]):
        got = decode_bent_marker(img, c, _dictionary())
        assert got is not None
        marker_id, corners, _ = got
        assert marker_id == 42
        assert np.abs(corners - truth).max() < 3.0
    assert decode_bent_marker(img, outline[::7][:8] * 0.2, _dictionary()) is None


def test_bad_inputs_name_the_argument():
    img = np.zeros((40, 40), np.uint8)
    with pytest.raises(InvalidInputError, match="dictionary"):
        find_bent_markers(img, "DICT_4X4_250")
    with pytest.raises(InvalidInputError, match="dictionary"):
        find_bent_markers(img, cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_5X5_50))
    with pytest.raises(InvalidInputError, match="exclude"):
        find_bent_markers(img, _dictionary(), exclude=[1.0, 2.0, 3.0])
    with pytest.raises(InvalidInputError, match="threshold_windows"):
        find_bent_markers(img, _dictionary(), threshold_windows=())
    with pytest.raises(InvalidInputError, match="min_solidity"):
        find_bent_markers(img, _dictionary(), min_solidity=1.5)
    with pytest.raises(InvalidInputError, match="correction_rate"):
        find_bent_markers(img, _dictionary(), correction_rate=-0.1)
    with pytest.raises(InvalidInputError, match="max_border_errors"):
        find_bent_markers(img, _dictionary(), max_border_errors=-1)
    with pytest.raises(InvalidInputError, match="contour"):
        decode_bent_marker(img, np.zeros((3, 2)), _dictionary())
    with pytest.raises(InvalidInputError, match="grey"):
        decode_bent_marker(np.zeros((40, 40, 3), np.uint8), np.zeros((10, 2)), _dictionary())
    with pytest.raises(InvalidInputError, match="bent"):
        detect_markers(img, bent="yes")
