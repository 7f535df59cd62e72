from __future__ import annotations

import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.perception import (
    FoldLine2D,
    depth_to_points,
    detect_fold_lines,
    detect_markers,
    fit_plane_ransac,
    fold_ridge_response,
    lift_fold_lines,
    perpendiculars,
    segment_by_fold_lines,
)
from clothfold.perception.synthetic import (
    accordion_curtain,
    look_at,
    render_accordion,
    synthetic_cloth_image,
)


def _errors(line, angle_deg, offset, shape=(480, 640)):
    """Angle error [deg] and the larger endpoint offset error [px] against the true line."""
    h, w = shape
    c = np.array([(w - 1) / 2, (h - 1) / 2])
    a = np.deg2rad(angle_deg)
    n = np.array([-np.sin(a), np.cos(a)])
    da = abs((np.degrees(line.angle) - angle_deg + 90) % 180 - 90)
    do = max(abs(n @ (line.p0 - c) - offset), abs(n @ (line.p1 - c) - offset))
    return da, do


CASES = [(30, 20), (75, 55), (120, 0), (160, -40), (5, -70), (100, 80)]


@pytest.mark.parametrize(("angle", "offset"), CASES)
def test_fold_line_found_with_marker_corners(angle, offset):
    s = synthetic_cloth_image(folds=[(angle, offset)], rng=0)
    det = detect_markers(s.image)
    lines = detect_fold_lines(s.image, mask=s.mask, marker_corners=det.corners)
    assert len(lines) >= 1
    for line in lines:  # the fold, and nothing else
        da, do = _errors(line, angle, offset)
        assert da < 3.0 and do < 5.0, (da, do)
    assert lines[0].support > 200


@pytest.mark.parametrize(("angle", "offset"), CASES)
def test_fold_line_found_with_the_papers_marker_gap_filter(angle, offset):
    s = synthetic_cloth_image(folds=[(angle, offset)], rng=1)
    lines = detect_fold_lines(s.image, mask=s.mask, marker_spacing=s.marker_spacing)
    assert len(lines) >= 1
    for line in lines:
        da, do = _errors(line, angle, offset)
        assert da < 3.0 and do < 5.0, (da, do)


def test_two_folds_are_both_found():
    folds = [(20, -60), (110, 40)]
    s = synthetic_cloth_image(folds=folds, rng=2)
    lines = detect_fold_lines(s.image, mask=s.mask, marker_corners=detect_markers(s.image).corners)
    assert len(lines) == 2
    matched = sorted(min(range(2), key=lambda k: _errors(ln, *folds[k])[0]) for ln in lines)
    assert matched == [0, 1]
    for ln in lines:
        k = min(range(2), key=lambda k: _errors(ln, *folds[k])[0])
        da, do = _errors(ln, *folds[k])
        assert da < 3.0 and do < 5.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_markers_without_fold_give_no_line(seed):
    s = synthetic_cloth_image(rng=seed, marker_rotation=10.0 * seed)
    det = detect_markers(s.image)
    assert detect_fold_lines(s.image, mask=s.mask, marker_corners=det.corners) == []
    assert detect_fold_lines(s.image, mask=s.mask, marker_spacing=s.marker_spacing) == []


def test_marker_gap_filter_is_what_removes_the_marker_rows():
    s = synthetic_cloth_image(rng=0)
    raw = detect_fold_lines(s.image, mask=s.mask)  # no marker information at all
    assert len(raw) >= 1  # rows / columns of marker edges look like lines ...
    angles = np.degrees([ln.angle for ln in raw])
    assert np.all(np.minimum(angles % 90, 90 - angles % 90) < 1.0)  # ... along the marker grid
    assert detect_fold_lines(s.image, mask=s.mask, marker_spacing=s.marker_spacing) == []


def test_silhouette_is_not_a_fold_and_empty_mask():
    s = synthetic_cloth_image(rng=3, marker_ids=[])
    assert detect_fold_lines(s.image, mask=s.mask) == []
    assert detect_fold_lines(s.image, mask=np.zeros_like(s.mask)) == []
    assert detect_fold_lines(np.full((64, 64), 200, np.uint8)) == []


def test_ridge_filter_prefers_lines_to_step_edges():
    img = np.full((60, 120), 200, np.uint8)
    img[:, 60:] = 100  # a step edge of 100 grey levels
    img[:, 20] = 160  # a one-pixel dark line of 40 grey levels
    r, _ = fold_ridge_response(img, sigma=1.5)
    assert r[30, 18:23].max() > 8.0
    assert r[30, 50:70].max() < 0.1 * r[30, 18:23].max()


def test_fold_line_2d_geometry():
    ln = FoldLine2D(np.array([0.0, 0.0]), np.array([10.0, 10.0]), 1.0, 14.0)
    assert np.isclose(ln.angle, np.pi / 4) and np.isclose(ln.length, np.sqrt(200))
    np.testing.assert_allclose(ln.distance([[0, 10], [20, 20]]), [np.sqrt(50), np.sqrt(200)])


def test_detect_fold_lines_errors():
    img = np.full((64, 64), 200, np.uint8)
    with pytest.raises(InvalidInputError, match="image: expected dtype uint8"):
        detect_fold_lines(img.astype(float))
    with pytest.raises(InvalidInputError, match=r"mask: expected shape \(64, 64\), got \(3, 3\)"):
        detect_fold_lines(img, mask=np.ones((3, 3), bool))
    with pytest.raises(InvalidInputError, match=r"marker_corners: expected shape \(K, 4, 2\)"):
        detect_fold_lines(img, marker_corners=np.zeros((2, 4)))
    with pytest.raises(InvalidInputError, match="marker_corners: contains 8 NaN"):
        detect_fold_lines(img, marker_corners=np.full((1, 4, 2), np.nan))
    with pytest.raises(InvalidInputError, match="sigma"):
        detect_fold_lines(img, sigma=0)
    with pytest.raises(InvalidInputError, match="marker_spacing"):
        detect_fold_lines(img, marker_spacing=-3)
    assert detect_fold_lines(img, marker_corners=np.zeros((0, 4, 2))) == []


# ----------------------------------------------------------------------------------------------
# RANSAC planes
# ----------------------------------------------------------------------------------------------


def _plane_with_outliers(seed, n=1400, outlier_fraction=0.3):
    rng = np.random.default_rng(seed)
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    u = np.cross(normal, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    n_out = int(outlier_fraction * n)
    st = rng.uniform(-0.15, 0.15, (n - n_out, 2))
    inl = st[:, :1] * u + st[:, 1:] * v + rng.normal(0, 0.001, (n - n_out, 1)) * normal
    out = rng.uniform(-0.15, 0.15, (n_out, 3))
    P = np.vstack([inl, out]) + np.array([0.3, -0.2, 1.1])
    truth = np.r_[np.ones(n - n_out, bool), np.zeros(n_out, bool)]
    return P, normal, truth


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_ransac_recovers_the_plane_with_30_percent_outliers(seed):
    P, normal, truth = _plane_with_outliers(seed)
    fit = fit_plane_ransac(P, threshold=0.004, n_hypotheses=200, rng=seed)
    angle = np.degrees(np.arccos(min(1.0, abs(fit.normal @ normal))))
    assert angle < 2.0
    assert fit.inliers[truth].mean() > 0.97
    assert fit.inliers[~truth].mean() < 0.1
    assert abs((fit.point - P[truth].mean(axis=0)) @ normal) < 0.002
    assert fit.rms < 0.002


def test_ransac_same_seed_same_result_and_errors():
    P, _, _ = _plane_with_outliers(7)
    a = fit_plane_ransac(P, threshold=0.004, rng=11)
    b = fit_plane_ransac(P, threshold=0.004, rng=11)
    np.testing.assert_array_equal(a.normal, b.normal)
    np.testing.assert_array_equal(a.inliers, b.inliers)
    with pytest.raises(InvalidInputError, match="at least 3 row"):
        fit_plane_ransac(P[:2])
    with pytest.raises(InvalidInputError, match="collinear"):
        fit_plane_ransac(np.outer(np.arange(10.0), [1, 2, 3]))
    with pytest.raises(InvalidInputError, match="threshold"):
        fit_plane_ransac(P, threshold=0)
    with pytest.raises(InvalidInputError, match="rng"):
        fit_plane_ransac(P, rng="seed")


# ----------------------------------------------------------------------------------------------
# 2D -> 3D and segmentation on a rendered accordion curtain (Fig. 3)
# ----------------------------------------------------------------------------------------------


def _view_points(view):
    return depth_to_points(
        view.depth, view.intrinsics, mask=view.mask, camera_pose=view.camera_pose
    )


@pytest.fixture(scope="module")
def curtain_view():
    cur = accordion_curtain(5, marker_ids=[3, 4, 5, 6, 7])
    view = render_accordion(cur, look_at([0.15, -1.0, 1.05], [0.0, 0.05, 0.95]), rng=0)
    return cur, view


def test_lift_fold_lines_onto_tangent_planes(curtain_view):
    cur, view = curtain_view
    det = detect_markers(view.rgb)
    lines2d = detect_fold_lines(view.rgb, mask=view.mask, marker_corners=det.corners)
    assert len(lines2d) == 4  # the four folds of the five panels
    points = _view_points(view)
    lines3d = lift_fold_lines(lines2d, points, view, rng=0)
    assert len(lines3d) == 4
    found = set()
    for ln in lines3d:
        r = perpendiculars(np.stack([ln.a, ln.end]), cur.fold_lines)
        dist = np.linalg.norm(r, axis=2).max(axis=0)
        j = int(np.argmin(dist))
        found.add(j)
        assert dist[j] < 0.01  # both lifted endpoints within 1 cm of the true fold
        assert np.degrees(np.arccos(abs(ln.b @ cur.fold_lines[j, 1]))) < 2.0
        np.testing.assert_allclose(np.linalg.norm(ln.b), 1.0)
        assert abs(ln.plane_normal @ [0, 0, 1.0]) < 0.05  # the panels are vertical
        assert ln.plane_normal @ (view.camera_pose[:3, 3] - ln.plane_point) > 0
        assert len(ln.inliers) >= 20
    assert found == {0, 1, 2, 3}
    # the same lines, with a tuple camera and the same seed, give the same result
    again = lift_fold_lines(lines2d, points, (view.intrinsics, view.camera_pose), rng=0)
    np.testing.assert_array_equal(again[0].a, lines3d[0].a)


def test_detected_lines_segment_the_grasped_panel(curtain_view):
    cur, view = curtain_view
    det = detect_markers(view.rgb)
    lines2d = detect_fold_lines(view.rgb, mask=view.mask, marker_corners=det.corners)
    points = _view_points(view)
    lines3d = lift_fold_lines(lines2d, points, view, rng=0)
    panel = view.truth["panel"][view.mask]
    pg = cur.panel_point(2, 0.5, 0.4)
    keep = segment_by_fold_lines(points, pg, lines3d, radius=None)
    assert keep[panel == 2].mean() > 0.95
    assert keep[panel != 2].mean() < 0.02


def test_lift_errors_and_empty_inputs(curtain_view):
    _, view = curtain_view
    pts = np.zeros((10, 3))
    ln = FoldLine2D(np.array([10.0, 10.0]), np.array([100.0, 10.0]), 1.0, 90.0)
    with pytest.raises(InvalidInputError, match="camera: expected a View-like object"):
        lift_fold_lines([ln], pts, object())
    with pytest.raises(InvalidInputError, match=r"lines2d\[0\]: expected a FoldLine2D"):
        lift_fold_lines([object()], pts, view)
    with pytest.raises(InvalidInputError, match=r"points: expected shape \(N, 3\)"):
        lift_fold_lines([ln], np.zeros((10, 2)), view)
    assert lift_fold_lines([], pts, view) == []
    assert lift_fold_lines([ln], np.zeros((0, 3)), view) == []  # nothing to fit: no line


def test_max_lines_and_parameter_errors():
    s = synthetic_cloth_image(folds=[(20, -60), (110, 40)], rng=2)
    det = detect_markers(s.image)
    one = detect_fold_lines(s.image, mask=s.mask, marker_corners=det.corners, max_lines=1)
    both = detect_fold_lines(s.image, mask=s.mask, marker_corners=det.corners)
    assert len(one) == 1 and np.allclose(one[0].p0, both[0].p0)
    assert both[0].strength >= both[1].strength
    for kw in ({"max_lines": 0}, {"max_lines": "2"}, {"hough_threshold": 0}, {"max_gap": -1}):
        with pytest.raises(InvalidInputError, match=next(iter(kw))):
            detect_fold_lines(s.image, **kw)


def test_ray_filter_keeps_folds_running_from_the_gripper():
    # the paper keeps "folds that run in a ray within a certain offset from the gripper"
    folds = [(90, 0), (20, 120)]  # a vertical fold below the gripper, and another one
    s = synthetic_cloth_image(folds=folds, rng=4)
    det = detect_markers(s.image)
    gripper = np.array([319.5, 0.0])  # top centre of the image, on the vertical fold's ray
    both = detect_fold_lines(s.image, mask=s.mask, marker_corners=det.corners)
    assert len(both) == 2
    near = detect_fold_lines(
        s.image, mask=s.mask, marker_corners=det.corners, ray_origin=gripper, max_ray_offset=20
    )
    assert len(near) == 1 and _errors(near[0], 90, 0)[0] < 3.0
    with pytest.raises(InvalidInputError, match="both or neither"):
        detect_fold_lines(s.image, ray_origin=gripper)


# --- issue 18: (H, W, 1) images, image size guard ------------------------------------------------


def test_single_channel_image_with_a_channel_axis_is_grey():
    s = synthetic_cloth_image(folds=[(30, 20)], rng=0)
    grey = s.image.mean(axis=2).round().astype(np.uint8)
    a = detect_fold_lines(grey, mask=s.mask, marker_spacing=s.marker_spacing)
    b = detect_fold_lines(grey[:, :, None], mask=s.mask, marker_spacing=s.marker_spacing)
    assert len(a) >= 1 and len(b) == len(a)
    np.testing.assert_allclose(b[0].p0, a[0].p0, atol=1e-3)
    r1, n1 = fold_ridge_response(grey)
    r2, n2 = fold_ridge_response(grey[:, :, None])
    # not bit-identical: OpenCV's first filter call in a process can differ in the last float32 bit
    np.testing.assert_allclose(r1, r2, atol=1e-4)
    np.testing.assert_allclose(n1, n2, atol=1e-4)


def test_detect_fold_lines_refuses_images_above_the_size_limit():
    from clothfold.perception.folds import MAX_FOLD_IMAGE_PIXELS

    huge = np.broadcast_to(np.uint8(128), (6000, 6000))  # no memory, and refused before any work
    with pytest.raises(InvalidInputError, match=r"image: expected at most .* pixels.*6000 x 6000"):
        detect_fold_lines(huge)
    side = int(np.sqrt(MAX_FOLD_IMAGE_PIXELS))
    with pytest.raises(InvalidInputError, match="image: expected at most"):
        detect_fold_lines(np.broadcast_to(np.uint8(0), (side + 1, side)))
    assert detect_fold_lines(np.zeros((side, side), np.uint8)) == []  # at the limit: accepted
