"""Convex decomposition properties over many seeded random polygons, with and without holes."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from certgrasp_ros.geometry.decomposition import decompose, piece_adjacency, triangulate
from certgrasp_ros.geometry.objects import load_object, object_from_polygon
from certgrasp_ros.geometry.polygon_ops import is_convex_ccw, signed_area
from certgrasp_ros.geometry.random_polygons import interior_angles, random_polygon


def _check_partition(poly: Polygon, pieces: list[np.ndarray]) -> None:
    union = shapely.union_all([Polygon(p) for p in pieces])
    assert union.symmetric_difference(poly).area < 1e-9 * max(poly.area, 1e-12) + 1e-15
    assert sum(signed_area(p) for p in pieces) == pytest.approx(poly.area, rel=1e-9)
    for p in pieces:
        assert signed_area(p) > 0.0  # CCW
        assert is_convex_ccw(p, tol=1e-12)


def _spiky(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 16))
    return random_polygon(rng, n, 0.05, irregularity=0.6, spikiness=0.5)


def test_random_simple_polygons_decompose_into_few_convex_pieces():
    total_pieces = total_triangles = nonconvex = 0
    for seed in range(80):
        poly = Polygon(_spiky(seed))
        pieces = decompose(poly)
        _check_partition(poly, pieces)
        n_tri = len(triangulate(poly))
        assert len(pieces) <= n_tri
        reflex = int(np.sum(interior_angles(np.asarray(poly.exterior.coords)[:-1]) > np.pi + 1e-9))
        assert len(pieces) <= reflex + 1  # the reflex-cut bound
        if poly.convex_hull.area - poly.area > 1e-12:
            nonconvex += 1
            total_pieces += len(pieces)
            total_triangles += n_tri
        else:
            assert len(pieces) == 1
    assert nonconvex > 40
    assert total_pieces < 0.6 * total_triangles, (total_pieces, total_triangles)


def test_reflex_cuts_beat_triangles_on_a_comb():
    """A comb with k teeth on a base bar: base + k teeth = k + 1 pieces, not 4k - 2 triangles."""
    k, w, base, h = 5, 0.02, 0.01, 0.05
    pts = [[0.0, 0.0], [(2 * k - 1) * w, 0.0]]
    for t in range(k - 1, -1, -1):
        x0 = 2 * t * w
        pts += [[x0 + w, h], [x0, h]]
        if t > 0:
            pts += [[x0, base], [x0 - w, base]]
    poly = Polygon(pts)
    assert poly.is_valid and len(triangulate(poly)) == 4 * k - 2
    pieces = decompose(poly)
    _check_partition(poly, pieces)
    assert len(pieces) == k + 1


def test_polygons_with_holes_decompose():
    for seed in range(30):
        rng = np.random.default_rng(1000 + seed)
        outer = random_polygon(rng, int(rng.integers(5, 10)), 0.05, 0.3, 0.1)
        hole = random_polygon(rng, int(rng.integers(3, 7)), 0.012, 0.3, 0.2)
        poly = Polygon(outer, [hole])
        if not poly.is_valid:
            continue
        pieces = decompose(poly)
        _check_partition(poly, pieces)
        assert len(pieces) < len(triangulate(poly))


def test_T_and_L_need_two_pieces_and_frame_four():
    assert len(load_object("T").pieces) == 2
    assert len(load_object("L_shape").pieces) == 2
    frame = load_object("square_frame").polygon
    assert len(decompose(frame)) == 4


def test_adjacency_is_positive_length_contact_only():
    a = np.array([[0, 0], [0.1, 0], [0.1, 0.1], [0, 0.1]], dtype=float)
    b = a + [0.1, 0.05]  # shares half an edge with a
    c = a + [0.1, 0.1]  # touches a only at the corner (0.1, 0.1)
    d = a + [0.05, 0.05]  # overlaps a
    e = a + [0.3, 0.0]  # far away
    adj = piece_adjacency([a, b, c, d, e])
    assert adj.dtype == bool and (adj == adj.T).all() and not adj.diagonal().any()
    assert adj[0, 1] and not adj[0, 2] and adj[0, 3] and not adj[0, 4]
    assert adj[1, 2]  # b and c share a vertical edge part


def test_adjacency_connects_every_decomposition():
    """The pieces of a connected object form a connected adjacency graph."""
    for seed in range(40):
        obj = object_from_polygon(_spiky(seed))
        adj = piece_adjacency(obj.pieces)
        seen, todo = {0}, [0]
        while todo:
            i = todo.pop()
            for j in np.flatnonzero(adj[i]):
                if j not in seen:
                    seen.add(int(j))
                    todo.append(int(j))
        assert len(seen) == len(obj.pieces), seed
