"""Small convex-polygon tools in NumPy: half-plane form, exact offsets, disc sums.

The verifier does its own geometry (independent of certgrasp_ros.geometry) so that a bug
in the planner's geometry cannot leak into a verdict. Everything here is exact up to
floating point, and every approximation states its direction (inner or outer).
"""

from __future__ import annotations

import math

import numpy as np


def rotation(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def halfplanes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals N (m,2) and offsets b (m,) with polygon = {x : N x <= b}.

    `vertices` must be a CCW convex polygon without repeated vertices.
    """
    e = np.roll(vertices, -1, axis=0) - vertices
    n = np.column_stack([e[:, 1], -e[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return n, np.einsum("ij,ij->i", n, vertices)


def clip_halfplanes(normals: np.ndarray, offsets: np.ndarray, bound: float) -> np.ndarray:
    """Vertices (CCW) of {x : normals x <= offsets} inside the square |x|,|y| <= bound.

    Sutherland-Hodgman clipping of the square; returns an empty (0,2) array if the set is
    empty or has no area. Used for precomputation only (not in the inner loops).
    """
    poly = np.array([[-bound, -bound], [bound, -bound], [bound, bound], [-bound, bound]], float)
    for n, b in zip(normals, offsets, strict=True):
        if len(poly) == 0:
            break
        d = poly @ n - b
        inside = d <= 0
        if inside.all():
            continue
        out = []
        k = len(poly)
        for i in range(k):
            j = (i + 1) % k
            if inside[i]:
                out.append(poly[i])
            if inside[i] != inside[j]:
                t = d[i] / (d[i] - d[j])
                out.append(poly[i] + t * (poly[j] - poly[i]))
        poly = np.array(out) if out else np.zeros((0, 2))
    if len(poly) < 3 or polygon_area(poly) <= 0.0:
        return np.zeros((0, 2))
    return _dedupe(poly)


def offset_polygon(vertices: np.ndarray, distance: float) -> np.ndarray:
    """Move every edge of a convex polygon outward by `distance` (inward if negative).

    Inward this is the exact erosion P ⊖ disc(|distance|). Outward it is a superset of
    P ⊕ disc(distance) (the corners are sharp instead of round).
    """
    n, b = halfplanes(vertices)
    bound = float(np.max(np.abs(vertices))) + abs(distance) * 4 + 1.0
    return clip_halfplanes(n, b + distance, bound)


def disc_sum_inner(vertices: np.ndarray, radius: float, max_step: float) -> np.ndarray:
    """An inner polygon of P ⊕ disc(radius): P's edges moved out by exactly `radius`,
    corners rounded by chords inscribed in the arcs (every vertex lies on the true boundary,
    so the convex hull is inside). Chords span at most `max_step` radians.
    """
    if radius <= 0:
        return vertices.copy()
    n, _ = halfplanes(vertices)
    out = []
    k = len(vertices)
    for i in range(k):
        a0 = math.atan2(n[i - 1, 1], n[i - 1, 0])  # normal of the edge ending at vertex i
        a1 = math.atan2(n[i, 1], n[i, 0])  # normal of the edge starting at vertex i
        sweep = (a1 - a0) % (2 * math.pi)
        steps = max(1, math.ceil(sweep / max_step - 1e-9))
        for s in range(steps + 1):
            a = a0 + sweep * s / steps
            out.append(vertices[i] + radius * np.array([math.cos(a), math.sin(a)]))
    return _dedupe(np.array(out))


def chord_sagitta(radius: float, max_step: float) -> float:
    """Largest distance between an arc of `radius` and its chord spanning <= max_step."""
    return radius * (1.0 - math.cos(max_step / 2.0))


def polygon_area(vertices: np.ndarray) -> float:
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _dedupe(poly: np.ndarray, tol: float = 1e-13) -> np.ndarray:
    keep = np.linalg.norm(poly - np.roll(poly, 1, axis=0), axis=1) > tol
    return poly[keep] if keep.sum() >= 3 else np.zeros((0, 2))
