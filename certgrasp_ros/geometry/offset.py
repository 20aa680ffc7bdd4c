"""Finger-radius offset: convex pieces of O ⊕ disc(r), polygonal, from outside or inside.

A disc finger of radius r at p hits O iff the point p hits O ⊕ disc(r), so planning with
point fingers against the offset object is exact up to the arc approximation. Offsetting
each convex piece separately is exact for the union (Minkowski sums distribute over
unions). Every facet is offset by exactly r in both modes (contacts stay exact); only the
arcs at convex vertices differ:
- "outer": arc replaced by tangent segments (circumscribed): contains the true offset,
  so free space computed from it is truly free;
- "inner": arc replaced by chords (inscribed): contained in the true offset.
"""

from __future__ import annotations

import math

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.geometry.polygon_ops import as_ccw, remove_collinear

MODES = ("outer", "inner")


def offset_piece(
    piece: np.ndarray, radius: float, segments_per_quarter: int = 4, mode: str = "outer"
) -> np.ndarray:
    """One convex CCW piece grown by `radius`; arcs split so each spans <= 90°/segments."""
    v = as_ccw(np.asarray(piece, dtype=float))
    if radius == 0.0:
        return v.copy()
    n = len(v)
    d = np.roll(v, -1, axis=0) - v
    edge_angle = np.arctan2(-d[:, 0], d[:, 1])  # angle of outward normal (d_y, -d_x)
    step_max = (math.pi / 2.0) / segments_per_quarter
    out: list[np.ndarray] = []
    for i in range(n):
        a_in = edge_angle[i - 1]  # normal of the edge arriving at v[i]
        turn = (edge_angle[i] - a_in) % (2.0 * math.pi)
        if turn > math.pi:  # numerically reflex (collinear): no arc
            turn = 0.0
        k = max(1, math.ceil(turn / step_max - 1e-9))
        delta = turn / k
        if mode == "outer":
            rho = radius / math.cos(delta / 2.0)
            angles = a_in + delta * (np.arange(k) + 0.5)
        else:
            rho = radius
            angles = a_in + delta * np.arange(k + 1)
        out.extend(v[i] + rho * np.column_stack([np.cos(angles), np.sin(angles)]))
    return remove_collinear(np.array(out), tol=1e-12)


def offset_pieces(
    pieces: list[np.ndarray],
    radius: float,
    segments_per_quarter: int = 4,
    mode: str = "outer",
) -> list[np.ndarray]:
    """Convex pieces whose union approximates O ⊕ disc(radius) (see module doc for `mode`).

    Radius 0 returns copies of the pieces unchanged.
    """
    if not math.isfinite(radius) or radius < 0.0:
        raise InputError(f"finger radius {radius} must be a finite number >= 0 (metres)")
    if mode not in MODES:
        raise InputError(f"offset mode '{mode}' must be one of {', '.join(MODES)}")
    if int(segments_per_quarter) < 1:
        raise InputError("segments_per_quarter must be >= 1")
    return [offset_piece(p, radius, int(segments_per_quarter), mode) for p in pieces]
