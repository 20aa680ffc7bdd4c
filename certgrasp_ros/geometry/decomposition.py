"""Convex decomposition with few pieces, and which pieces touch.

The MIQP has binaries per convex piece (loop graph G, H matrices), so fewer pieces is a
smaller model. The paper used Delaunay triangles; here the constrained Delaunay
triangulation (no Steiner points, holes supported) is only the starting point:
Hertel–Mehlhorn merging removes diagonals, longest first, while both sides stay convex
(at most 4x the optimum number of pieces), then any two touching pieces whose union is
convex are merged into one.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.polygon import orient

from certgrasp_ros.geometry.polygon_ops import (
    LENGTH_TOL,
    as_ccw,
    convex_hull,
    cross2,
    is_convex_ccw,
    polygon_parts,
    remove_collinear,
    ring_array,
    signed_area,
    to_polygon,
)


def triangulate(polygon: Polygon | MultiPolygon) -> list[np.ndarray]:
    """Constrained Delaunay triangles of a polygon (holes respected), CCW."""
    tris = []
    for part in polygon_parts(polygon):
        for tri in polygon_parts(shapely.constrained_delaunay_triangles(part)):
            v = as_ccw(ring_array(tri.exterior))
            if len(v) == 3 and signed_area(v) > LENGTH_TOL**2:
                tris.append(v)
    return tris


def decompose(polygon: Polygon | MultiPolygon) -> list[np.ndarray]:
    """Few convex CCW pieces whose union is `polygon` (interiors disjoint).

    Triangulate (constrained Delaunay), merge by Hertel–Mehlhorn, then merge touching pairs
    whose union is convex. Pieces have no collinear or repeated vertices.
    """
    pieces: list[np.ndarray] = []
    for part in polygon_parts(polygon):
        part = orient(part, 1.0)
        exterior = remove_collinear(ring_array(part.exterior))
        if not part.interiors and is_convex_ccw(exterior):
            pieces.append(exterior)
            continue
        merged = _hertel_mehlhorn(_triangles_with_indices(part))
        pieces.extend(merged)
    return merge_convex_pairs([remove_collinear(p) for p in pieces])


def _triangles_with_indices(part: Polygon) -> tuple[np.ndarray, list[list[int]]]:
    """Vertex table and CCW index triples of the constrained Delaunay triangulation."""
    index: dict[tuple[float, float], int] = {}
    coords: list[tuple[float, float]] = []
    triangles: list[list[int]] = []
    for tri in polygon_parts(shapely.constrained_delaunay_triangles(part)):
        v = ring_array(tri.exterior)
        if len(v) != 3 or abs(signed_area(v)) <= LENGTH_TOL**2:
            continue
        v = as_ccw(v)
        ids = []
        for x, y in v:
            key = (float(x), float(y))
            if key not in index:
                index[key] = len(coords)
                coords.append(key)
            ids.append(index[key])
        triangles.append(ids)
    return np.array(coords, dtype=float), triangles


def _hertel_mehlhorn(table: tuple[np.ndarray, list[list[int]]]) -> list[np.ndarray]:
    """Remove triangulation diagonals (longest first) while the merged piece stays convex."""
    coords, triangles = table
    pieces: dict[int, list[int]] = {k: list(t) for k, t in enumerate(triangles)}
    owner: dict[tuple[int, int], int] = {}  # directed edge -> piece containing it
    for k, tri in pieces.items():
        for i in range(3):
            owner[(tri[i], tri[(i + 1) % 3])] = k
    diagonals = {(min(u, v), max(u, v)) for (u, v) in owner if (v, u) in owner}
    order = sorted(diagonals, key=lambda e: -float(np.linalg.norm(coords[e[0]] - coords[e[1]])))
    for u, v in order:
        a, b = owner.get((u, v)), owner.get((v, u))
        if a is None or b is None or a == b:
            continue
        merged = _merge_across(pieces[a], pieces[b], u, v)
        if merged is None or not _convex_at(coords, merged, (u, v)):
            continue
        for e in _edges(pieces[b]):
            owner.pop(e, None)
        for e in _edges(pieces[a]):
            owner.pop(e, None)
        del pieces[b]
        pieces[a] = merged
        for e in _edges(merged):
            owner[e] = a
    return [coords[ids] for ids in pieces.values()]


def _edges(ids: list[int]) -> list[tuple[int, int]]:
    return [(ids[i], ids[(i + 1) % len(ids)]) for i in range(len(ids))]


def _merge_across(pa: list[int], pb: list[int], u: int, v: int) -> list[int] | None:
    """Merge CCW cycles `pa` (holding edge u->v) and `pb` (holding v->u) across that edge."""
    ia, ib = pa.index(v), pb.index(u)
    a_rot = pa[ia:] + pa[:ia]  # v ... u
    b_rot = pb[ib:] + pb[:ib]  # u ... v
    if a_rot[-1] != u or b_rot[-1] != v:
        return None
    return a_rot[:-1] + b_rot[:-1]


def _convex_at(coords: np.ndarray, ids: list[int], at: tuple[int, int]) -> bool:
    n = len(ids)
    for vid in at:
        i = ids.index(vid)
        a, b, c = coords[ids[i - 1]], coords[ids[i]], coords[ids[(i + 1) % n]]
        ab = b - a
        if cross2(ab, c - b) / max(float(np.linalg.norm(ab)), 1e-300) < -LENGTH_TOL:
            return False
    return True


def merge_convex_pairs(pieces: list[np.ndarray]) -> list[np.ndarray]:
    """Repeatedly replace two touching pieces by their convex hull when that is their union."""
    pieces = [as_ccw(np.asarray(p, dtype=float)) for p in pieces]
    merged = True
    while merged and len(pieces) > 1:
        merged = False
        adjacency = piece_adjacency(pieces)
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                if not adjacency[i, j]:
                    continue
                hull = convex_hull(np.vstack([pieces[i], pieces[j]]))
                union_area = to_polygon(pieces[i]).union(to_polygon(pieces[j])).area
                if signed_area(hull) - union_area <= 1e-9 * max(union_area, 1e-12):
                    pieces = [p for k, p in enumerate(pieces) if k not in (i, j)]
                    pieces.append(remove_collinear(hull))
                    merged = True
                    break
            if merged:
                break
    return pieces


def piece_adjacency(pieces: list[np.ndarray], tol: float = 1e-7) -> np.ndarray:
    """Boolean (M, M) matrix: pieces i, j share a boundary segment of positive length.

    Pieces that touch only at a point are NOT adjacent (a loop of C-obstacles cannot pass
    through a single point robustly). Overlapping pieces (positive-area intersection, which a
    user's `pieces:` may have) are adjacent. `tol` (m) is the collinearity/overlap tolerance.
    The diagonal is False.
    """
    m = len(pieces)
    adj = np.zeros((m, m), dtype=bool)
    polys = [to_polygon(p) for p in pieces]
    for i in range(m):
        for j in range(i + 1, m):
            if not polys[i].buffer(tol).intersects(polys[j]):
                continue
            if _share_segment(pieces[i], pieces[j], tol) or (
                polys[i].intersection(polys[j]).area > tol**2
            ):
                adj[i, j] = adj[j, i] = True
    return adj


def _share_segment(pa: np.ndarray, pb: np.ndarray, tol: float) -> bool:
    """Some edge of pa and some edge of pb lie on one line and overlap by more than tol."""
    for i in range(len(pa)):
        p, q = pa[i], pa[(i + 1) % len(pa)]
        d = q - p
        length = float(np.linalg.norm(d))
        if length <= tol:
            continue
        u = d / length
        for k in range(len(pb)):
            r, s = pb[k], pb[(k + 1) % len(pb)]
            if abs(cross2(u, r - p)) > tol or abs(cross2(u, s - p)) > tol:
                continue
            t0, t1 = sorted((float(np.dot(r - p, u)), float(np.dot(s - p, u))))
            if min(length, t1) - max(0.0, t0) > tol:
                return True
    return False
