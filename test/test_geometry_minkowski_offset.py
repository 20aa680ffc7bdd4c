"""Minkowski differences against brute force; offsets bracket the true disc offset."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from scipy.spatial import ConvexHull
from shapely.geometry import Point, Polygon

from certgrasp_ros.errors import InputError
from certgrasp_ros.geometry.minkowski import (
    halfplanes,
    minkowski_difference,
    minkowski_sum,
    pairwise_differences,
)
from certgrasp_ros.geometry.objects import load_object, object_from_polygon
from certgrasp_ros.geometry.offset import offset_pieces
from certgrasp_ros.geometry.polygon_ops import is_convex_ccw, signed_area
from certgrasp_ros.geometry.random_polygons import random_polygon


def _random_convex(rng, n_max=9, scale=0.05):
    pts = (
        rng.normal(size=(int(rng.integers(3, n_max + 1)) * 3, 2)) * scale
        + rng.normal(size=2) * 0.03
    )
    return pts[ConvexHull(pts).vertices]  # scipy returns CCW in 2-D


def test_minkowski_difference_equals_hull_of_pairwise_differences():
    rng = np.random.default_rng(7)
    for _ in range(200):
        pa, pb = _random_convex(rng), _random_convex(rng)
        diff = minkowski_difference(pa, pb)
        brute = (pa[:, None, :] - pb[None, :, :]).reshape(-1, 2)
        hull = Polygon(brute[ConvexHull(brute).vertices])
        assert is_convex_ccw(diff)
        assert Polygon(diff).symmetric_difference(hull).area < 1e-12
        assert len(diff) <= len(pa) + len(pb)


def test_pairwise_differences_cover_every_pair():
    t = load_object("T")
    diffs = pairwise_differences(t.pieces)
    assert set(diffs) == {(0, 0), (0, 1), (1, 0), (1, 1)}
    # P ⊕ (−P) is centrally symmetric; (a, b) is the reflection of (b, a)
    assert Polygon(diffs[0, 1]).symmetric_difference(Polygon(-diffs[1, 0])).area < 1e-15
    assert Polygon(diffs[0, 0]).symmetric_difference(Polygon(-diffs[0, 0])).area < 1e-15


def test_minkowski_of_parallel_edges_has_no_collinear_vertices():
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float) * 0.1
    out = minkowski_sum(sq, sq)
    assert len(out) == 4 and signed_area(out) == pytest.approx(0.04)


def test_halfplanes_describe_the_polygon():
    rng = np.random.default_rng(3)
    for _ in range(50):
        poly = _random_convex(rng)
        a, b = halfplanes(poly)
        assert np.allclose(np.linalg.norm(a, axis=1), 1.0)
        assert np.all(poly @ a.T <= b + 1e-12)  # vertices satisfy all
        shp = Polygon(poly)
        for p in rng.uniform(-0.2, 0.2, size=(200, 2)):
            inside = bool(np.all(a @ p <= b + 1e-12))
            if shp.exterior.distance(Point(p)) > 1e-9:
                assert inside == shp.contains(Point(p))


def _true_offset(pieces, radius):
    return shapely.union_all([Polygon(p).buffer(radius, quad_segs=256) for p in pieces])


@pytest.mark.parametrize("radius", [0.001, 0.004, 0.01])
def test_inner_inside_true_offset_inside_outer(radius):
    rng = np.random.default_rng(11)
    objects = [load_object("T"), load_object("square_frame")]
    objects += [
        object_from_polygon(random_polygon(rng, int(rng.integers(4, 12)), 0.05, 0.5, 0.4))
        for _ in range(15)
    ]
    for obj in objects:
        true = _true_offset(obj.pieces, radius)
        for spq in (1, 2, 4):
            outer = offset_pieces(obj.pieces, radius, spq, "outer")
            inner = offset_pieces(obj.pieces, radius, spq, "inner")
            assert len(outer) == len(inner) == len(obj.pieces)
            out_u = shapely.union_all([Polygon(p) for p in outer])
            in_u = shapely.union_all([Polygon(p) for p in inner])
            # buffer(quad_segs=256) itself inscribes arcs: allow its chord error
            chord = radius * (1 - np.cos(np.pi / 1024))
            assert in_u.difference(true.buffer(chord + 1e-12)).area < 1e-14
            assert true.difference(out_u.buffer(chord + 1e-12)).area < 1e-14
            # the outer offset is at most r (sec(45°/spq) - 1) away from the true one
            excess = radius * (1 / np.cos(np.pi / 4 / spq) - 1)
            assert out_u.hausdorff_distance(true) <= excess + 1e-9
            for p in outer + inner:
                assert is_convex_ccw(p, tol=1e-12)
            # exact per piece: inner vertices within r of the piece (distance is convex);
            # every outer half-plane clears the piece by >= r (support function test)
            for piece, pin, pout in zip(obj.pieces, inner, outer, strict=True):
                shp = Polygon(piece)
                assert max(shp.distance(Point(v)) for v in pin) <= radius + 1e-12
                a, b = halfplanes(pout)
                assert np.all((piece @ a.T).max(axis=0) + radius <= b + 1e-12)


def test_offset_keeps_facets_exact():
    """Every facet moves out by exactly r in both modes, so final contacts stay exact."""
    sq = load_object("square")
    for mode in ("outer", "inner"):
        (p,) = offset_pieces(sq.pieces, 0.004, 4, mode)
        assert p[:, 0].max() == pytest.approx(0.054) and p[:, 1].min() == pytest.approx(-0.054)


def test_zero_radius_returns_pieces_and_bad_radius_is_rejected():
    t = load_object("T")
    same = offset_pieces(t.pieces, 0.0)
    assert all(np.array_equal(a, b) for a, b in zip(same, t.pieces, strict=True))
    for bad in (-0.001, float("nan")):
        with pytest.raises(InputError, match="radius"):
            offset_pieces(t.pieces, bad)
    with pytest.raises(InputError, match="mode"):
        offset_pieces(t.pieces, 0.004, mode="exact")
