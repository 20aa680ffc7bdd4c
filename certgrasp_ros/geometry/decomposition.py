"""Convex decomposition with few pieces, and which pieces touch.

The MIQP has binaries per convex piece (loop graph G, H matrices), so fewer pieces is a
smaller model. The paper used Delaunay triangles; here the constrained Delaunay
triangulation (no Steiner points, holes supported) is only a starting point:
Hertel–Mehlhorn merging removes diagonals, longest first, while both sides stay convex
(at most 4x the optimum number of pieces). For simple polygons a second candidate cuts
recursively at reflex vertices (at most reflex + 1 pieces); the smaller result wins, and
any two touching pieces whose union is convex are finally merged into one.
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

    Two candidates, the one with fewer pieces wins (ties: Hertel–Mehlhorn, no new vertices):
    constrained Delaunay triangles merged by Hertel–Mehlhorn (any polygon, holes too), and
    for simple polygons recursive reflex-vertex cuts (may add Steiner points on edges).
    Both end with merging touching pairs whose union is convex. Pieces have no collinear or
    repeated vertices.
    """
    pieces: list[np.ndarray] = []
    for part in polygon_parts(polygon):
        part = orient(part, 1.0)
        exterior = remove_collinear(ring_array(part.exterior))
        if not part.interiors and is_convex_ccw(exterior):
            pieces.append(exterior)
            continue
        best = merge_convex_pairs(
            [remove_collinear(p) for p in _hertel_mehlhorn(_triangles_with_indices(part))]
        )
        if not part.interiors:
            cuts = _reflex_cut_pieces(exterior)
            if cuts is not None:
                cuts = merge_convex_pairs([remove_collinear(p) for p in cuts])
                if len(cuts) < len(best):
                    best = cuts
        pieces.extend(best)
    return pieces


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


# --- recursive reflex-vertex cuts (simple polygons) ---------------------------------------


def _reflex_cut_pieces(ring: np.ndarray, depth: int = 0) -> list[np.ndarray] | None:
    """Split a simple CCW polygon at reflex vertices until every piece is convex.

    Each cut starts at a reflex vertex and runs inside its reflex wedge (so it resolves
    that vertex): along either incident edge's extension, or to another vertex. Cuts that
    also resolve the vertex at the far end are preferred, then shorter cuts. At most
    (reflex vertices + 1) pieces. Returns None if a cut cannot be found (numerical trouble);
    the caller then keeps the Hertel–Mehlhorn result.
    """
    ring = remove_collinear(ring)
    reflex = _reflex_indices(ring)
    if not reflex:
        return [ring]
    if depth > 4 * len(ring) + 8:
        return None
    best = None  # (score, length, i, endpoint, edge index or vertex index)
    for i in reflex:
        for cut in _cuts_from(ring, i, reflex):
            key = (-cut[0], cut[1])
            if best is None or key < best[0]:
                best = (key, i, cut)
    if best is None:
        return None
    _, i, (_, _, end_point, at_vertex, k) = best
    a, b = _split(ring, i, end_point, at_vertex, k)
    if min(abs(signed_area(a)), abs(signed_area(b))) <= LENGTH_TOL**2:
        return None
    left = _reflex_cut_pieces(a, depth + 1)
    right = _reflex_cut_pieces(b, depth + 1)
    if left is None or right is None:
        return None
    return left + right


def _reflex_indices(ring: np.ndarray) -> list[int]:
    n = len(ring)
    out = []
    for i in range(n):
        e_in, e_out = ring[i] - ring[i - 1], ring[(i + 1) % n] - ring[i]
        if cross2(e_in, e_out) / (np.linalg.norm(e_in) * np.linalg.norm(e_out)) < -1e-12:
            out.append(i)
    return out


def _in_wedge(ring: np.ndarray, i: int, d: np.ndarray) -> bool:
    """Direction d from reflex vertex i splits its angle into two angles <= π."""
    n = len(ring)
    e_in, e_out = ring[i] - ring[i - 1], ring[(i + 1) % n] - ring[i]
    lin, lout, ld = np.linalg.norm(e_in), np.linalg.norm(e_out), np.linalg.norm(d)
    return cross2(e_in, d) / (lin * ld) >= -1e-12 and cross2(d, -e_out) / (lout * ld) >= -1e-12


def _cuts_from(ring: np.ndarray, i: int, reflex: list[int]):
    """Candidate cuts (score, length, end point, ends at a vertex?, vertex/edge index)."""
    n = len(ring)
    v = ring[i]
    e_in, e_out = v - ring[i - 1], ring[(i + 1) % n] - v
    for d in (e_in, -e_out):
        hit = _ray_hit(ring, i, d / np.linalg.norm(d))
        if hit is None:
            continue
        point, at_vertex, k = hit
        score = 1 + int(at_vertex and k in reflex and _in_wedge(ring, k, v - ring[k]))
        yield score, float(np.linalg.norm(point - v)), point, at_vertex, k
    for j in reflex:
        if j == i or abs(j - i) in (1, n - 1):
            continue
        d = ring[j] - v
        if not (_in_wedge(ring, i, d) and _in_wedge(ring, j, -d)):
            continue
        if _segment_inside(ring, i, j):
            yield 2, float(np.linalg.norm(d)), ring[j].copy(), True, j


def _ray_hit(ring: np.ndarray, i: int, d: np.ndarray):
    """First boundary point hit by the ray v_i + t d (t > 0), as (point, at_vertex, index)."""
    n = len(ring)
    v = ring[i]
    best_t, best = np.inf, None
    for k in range(n):
        if k == i or (k + 1) % n == i:
            continue
        p, q = ring[k], ring[(k + 1) % n]
        e = q - p
        denom = cross2(d, e)
        if abs(denom) < 1e-15:
            continue
        t = cross2(p - v, e) / denom
        u = cross2(p - v, d) / denom
        if t <= 1e-12 or u < -1e-12 or u > 1.0 + 1e-12 or t >= best_t:
            continue
        best_t = t
        scale = max(float(np.linalg.norm(e)), 1e-300)
        if u * scale <= 1e-10:
            best = (p.copy(), True, k)
        elif (1.0 - u) * scale <= 1e-10:
            best = (q.copy(), True, (k + 1) % n)
        else:
            best = (v + t * d, False, k)
    return best


def _segment_inside(ring: np.ndarray, i: int, j: int) -> bool:
    """The diagonal v_i v_j crosses no edge and its midpoint is inside the polygon."""
    a, b = ring[i], ring[j]
    n = len(ring)
    for k in range(n):
        if k in (i, j) or (k + 1) % n in (i, j):
            continue
        p, q = ring[k], ring[(k + 1) % n]
        d1, d2 = cross2(b - a, p - a), cross2(b - a, q - a)
        d3, d4 = cross2(q - p, a - p), cross2(q - p, b - p)
        if d1 * d2 <= 0.0 and d3 * d4 <= 0.0:
            return False
    from shapely.geometry import Point

    return Polygon(ring).contains(Point(0.5 * (a + b)))


def _split(ring, i, point, at_vertex, k):
    """The two rings on either side of the cut from vertex i to `point`."""
    n = len(ring)
    if at_vertex:
        j = k
        verts = list(ring)
    else:  # insert the hit point after vertex k
        verts = list(ring[: k + 1]) + [point] + list(ring[k + 1 :])
        j = k + 1
        if i > k:
            i += 1
        n += 1
    if i < j:
        a = verts[i : j + 1]
        b = verts[j:] + verts[: i + 1]
    else:
        a = verts[i:] + verts[: j + 1]
        b = verts[j : i + 1]
    return np.array(a), np.array(b)
