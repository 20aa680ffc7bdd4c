"""Random simple polygons after Auer & Held's RPG heuristics, as commonly parametrised.

A star-shaped polygon around a centre: `n` angular steps drawn uniformly from
`2π/n · [1 − irregularity, 1 + irregularity]` and renormalised to sum 2π, radii drawn from a
normal distribution `N(avg_radius, (spikiness · avg_radius)^2)` clipped to
`[0.1, 2] · avg_radius`. Vertices at strictly increasing angles with positive radii, so the
polygon is simple; it is still checked, and redrawn from the same generator in the rare
case it is not. Reproducible: the same `numpy.random.Generator` state gives the same polygon.
"""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import Polygon

from certgrasp_ros.errors import InputError


def random_polygon(
    rng: np.random.Generator,
    n_vertices: int,
    avg_radius: float,
    irregularity: float = 0.3,
    spikiness: float = 0.2,
    center: tuple[float, float] = (0.0, 0.0),
    max_tries: int = 100,
) -> np.ndarray:
    """A simple polygon, CCW vertices (n, 2), drawn from `rng` (see the module doc)."""
    if n_vertices < 3:
        raise InputError(f"random polygon needs >= 3 vertices, got {n_vertices}")
    if not 0.0 <= irregularity <= 1.0 or not 0.0 <= spikiness <= 1.0:
        raise InputError("irregularity and spikiness must be in [0, 1]")
    if not avg_radius > 0.0:
        raise InputError(f"average radius must be > 0, got {avg_radius}")
    for _ in range(max_tries):
        mean_step = 2.0 * math.pi / n_vertices
        steps = rng.uniform(
            mean_step * (1.0 - irregularity), mean_step * (1.0 + irregularity), n_vertices
        )
        steps *= 2.0 * math.pi / steps.sum()
        start = rng.uniform(0.0, 2.0 * math.pi)
        angles = start + np.concatenate([[0.0], np.cumsum(steps[:-1])])
        radii = np.clip(
            rng.normal(avg_radius, spikiness * avg_radius, n_vertices),
            0.1 * avg_radius,
            2.0 * avg_radius,
        )
        pts = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
        pts += np.asarray(center, dtype=float)
        poly = Polygon(pts)
        if poly.is_valid and poly.area > 0.0:
            return pts
    raise RuntimeError("random_polygon: no simple polygon in max_tries draws")


def interior_angles(vertices: np.ndarray) -> np.ndarray:
    """Interior angle at each vertex (rad) of a CCW simple polygon; > π at reflex vertices."""
    v = np.asarray(vertices, dtype=float)
    prev = np.roll(v, 1, axis=0) - v
    nxt = np.roll(v, -1, axis=0) - v
    ang = np.arctan2(prev[:, 1], prev[:, 0]) - np.arctan2(nxt[:, 1], nxt[:, 0])
    return np.mod(ang, 2.0 * math.pi)


def area_centroid(vertices: np.ndarray) -> np.ndarray:
    """The area centroid of a simple polygon (either orientation)."""
    c = Polygon(vertices).centroid
    return np.array([c.x, c.y])
