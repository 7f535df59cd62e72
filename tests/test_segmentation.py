from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from clothfold import transforms as tf
from clothfold.errors import InvalidInputError
from clothfold.perception import perpendiculars, segment_by_fold_lines, select_cut_lines
from clothfold.perception.synthetic import accordion_curtain


def _curtain_points(n_panels=5, panel_angle=30.0, n=600, seed=0):
    cur = accordion_curtain(n_panels, panel_angle=panel_angle)
    pts, lab = cur.sample(n, rng=seed)
    return cur, pts, lab


@pytest.mark.parametrize("panel", [1, 2, 3])
@pytest.mark.parametrize("panel_angle", [25.0, 35.0])
def test_accordion_keeps_grasped_panel_between_its_folds(panel, panel_angle):
    cur, pts, lab = _curtain_points(panel_angle=panel_angle)
    pg = cur.panel_point(panel, s=0.4, h=0.5)
    keep = segment_by_fold_lines(pts, pg, cur.fold_lines, radius=None)
    # points strictly inside panels (away from the fold lines, where the label is ambiguous)
    s = np.empty(len(pts))
    for j in range(cur.n_panels):
        on = lab == j
        e = cur.vertices[j + 1] - cur.vertices[j]
        s[on] = (pts[on, :2] - cur.vertices[j]) @ e / (e @ e)
    inner = (s > 0.02) & (s < 0.98)
    assert keep[inner & (lab == panel)].all()
    assert not keep[inner & (lab != panel)].any()
    k, m = select_cut_lines(pg, cur.fold_lines)
    assert {k, m} == {panel - 1, panel}  # the folds on both sides of the panel


def test_edge_panel_has_one_cut_only():
    cur, pts, lab = _curtain_points()
    pg = cur.panel_point(0, s=0.5)
    k, m = select_cut_lines(pg, cur.fold_lines)
    assert (k, m) == (0, -1)
    keep = segment_by_fold_lines(pts, pg, cur.fold_lines, radius=None)
    assert keep[lab == 0].mean() > 0.97
    assert keep[lab >= 1].mean() < 0.03


def test_radius_limits_the_part_and_no_lines_keeps_the_ball():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 1, (2000, 3))
    pg = np.array([0.1, 0.0, 0.0])
    keep = segment_by_fold_lines(pts, pg, np.zeros((0, 2, 3)), radius=0.5)
    np.testing.assert_array_equal(keep, np.linalg.norm(pts - pg, axis=1) <= 0.5)
    assert segment_by_fold_lines(pts, pg, [], radius=None).all()


def test_perpendicular_formula_known_answer():
    lines = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 2.0]]])  # the z axis, non-unit direction
    r = perpendiculars([[1.0, 2.0, 5.0]], lines)
    np.testing.assert_allclose(r[0, 0], [-1.0, -2.0, 0.0])


def test_invariant_to_direction_scale_sign_and_rigid_motion():
    cur, pts, _ = _curtain_points(seed=3)
    pg = cur.panel_point(2, s=0.6)
    lines = cur.fold_lines.copy()
    base = segment_by_fold_lines(pts, pg, lines, radius=0.25)
    flipped = lines.copy()
    flipped[:, 1] *= -3.7
    flipped[:, 0] += 0.2 * lines[:, 1]  # another point on the same line
    np.testing.assert_array_equal(segment_by_fold_lines(pts, pg, flipped, radius=0.25), base)
    T = tf.make_pose(tf.rot_z(0.7), [0.3, -1.0, 2.0])
    R = T[:3, :3]
    moved = np.stack([tf.transform_points(T, lines[:, 0]), lines[:, 1] @ R.T], axis=1)
    got = segment_by_fold_lines(
        tf.transform_points(T, pts), tf.transform_points(T, pg[None])[0], moved, radius=0.25
    )
    np.testing.assert_array_equal(got, base)


def test_accepts_objects_with_a_and_b():
    @dataclass
    class L:
        a: np.ndarray
        b: np.ndarray

    cur, pts, _ = _curtain_points(seed=4)
    pg = cur.panel_point(1)
    objs = [L(a, b) for a, b in cur.fold_lines]
    np.testing.assert_array_equal(
        segment_by_fold_lines(pts, pg, objs), segment_by_fold_lines(pts, pg, cur.fold_lines)
    )


def test_clear_errors():
    pts = np.zeros((4, 3))
    lines = np.array([[[0, 0, 0], [0, 0, 1.0]]])
    with pytest.raises(InvalidInputError, match=r"points: expected shape \(N, 3\), got \(4, 2\)"):
        segment_by_fold_lines(np.zeros((4, 2)), [0, 0, 0], lines)
    with pytest.raises(InvalidInputError, match="grasp_point"):
        segment_by_fold_lines(pts, [0, 0], lines)
    with pytest.raises(InvalidInputError, match=r"lines3d: expected shape \(L, 2, 3\)"):
        segment_by_fold_lines(pts, [0, 0, 0], np.zeros((2, 3)))
    with pytest.raises(InvalidInputError, match=r"lines3d\[0\]: direction b must be non-zero"):
        segment_by_fold_lines(pts, [0, 0, 0], np.zeros((1, 2, 3)))
    with pytest.raises(InvalidInputError, match="NaN"):
        segment_by_fold_lines([[np.nan, 0, 0]], [0, 0, 0], lines)
    with pytest.raises(InvalidInputError, match="radius"):
        segment_by_fold_lines(pts, [0, 0, 0], lines, radius=-1.0)
    assert segment_by_fold_lines(np.zeros((0, 3)), [0, 0, 0], lines).shape == (0,)
