"""A cover of the fingers' free workspace `box \\ interior(O ⊕ disc(r))` by few convex regions.

The MIQP assigns each finger one convex region per time step (binaries N x R x N_T), so R
should be small; regions may overlap. Construction (all obstacles are the OUTER offset
pieces, so every region is truly free for a disc finger):

1. For each boundary edge of the offset object (longest first, skipped when already
   covered), grow a region from that edge: start with the box and, for every offset piece
   that still overlaps it (nearest first), cut with the separating line that keeps the most
   area (candidate directions: the piece's edge normals and the seed's normal; the
   separating-axis theorem says one of them works). For a convex object this yields exactly
   the facet half-planes ∩ box.
2. Whatever is still uncovered (rare: deep pockets, shadowed corners) is split into convex
   pieces, and each is grown the same way from the piece as seed.
3. Regions covered by the union of the others are dropped (smallest first).

Each region contains its seed and avoids every offset piece's interior, so the union is
inside the free space; step 2 makes it equal to it (checked in tests).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry import box as shapely_box
from shapely.geometry.polygon import orient

from certgrasp_ros.errors import InputError
from certgrasp_ros.geometry.decomposition import decompose
from certgrasp_ros.geometry.minkowski import halfplanes
from certgrasp_ros.geometry.offset import offset_pieces
from certgrasp_ros.geometry.polygon_ops import (
    clip_halfplane,
    polygon_parts,
    remove_collinear,
    ring_array,
    signed_area,
    to_polygon,
)

DEFAULT_MARGIN = 0.06  # m of workspace around the object's bounding box, each side
AREA_TOL = 1e-10  # m^2; leftovers smaller than this are overlay noise, not free space
SEP_TOL = 1e-10  # m; a seed touching an obstacle still counts as separated


@dataclass(frozen=True, eq=False)
class ConvexRegion:
    """A convex free region: CCW `vertices` (k, 2) and the same set as `A x <= b`."""

    vertices: np.ndarray
    A: np.ndarray
    b: np.ndarray

    @classmethod
    def from_vertices(cls, vertices: np.ndarray) -> ConvexRegion:
        v = remove_collinear(np.asarray(vertices, dtype=float), tol=1e-12)
        a, b = halfplanes(v)
        return cls(vertices=v, A=a, b=b)

    def contains(self, point, tol: float = 1e-9) -> bool:
        return bool(np.all(self.A @ np.asarray(point, dtype=float) <= self.b + tol))

    @property
    def area(self) -> float:
        return signed_area(self.vertices)


def default_box(obj, margin: float = DEFAULT_MARGIN) -> tuple[float, float, float, float]:
    """The object's bounding box grown by `margin` (m) on every side: (xmin, ymin, xmax, ymax)."""
    xmin, ymin, xmax, ymax = obj.polygon.bounds
    return (xmin - margin, ymin - margin, xmax + margin, ymax + margin)


def free_space_cover(
    obj,
    radius: float,
    box: tuple[float, float, float, float] | None = None,
    margin: float = DEFAULT_MARGIN,
    segments_per_quarter: int = 2,
) -> list[ConvexRegion]:
    """Few convex regions whose union is `box \\ interior(O ⊕ disc(radius))` (outer offset).

    `box` is (xmin, ymin, xmax, ymax) in the object frame; default: the object's bounding box
    grown by `margin` each side. `segments_per_quarter` sets the outer arc approximation
    (each arc segment adds a facet to cover, so fewer segments = fewer regions; the outer
    offset is at most r (1/cos(45°/segments) - 1) too large at convex corners).
    """
    box = default_box(obj, margin) if box is None else tuple(float(c) for c in box)
    if len(box) != 4 or not all(map(math.isfinite, box)) or box[0] >= box[2] or box[1] >= box[3]:
        raise InputError(f"workspace box {box} must be finite (xmin, ymin, xmax, ymax), min < max")
    obstacles = offset_pieces(obj.pieces, radius, segments_per_quarter, "outer")
    return cover_free_space(obstacles, box)


def free_space_polygon(obstacles: list[np.ndarray], box) -> shapely.Geometry:
    """box \\ interior(∪ obstacles) as a shapely geometry (the set the cover must equal)."""
    union = shapely.union_all([to_polygon(o) for o in obstacles])
    return shapely_box(*box).difference(union)


def cover_free_space(
    obstacles: list[np.ndarray], box, edge_seeds: bool = True, grow_rounds: int = 4
) -> list[ConvexRegion]:
    """The cover of `box \\ interior(∪ obstacles)` for convex CCW obstacle pieces.

    `edge_seeds=False` skips step 1 (regions grown only from pieces of the free space);
    `grow_rounds=0` skips growing in step 2 (the cover is then a convex partition of the
    free space). Both exist so that every step can be tested on its own.
    """
    box_poly = np.array([[box[0], box[1]], [box[2], box[1]], [box[2], box[3]], [box[0], box[3]]])
    obstacles = [np.asarray(o, dtype=float) for o in obstacles]
    obstacle_planes = [halfplanes(o) for o in obstacles]
    regions: list[_Region] = []

    # 1. one region per uncovered boundary edge of the offset object, longest first
    for a, b, normal in _seed_edges(obstacles, box) if edge_seeds else []:
        probes = _probe_points(a, b, normal)
        if any(r.contains_all(probes) for r in regions):
            continue
        seed = np.array([a, b])
        grown = _grow(seed, np.array([normal, -normal]), box_poly, obstacles, obstacle_planes)
        if grown is not None and signed_area(grown) > AREA_TOL:
            regions.append(_Region(grown, 0.5 * (probes[0] + probes[1])[None, :]))

    # 2. fill what is left, seeding with convex pieces of the leftover; the last round
    #    takes the leftover pieces as they are (they are free by construction)
    free = free_space_polygon(obstacles, box)
    rounds = max(0, int(grow_rounds))
    for round_ in range(rounds + 1):
        covered = shapely.union_all([r.shape for r in regions]) if regions else None
        left = free if covered is None else free.difference(covered)
        parts = [p for p in polygon_parts(left) if p.area > AREA_TOL]
        if not parts:
            break
        for part in sorted(parts, key=lambda p: -p.area):
            for seed in decompose(_clean(part)):
                if signed_area(seed) <= AREA_TOL or any(r.contains_all(seed) for r in regions):
                    continue
                grown = None
                if round_ < rounds:
                    seed_normals, _ = halfplanes(seed)
                    grown = _grow(seed, seed_normals, box_poly, obstacles, obstacle_planes)
                probes = seed.mean(axis=0)[None, :]
                regions.append(_Region(grown if grown is not None else seed, probes))

    # 3. drop regions the others already cover, smallest first
    return [ConvexRegion.from_vertices(r.vertices) for r in _prune(regions)]


class _Region:
    """Working record: vertices, half-planes, and a probe point just off its seed.

    The probe of an edge seed is off the edge's midpoint, which (for edges on the convex hull
    of the obstacles) only this region can contain, so pruning can skip it cheaply.
    """

    def __init__(self, vertices: np.ndarray, probes: np.ndarray):
        self.vertices = vertices
        self.A, self.b = halfplanes(vertices)
        self.probes = probes
        self.area = signed_area(vertices)
        self._shape: Polygon | None = None

    @property
    def shape(self) -> Polygon:
        if self._shape is None:
            self._shape = to_polygon(self.vertices)
        return self._shape

    def contains_all(self, points: np.ndarray, tol: float = 1e-12) -> bool:
        return bool(np.all(points @ self.A.T <= self.b + tol))


def _seed_edges(obstacles, box):
    """Boundary edges of the union of obstacles inside the box, with outward normals."""
    union = shapely.union_all([to_polygon(o) for o in obstacles])
    clip = shapely_box(*box)
    edges = []
    for part in polygon_parts(union):
        part = orient(part, 1.0)
        for ring in (part.exterior, *part.interiors):
            v = remove_collinear(ring_array(ring), tol=1e-10)
            for k in range(len(v)):
                a, b = v[k], v[(k + 1) % len(v)]
                seg = shapely.LineString([a, b]).intersection(clip)
                if seg.is_empty or seg.length <= 1e-9 or seg.geom_type != "LineString":
                    continue
                d = b - a
                normal = np.array([d[1], -d[0]]) / np.linalg.norm(d)
                ca, cb = np.asarray(seg.coords, dtype=float)[[0, -1]]
                edges.append((ca, cb, normal))
    edges.sort(key=lambda e: -float(np.linalg.norm(e[1] - e[0])))
    return edges


def _probe_points(a, b, normal, eps: float = 1e-7) -> np.ndarray:
    """Points just off the edge on its free side, near both ends."""
    d = b - a
    length = float(np.linalg.norm(d))
    t = min(eps, 0.25 * length) / length
    return np.array([a + t * d, b - t * d]) + eps * normal


def _grow(seed, seed_normals, box_poly, obstacles, obstacle_planes) -> np.ndarray | None:
    """Largest-area greedy convex region ⊇ seed inside the box avoiding obstacle interiors."""
    region = box_poly.copy()
    centre = seed.mean(axis=0)
    order = sorted(
        range(len(obstacles)),
        key=lambda j: float(np.min(np.sum((obstacles[j] - centre) ** 2, axis=1))),
    )
    seed_normals = np.asarray(seed_normals, dtype=float)
    for j in order:
        ob = obstacles[j]
        ob_a, ob_b = obstacle_planes[j]
        if not _overlaps(region, ob, ob_a, ob_b):
            continue
        directions = np.vstack([-ob_a, seed_normals])
        limits = (ob @ directions.T).min(axis=0)  # the obstacle starts at d·x = limit
        valid = (seed @ directions.T).max(axis=0) <= limits + SEP_TOL
        best, best_area = None, -1.0
        for d, limit in zip(directions[valid], limits[valid], strict=True):
            clipped = clip_halfplane(region, d, float(limit))
            area = signed_area(clipped) if len(clipped) else 0.0
            if area > best_area:
                best, best_area = clipped, area
        if best is None or len(best) < 3:
            return None
        region = best
    return region


def _overlaps(region: np.ndarray, obstacle: np.ndarray, ob_a: np.ndarray, ob_b: np.ndarray) -> bool:
    """Interiors of two convex CCW polygons overlap by more than SEP_TOL (separating axes)."""
    reg_a, reg_b = halfplanes(region)
    if np.any((obstacle @ reg_a.T).min(axis=0) >= reg_b - SEP_TOL):
        return False
    return not np.any((region @ ob_a.T).min(axis=0) >= ob_b - SEP_TOL)


def _clean(part: Polygon) -> Polygon:
    part = orient(part, 1.0)
    ext = remove_collinear(ring_array(part.exterior), tol=1e-10)
    holes = [remove_collinear(ring_array(h), tol=1e-10) for h in part.interiors]
    cleaned = Polygon(ext, [h for h in holes if len(h) >= 3])
    return cleaned if cleaned.is_valid else part


def _prune(regions: list[_Region]) -> list[_Region]:
    """Drop regions covered by the union of the others, smallest first.

    A region whose probe points (just off its seed) no other region contains is needed, so
    only the remaining candidates pay for an exact shapely check.
    """
    keep = sorted(regions, key=lambda r: r.area)
    i = 0
    while i < len(keep):
        others = [r for k, r in enumerate(keep) if k != i]
        probes = keep[i].probes
        probe_covered = all(any(o.contains_all(p[None, :]) for o in others) for p in probes)
        if (
            probe_covered
            and keep[i].shape.difference(shapely.union_all([o.shape for o in others])).area
            <= AREA_TOL
        ):
            del keep[i]
        else:
            i += 1
    return keep
