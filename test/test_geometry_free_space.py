"""Free-space cover: convex regions, truly free, union equal to box \\ interior(O ⊕ disc)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon

from certgrasp_ros.errors import InputError
from certgrasp_ros.geometry.facets import boundary_facets
from certgrasp_ros.geometry.free_space import (
    cover_free_space,
    default_box,
    free_space_cover,
    free_space_polygon,
)
from certgrasp_ros.geometry.objects import load_object, object_from_polygon, object_names
from certgrasp_ros.geometry.offset import offset_pieces
from certgrasp_ros.geometry.polygon_ops import is_convex_ccw
from certgrasp_ros.geometry.random_polygons import random_polygon


def _check_cover(obj, radius, box=None, spq=2):
    regions = free_space_cover(obj, radius, box=box, segments_per_quarter=spq)
    box = default_box(obj) if box is None else box
    obstacles = offset_pieces(obj.pieces, radius, spq, "outer")
    free = free_space_polygon(obstacles, box)
    union = shapely.union_all([Polygon(r.vertices) for r in regions])
    assert union.symmetric_difference(free).area < 1e-12, obj.name
    obstacle_union = shapely.union_all([Polygon(o) for o in obstacles])
    for r in regions:
        assert is_convex_ccw(r.vertices, tol=1e-12)
        assert np.all(r.vertices @ r.A.T <= r.b + 1e-12)
        assert np.allclose(np.linalg.norm(r.A, axis=1), 1.0)
        poly = Polygon(r.vertices)
        assert poly.intersection(obstacle_union).area < 1e-14  # free of every offset piece
        assert shapely.box(*box).buffer(1e-12).contains(poly)
    return regions


@pytest.mark.parametrize("name", object_names())
def test_cover_of_every_shipped_object(name):
    obj = load_object(name)
    regions = _check_cover(obj, 0.004)
    assert len(regions) <= 3 * len(boundary_facets(obj)) + 6


def test_cover_of_random_nonconvex_polygons():
    for seed in range(25):
        rng = np.random.default_rng(500 + seed)
        v = random_polygon(rng, int(rng.integers(5, 12)), 0.05, 0.6, 0.45)
        _check_cover(object_from_polygon(v, name=f"seed{seed}"), 0.003)


def test_convex_object_cover_is_the_facet_halfplanes():
    """For a convex object the cover is one half-plane ∩ box per offset facet."""
    sq = load_object("square")
    regions = _check_cover(sq, 0.004, spq=1)  # spq=1 keeps the square's offset a square
    assert len(regions) == 4
    for r in regions:
        assert r.area == pytest.approx((0.11 - 0.054) * 0.22, rel=1e-9)  # box ±0.11


def test_zero_radius_and_custom_box_and_object_sticking_out():
    t = load_object("T")
    _check_cover(t, 0.0)
    _check_cover(t, 0.004, box=(-0.1, -0.1, 0.1, 0.1))
    _check_cover(t, 0.004, box=(-0.03, -0.2, 0.2, 0.2))  # box cuts through the object


def test_frame_hole_is_covered_from_inside():
    frame = load_object("square_frame")
    regions = _check_cover(frame, 0.004)
    inside = [r for r in regions if r.contains([0.0, 0.0])]
    assert len(inside) == 1
    assert inside[0].area == pytest.approx((0.05 - 0.008) ** 2, rel=1e-9)


def test_points_in_regions_are_free_for_a_disc_finger():
    obj = load_object("L_shape")
    radius = 0.005
    regions = free_space_cover(obj, radius)
    rng = np.random.default_rng(0)
    for r in regions:
        lo, hi = r.vertices.min(axis=0), r.vertices.max(axis=0)
        for p in rng.uniform(lo, hi, size=(50, 2)):
            if r.contains(p, tol=0.0):
                assert obj.polygon.distance(Point(p)) >= radius - 1e-12


@pytest.mark.parametrize("edge_seeds,grow_rounds", [(False, 4), (False, 0), (True, 0)])
def test_each_construction_step_alone_gives_a_valid_cover(edge_seeds, grow_rounds):
    """Piece-seeded growing and the plain convex partition are exact covers on their own."""
    for name in ("T", "L_shape", "square_frame", "rpg03"):
        obj = load_object(name)
        obstacles = offset_pieces(obj.pieces, 0.004, 2, "outer")
        box = default_box(obj)
        regions = cover_free_space(obstacles, box, edge_seeds=edge_seeds, grow_rounds=grow_rounds)
        free = free_space_polygon(obstacles, box)
        union = shapely.union_all([Polygon(r.vertices) for r in regions])
        assert union.symmetric_difference(free).area < 1e-12, name
        obstacle_union = shapely.union_all([Polygon(o) for o in obstacles])
        for r in regions:
            assert is_convex_ccw(r.vertices, tol=1e-12)
            assert Polygon(r.vertices).intersection(obstacle_union).area < 1e-14
        if not edge_seeds and grow_rounds == 0:  # a partition: areas add up
            assert sum(r.area for r in regions) == pytest.approx(free.area, rel=1e-9)


def test_bad_box_is_rejected():
    with pytest.raises(InputError, match="box"):
        free_space_cover(load_object("T"), 0.004, box=(0.1, 0.0, -0.1, 0.1))
