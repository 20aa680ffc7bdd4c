"""Boundary facets: they trace the union's boundary, normals point out, relations are right."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from certgrasp_ros.geometry.facets import boundary_facets, facet_relations
from certgrasp_ros.geometry.objects import load_object, object_from_polygon
from certgrasp_ros.geometry.random_polygons import random_polygon


def _check_outward(obj, facets, eps=1e-5):
    poly = obj.polygon
    for f in facets:
        mid = f.point(0.5)
        assert np.linalg.norm(f.normal) == pytest.approx(1.0)
        assert abs(np.dot(f.normal, f.end - f.start)) < 1e-12
        assert not poly.contains(Point(mid + eps * f.normal)), f
        assert poly.contains(Point(mid - eps * f.normal)), f
        assert f.length == pytest.approx(np.linalg.norm(f.end - f.start))
        assert 0 <= f.piece < len(obj.pieces) and f.piece in f.pieces
        # the facet lies on the boundary of its piece
        piece = obj.pieces[f.piece]
        assert Polygon(piece).exterior.distance(Point(mid)) < 1e-9


def test_facets_of_random_polygons_point_outward_and_sum_to_perimeter():
    for seed in range(40):
        rng = np.random.default_rng(seed)
        obj = object_from_polygon(random_polygon(rng, int(rng.integers(4, 14)), 0.05, 0.5, 0.4))
        facets = boundary_facets(obj)
        _check_outward(obj, facets)
        assert sum(f.length for f in facets) == pytest.approx(obj.polygon.length, rel=1e-9)
        assert [f.index for f in facets] == list(range(len(facets)))


def test_hole_facets_point_into_the_hole():
    frame = load_object("square_frame")
    facets = boundary_facets(frame)
    assert len(facets) == 8  # collinear piece edges merged: 4 outer + 4 hole
    _check_outward(frame, facets)
    hole = [f for f in facets if np.max(np.abs(f.start)) < 0.03]
    assert len(hole) == 4
    assert [f.ring for f in facets] == [0, 0, 0, 0, 1, 1, 1, 1]
    for f in hole:  # normal points to the centre of the hole
        assert np.dot(f.normal, -f.point(0.5)) > 0
    outer = [f for f in facets if f not in hole]
    # the left and right outer sides run along three bars (bottom, side, top)
    spans = sorted(len(f.pieces) for f in outer)
    assert spans == [1, 1, 3, 3]


def test_T_facets_and_relations():
    t = load_object("T")
    facets = boundary_facets(t)
    assert len(facets) == 8
    _check_outward(t, facets)
    rel = facet_relations(facets)
    normals = np.array([f.normal for f in facets])
    for i in range(8):
        for j in range(8):
            dot = normals[i] @ normals[j]
            assert rel["opposite"][i, j] == (dot < -0.999)
            assert rel["codirectional"][i, j] == (dot > 0.999)
            assert rel["parallel"][i, j] == (abs(dot) > 0.999)
    top = max(facets, key=lambda f: f.start[1] + f.end[1])
    bottom = min(facets, key=lambda f: f.start[1] + f.end[1])
    assert rel["opposite"][top.index, bottom.index]
    assert rel["codirectional"].diagonal().all() and not rel["opposite"].diagonal().any()


def test_relations_tolerance():
    tri = object_from_polygon([[0, 0], [0.1, 0], [0.05, 0.08]])
    rel = facet_relations(boundary_facets(tri), angle_tol=1e-6)
    assert not rel["parallel"][~np.eye(3, dtype=bool)].any()
    nearly = object_from_polygon([[0, 0], [0.1, 0], [0.1, 0.05], [0, 0.0500001]])
    rel_tight = facet_relations(boundary_facets(nearly), angle_tol=1e-9)
    rel_loose = facet_relations(boundary_facets(nearly), angle_tol=1e-3)
    assert rel_loose["opposite"].sum() == 4 and rel_tight["opposite"].sum() == 2
