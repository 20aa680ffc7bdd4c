"""Minkowski sums/differences of convex polygons and their half-plane form.

Two C-obstacle pieces `p_i - R(θ) P_a` and `p_j - R(θ) P_b` overlap iff
`p_j - p_i ∈ R(θ) (P_a ⊕ (−P_b))`, so the planner needs `minkowski_difference(P_a, P_b)`
once per piece pair, as half-planes `A x <= b`.
"""

from __future__ import annotations

import numpy as np

from certgrasp_ros.geometry.polygon_ops import as_ccw, remove_collinear


def minkowski_sum(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """P ⊕ Q for convex polygons, CCW, by merging edges in angle order (O(n + m))."""
    p = _start_lowest(as_ccw(np.asarray(p, dtype=float)))
    q = _start_lowest(as_ccw(np.asarray(q, dtype=float)))
    n, m = len(p), len(q)
    pe = np.roll(p, -1, axis=0) - p  # edge vectors, CCW, starting at the lowest vertex
    qe = np.roll(q, -1, axis=0) - q
    out = []
    i = j = 0
    while i < n or j < m:
        out.append(p[i % n] + q[j % m])
        if i == n:
            j += 1
            continue
        if j == m:
            i += 1
            continue
        a, b = pe[i], qe[j]
        cross = a[0] * b[1] - a[1] * b[0]
        scale = 1e-12 * np.linalg.norm(a) * np.linalg.norm(b)
        if cross > scale:
            i += 1
        elif cross < -scale:
            j += 1
        else:
            i += 1
            j += 1
    return remove_collinear(np.array(out), tol=1e-12)


def minkowski_difference(pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
    """The convex polygon P_a ⊕ (−P_b) = {x − y : x ∈ P_a, y ∈ P_b}, CCW vertices."""
    return minkowski_sum(pa, -np.asarray(pb, dtype=float))


def halfplanes(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) with unit outward rows such that the convex CCW polygon is {x : A x <= b}."""
    v = np.asarray(poly, dtype=float)
    d = np.concatenate((v[1:], v[:1])) - v
    lengths = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
    keep = lengths > 0.0
    normals = np.empty((int(keep.sum()), 2))
    normals[:, 0] = d[keep, 1] / lengths[keep]
    normals[:, 1] = -d[keep, 0] / lengths[keep]
    b = normals[:, 0] * v[keep, 0] + normals[:, 1] * v[keep, 1]
    return normals, b


def _start_lowest(v: np.ndarray) -> np.ndarray:
    k = int(np.lexsort((v[:, 0], v[:, 1]))[0])  # lowest y, then lowest x
    return np.roll(v, -k, axis=0)


def pairwise_differences(
    pieces_a: list[np.ndarray], pieces_b: list[np.ndarray] | None = None
) -> dict[tuple[int, int], np.ndarray]:
    """`{(a, b): P_a ⊕ (−P_b)}` for every piece pair (pieces_b defaults to pieces_a)."""
    pieces_b = pieces_a if pieces_b is None else pieces_b
    return {
        (a, b): minkowski_difference(pa, pb)
        for a, pa in enumerate(pieces_a)
        for b, pb in enumerate(pieces_b)
    }
