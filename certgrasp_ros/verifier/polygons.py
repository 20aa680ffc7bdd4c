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


MIN_TURN = 1e-6  # rad: sin of the smallest turn between consecutive lines that makes a corner


def intersect_sorted_halfplanes(
    normals: np.ndarray, offsets: np.ndarray, tol: float = 1e-11
) -> tuple[np.ndarray, np.ndarray]:
    """Corners of {x : normals[b, k] . x <= offsets[b, k] for all k}, for a batch b.

    normals (B, K, 2): per row, unit vectors in strictly increasing angle once around the
    circle; offsets (B, K). Redundant half-planes are dropped a few at a
    time: k goes when the corner of its two active neighbours already satisfies it (its
    normal lies between theirs, so it contains their intersection), never together with a
    neighbour that justifies it. The corners of consecutive remaining lines are the polygon
    when each turn is less than half a turn and every edge runs forward along its line
    (within `tol`): a convex polygon is the intersection of its edges' half-planes.
    Returns (corners (B, K, 2), kept (B, K)): row b's polygon is corners[b][kept[b]], CCW;
    a row with nothing kept is empty, has no area, or failed those checks, which is the
    cautious answer for the caller (its sure obstacle only shrinks).
    """
    bsz, k = offsets.shape
    base = (np.arange(bsz) * k)[:, None]
    nx, ny, off = (
        np.ascontiguousarray(a).ravel() for a in (normals[..., 0], normals[..., 1], offsets)
    )
    ar = np.arange(k)[None, :]
    active = np.ones((bsz, k), bool)
    while True:
        prev, nxt = _neighbours(active)
        x, y, ok = _corners(nx, ny, off, base + prev, base + nxt)
        slack = normals[..., 0] * x + normals[..., 1] * y - offsets
        redundant = active & ok & (slack <= 0.0) & (prev != ar) & (prev != nxt)
        # only the first of a run of redundant ones: each removed one keeps both neighbours
        # that justify it
        drop = redundant & ~np.take(redundant.ravel(), base + prev)
        if not drop.any():
            break  # prev and nxt are those of the final active set
        active &= ~drop
    x, y, ok = _corners(nx, ny, off, base + ar, base + nxt)
    # edge k runs from corner prev(k) to corner k along t_k = (-n_y, n_x)
    px, py = np.take(x.ravel(), base + prev), np.take(y.ravel(), base + prev)
    length = (x - px) * -normals[..., 1] + (y - py) * normals[..., 0]
    good = ok & (length >= -tol)
    valid = (active.sum(axis=1) >= 3) & np.all(good | ~active, axis=1)
    corners = np.stack([x, y], axis=-1)
    cx, cy = np.where(active, x, 0.0), np.where(active, y, 0.0)
    qx, qy = np.take(cx.ravel(), base + nxt), np.take(cy.ravel(), base + nxt)
    valid &= np.sum(np.where(active, cx * qy - qx * cy, 0.0), axis=1) > 0.0  # area
    return corners, active & valid[:, None]


def _neighbours(active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per (b, k): the nearest active index before and after k, cyclically."""
    k = active.shape[1]
    both = np.concatenate([active, active], axis=1)
    idx = np.arange(2 * k)[None, :]
    before = np.maximum.accumulate(np.where(both, idx, -1), axis=1)[:, k - 1 : 2 * k - 1] % k
    after = np.minimum.accumulate(np.where(both, idx, 2 * k)[:, ::-1], axis=1)[:, ::-1]
    return before, after[:, 1 : k + 1] % k


def _corners(nx, ny, off, i, j) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Intersection (x, y) of lines i and j (flat indices into the raveled batch), and
    whether the turn from normal i to normal j is more than MIN_TURN and less than half a
    turn."""
    ax, ay, bi = np.take(nx, i), np.take(ny, i), np.take(off, i)
    cx, cy, bj = np.take(nx, j), np.take(ny, j), np.take(off, j)
    det = ax * cy - ay * cx
    # turns below MIN_TURN count as parallel: a corner of lines at least that far apart
    # is rounded by ~1e-10 m at most (coordinates ~0.1 m), far inside the caller's margins
    ok = det > MIN_TURN
    safe = np.where(ok, det, 1.0)
    return (bi * cy - bj * ay) / safe, (ax * bj - cx * bi) / safe, ok
