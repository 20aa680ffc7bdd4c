"""Small exact-ish operations on vertex arrays that the other geometry modules share.

Shapely is used for unions and differences; the operations here are the ones that must be
fast (called per region, per piece) or that need a documented tolerance.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.polygon import orient

# Geometric tolerance in metres. Objects are 5 mm .. 2 m, so 1e-9 m is far below anything
# physical and far above float noise of shapely's overlay on centimetre coordinates.
LENGTH_TOL = 1e-9


def signed_area(vertices: np.ndarray) -> float:
    """Shoelace area, positive for counter-clockwise vertices."""
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(x[:-1] @ y[1:] - x[1:] @ y[:-1] + x[-1] * y[0] - x[0] * y[-1])


def as_ccw(vertices: np.ndarray) -> np.ndarray:
    """The same ring, counter-clockwise."""
    return vertices if signed_area(vertices) >= 0.0 else vertices[::-1].copy()


def remove_duplicates(vertices: np.ndarray, tol: float = LENGTH_TOL) -> np.ndarray:
    """Drop consecutive repeated vertices (including a repeated closing vertex)."""
    pts = np.asarray(vertices, dtype=float)
    if len(pts) == 0:
        return pts.reshape(0, 2)
    keep = [pts[0]]
    for p in pts[1:]:
        if np.linalg.norm(p - keep[-1]) > tol:
            keep.append(p)
    while len(keep) > 1 and np.linalg.norm(keep[-1] - keep[0]) <= tol:
        keep.pop()
    return np.array(keep, dtype=float).reshape(-1, 2)


def remove_collinear(vertices: np.ndarray, tol: float = LENGTH_TOL) -> np.ndarray:
    """Drop vertices where the ring goes straight on (distance to the chord <= tol).

    Only straight-through vertices are removed; a vertex where the ring turns back on itself
    (a zero-width spike) is kept, so validation can still report it as self-intersecting.
    """
    pts = remove_duplicates(vertices, tol)
    changed = True
    while changed and len(pts) > 3:
        changed = False
        n = len(pts)
        for i in range(n):
            a, b, c = pts[i - 1], pts[i], pts[(i + 1) % n]
            ac = c - a
            lac = np.linalg.norm(ac)
            if lac <= tol:
                continue
            dist = abs(cross2(ac, b - a)) / lac
            if dist <= tol and np.dot(b - a, c - b) > 0.0:
                pts = np.delete(pts, i, axis=0)
                changed = True
                break
    return pts


def cross2(u: np.ndarray, v: np.ndarray) -> float:
    return float(u[0] * v[1] - u[1] * v[0])


def is_convex_ccw(vertices: np.ndarray, tol: float = LENGTH_TOL) -> bool:
    """True when the CCW ring turns left (or goes straight within tol) at every vertex."""
    n = len(vertices)
    if n < 3:
        return False
    for i in range(n):
        a, b, c = vertices[i - 1], vertices[i], vertices[(i + 1) % n]
        ab = b - a
        lab = np.linalg.norm(ab)
        if lab == 0.0:
            continue
        # signed distance of c from the line a->b; negative = right turn (reflex)
        if cross2(ab, c - b) / lab < -tol:
            return False
    return signed_area(vertices) > 0.0


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Andrew's monotone chain; CCW, collinear points removed."""
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)
    if len(pts) <= 2:
        return pts
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    pts = pts[order]

    def half(seq: np.ndarray) -> list[np.ndarray]:
        chain: list[np.ndarray] = []
        for p in seq:
            while len(chain) >= 2 and cross2(chain[-1] - chain[-2], p - chain[-1]) <= 0.0:
                chain.pop()
            chain.append(p)
        return chain

    lower = half(pts)
    upper = half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def clip_halfplane(vertices: np.ndarray, a: np.ndarray, b: float) -> np.ndarray:
    """Convex polygon ∩ {x : a·x <= b} (Sutherland–Hodgman against one line)."""
    n = len(vertices)
    if n == 0:
        return vertices
    s = vertices @ a - b
    if np.all(s <= 0.0):
        return vertices
    if np.all(s >= 0.0):
        return np.zeros((0, 2))
    out: list[np.ndarray] = []
    for i in range(n):
        j = (i + 1) % n
        si, sj = s[i], s[j]
        if si <= 0.0:
            out.append(vertices[i])
        if (si < 0.0 < sj) or (sj < 0.0 < si):
            out.append(vertices[i] + (si / (si - sj)) * (vertices[j] - vertices[i]))
    if len(out) < 3:
        return np.zeros((0, 2))
    pts = np.array(out)
    step = np.linalg.norm(pts - np.roll(pts, 1, axis=0), axis=1)
    pts = pts[step > 1e-15]
    return pts if len(pts) >= 3 else np.zeros((0, 2))


def ring_edges(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points of every edge of a closed ring."""
    return vertices, np.concatenate((vertices[1:], vertices[:1]))


def to_polygon(vertices: np.ndarray) -> Polygon:
    return Polygon(np.asarray(vertices, dtype=float))


def polygon_parts(geom) -> list[Polygon]:
    """The polygons of a (Multi)Polygon or GeometryCollection, dropping lower dimensions."""
    if geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    if isinstance(geom, MultiPolygon):
        return list(geom.geoms)
    return [g for part in getattr(geom, "geoms", []) for g in polygon_parts(part)]


def union_of(vertex_arrays: list[np.ndarray]):
    """Shapely union of convex vertex arrays, exterior rings CCW."""
    geom = shapely.union_all([to_polygon(v) for v in vertex_arrays])
    if isinstance(geom, Polygon):
        return orient(geom, 1.0)
    parts = polygon_parts(geom)
    return MultiPolygon([orient(p, 1.0) for p in parts])


def ring_array(ring) -> np.ndarray:
    """A shapely ring's coordinates without the repeated closing vertex."""
    return np.asarray(ring.coords, dtype=float)[:-1, :2]
