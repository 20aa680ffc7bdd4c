"""The verifier's batched half-plane intersection against plain polygon clipping.

Sure obstacles are built from it, so a corner too many would let the verifier certify
a cage with a gap. Each answer is compared with Sutherland-Hodgman clipping of the same
half-planes (polygons.clip_halfplanes) and, for whole C-obstacle copies, with the GEOS
overlay of the four corner copies.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.verifier.cspace_cells import (
    _corner_copies,
    _corner_copies_by_overlay,
    prepare_pieces,
    sure_obstacles_between,
)
from certgrasp_ros.verifier.polygons import (
    clip_halfplanes,
    halfplanes,
    intersect_sorted_halfplanes,
    polygon_area,
)

DTHETA = math.radians(0.5)


def _random_batch(rng: np.random.Generator, batch: int, k: int):
    """Sorted unit normals with random offsets: many redundant, some empty sets."""
    angles = np.sort(rng.uniform(0, 2 * math.pi, (batch, k)), axis=1)
    normals = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    offsets = rng.uniform(-0.2, 1.0, (batch, k))
    return normals, offsets


def test_intersection_matches_clipping_on_random_sets():
    rng = np.random.default_rng(7)
    normals, offsets = _random_batch(rng, 400, 12)
    corners, kept = intersect_sorted_halfplanes(normals, offsets)
    empty = compared = 0
    for b in range(len(offsets)):
        ref = clip_halfplanes(normals[b], offsets[b], 50.0)
        ours = corners[b][kept[b]]
        if len(ref) == 0 or np.abs(ref).max() > 49.0:  # empty, or unbounded (cut by the box)
            assert len(ours) == 0 or np.abs(ref).max() > 49.0
            empty += len(ref) == 0
            continue
        assert len(ours) >= 3
        assert polygon_area(ours) == pytest.approx(polygon_area(ref), rel=1e-9, abs=1e-12)
        # every corner in every half-plane
        assert np.all(ours @ normals[b].T - offsets[b] <= 1e-9)
        compared += 1
    assert empty > 10 and compared > 50  # the batch did exercise both


def test_square_and_redundant_edge():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    n, c = halfplanes(square)
    corners, kept = intersect_sorted_halfplanes(n[None], c[None])
    assert kept.sum() == 4
    assert polygon_area(corners[0][kept[0]]) == pytest.approx(1.0)
    octagon = np.array([[math.cos(a), math.sin(a)] for a in np.arange(8) * math.pi / 4])
    n, c = halfplanes(octagon)
    c[1] += 0.5  # edge 1 moved out beyond the corner of its neighbours: redundant
    corners, kept = intersect_sorted_halfplanes(n[None], c[None])
    assert kept.sum() == 7 and not kept[0, 1]
    c[1] -= 2.0  # moved in past the middle: with edge 5 opposite, nothing is left
    c[5] -= 1.0
    _, kept = intersect_sorted_halfplanes(n[None], c[None])
    assert kept.sum() == 0


@pytest.mark.parametrize("name", ["T", "rpg03", "rpg05"])
def test_corner_copies_equal_the_overlay(name):
    rng = np.random.default_rng(3)
    pieces = [np.asarray(p) for p in load_object(name).pieces]
    ps = prepare_pieces(pieces, 0.004, DTHETA, math.radians(15))
    for verts, (normals, offsets, _gap) in zip(ps.sure, ps.sure_halfplanes, strict=True):
        for trial in range(6):
            pa = rng.uniform(-0.08, 0.08, (4, 2))
            pb = None if trial % 2 else pa + rng.uniform(-0.003, 0.003, (4, 2))
            width = DTHETA / 2 ** (trial % 4)
            th0 = rng.integers(-60, 60, 30) * width
            ours = _corner_copies(normals, offsets, pa, pb, th0, th0 + width)
            ref = _corner_copies_by_overlay(verts, pa, pb, th0, th0 + width)
            assert np.all(shapely.area(shapely.difference(ours, ref)) < 1e-14)  # inside
            assert np.all(shapely.area(shapely.symmetric_difference(ours, ref)) < 1e-12)


def test_wide_intervals_fall_back_to_the_overlay():
    pieces = [np.asarray(p) for p in load_object("square").pieces]
    ps = prepare_pieces(pieces, 0.004, math.radians(20.0), math.radians(15))
    gap = min(g for _, _, g in ps.sure_halfplanes)
    pa = np.array([[0.06, 0.0], [0.0, 0.06], [-0.06, 0.0], [0.0, -0.06]])
    th0 = np.array([0.0])
    wide = sure_obstacles_between(ps, pa, None, th0, th0 + 2 * gap)
    ref = shapely.union_all(
        [_corner_copies_by_overlay(v, pa, None, th0, th0 + 2 * gap) for v in ps.sure if len(v) >= 3]
    )
    assert wide[0].symmetric_difference(ref).area < 1e-14
