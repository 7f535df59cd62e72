"""Sizes and the flat outline: the chart's dimensions on the built mesh."""

import numpy as np
import pytest
from garment_checks import check_topology

from clothfold.errors import InvalidInputError
from clothfold.garment import (
    SIZE_CHART,
    build_tshirt_mesh,
    tshirt_dimensions,
)


def test_dimensions_size_m(mesh):
    V = mesh.vertices
    d = tshirt_dimensions("M")
    # body length: shoulder high point (the top) to hem
    assert abs(V[:, 2].max() - V[:, 2].min() - 0.737) < 0.002
    # chest width pit to pit: body width below the armpit (and below the cuffs)
    pit_z = 0.737 - d.shoulder_drop - d.armhole_depth
    assert np.any(np.isclose(V[:, 2], pit_z, atol=1e-9) & np.isclose(V[:, 0], 0.254, atol=1e-9))
    body = V[V[:, 2] < 0.4]
    assert abs(2 * np.abs(body[:, 0]).max() - 0.508) < 0.002
    # sleeve: from the shoulder seam's outer end to the top of the cuff
    shoulder_point = np.array([d.shoulder_width / 2, 0.0, 0.737 - d.shoulder_drop])
    assert np.linalg.norm(V - shoulder_point, axis=1).min() < 1e-9
    cuff = V[mesh.openings["left_sleeve"]]
    cuff_top = cuff[np.argmax(cuff[:, 2])]
    assert 0.19 < np.linalg.norm(cuff_top - shoulder_point) < 0.23
    assert abs(np.linalg.norm(cuff_top - shoulder_point) - d.sleeve_length) < 1e-9
    # the left sleeve is at +x, the cuffs mirror each other
    assert np.all(cuff[:, 0] > 0.3)
    right = V[mesh.openings["right_sleeve"]]
    assert np.allclose(np.sort(-right[:, 0]), np.sort(cuff[:, 0]), atol=1e-9)


@pytest.mark.parametrize("size", ["S", "L", "XL"])
def test_other_sizes_follow_the_chart(size):
    m = build_tshirt_mesh(size, 0.08)
    chest, length, _ = SIZE_CHART[size]
    V = m.vertices
    assert abs(V[:, 2].max() - length) < 1e-9
    assert abs(2 * np.abs(V[V[:, 2] < 0.3, 0]).max() - chest) < 1e-9
    check_topology(m)


def test_sleeve_lengths_grow_with_size():
    lengths = [tshirt_dimensions(s).sleeve_length for s in ("S", "M", "L", "XL")]
    assert np.all(np.diff(lengths) > 0) and 0.19 < lengths[1] < 0.23


def test_bad_size_for_dimensions():
    with pytest.raises(InvalidInputError, match="size: expected one of"):
        tshirt_dimensions("XS")
