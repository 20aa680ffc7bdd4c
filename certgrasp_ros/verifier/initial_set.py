"""The certified initial set Q0: an UNDER-approximation of the caging component at τ = 0.

Per orientation interval I_k the obstacles are dilated to cover every orientation of the
interval (cspace_cells.dilated_obstacles), so a point of the complement is free for every
θ ∈ I_k. The components of these certain-free sets that are linked, interval to interval,
to the one containing the goal q* = (0, 0, 0) form a connected set of free poses containing
q*, hence lie inside the caging component: every pose in Q0 is truly caged at τ = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Polygon

from certgrasp_ros.verifier.cspace_cells import (
    ORIGIN,
    PieceSet,
    components,
    dilated_obstacles,
    slice_obstacles,
)


@dataclass
class InitialSet:
    dtheta: float
    regions: dict[int, list[Polygon]] = field(default_factory=dict)  # k -> certain-free parts
    area_at_theta0: float = 0.0
    slice_theta0: Polygon | None = None  # exact θ = 0 component containing q*
    inner_box: tuple[tuple[float, float], tuple[float, float], tuple[float, float]] | None = None

    @property
    def empty(self) -> bool:
        return not self.regions

    def theta_range(self) -> tuple[float, float]:
        if not self.regions:
            return (0.0, 0.0)
        ks = sorted(self.regions)
        return ks[0] * self.dtheta, (ks[-1] + 1) * self.dtheta

    def goal_theta_range(self) -> tuple[float, float]:
        """The orientations at which the goal POSITION itself is in Q0 (contiguous around 0).

        `theta_range` is the extent of the whole set, whose slices far from θ = 0 may hold
        only poses shifted away from the goal; this is what a user placing the object at
        the goal position with an orientation error can rely on."""

        def holds(k: int) -> bool:
            return any(r.covers(ORIGIN) for r in self.regions.get(k, []))

        hi = 0
        while holds(hi):
            hi += 1
        lo = -1
        while holds(lo):
            lo -= 1
        return (lo + 1) * self.dtheta, hi * self.dtheta

    def holds_box(self, box: tuple[float, ...]) -> bool:
        """Whether every pose of the box (x1, x2, y1, y2 in m, θ1, θ2 in rad) is in Q0.

        Exact for this under-approximation: the box's rectangle must lie in the certified
        parts of every orientation interval the box's θ range meets."""
        x1, x2, y1, y2, t1, t2 = box
        if self.empty or x1 > x2 or y1 > y2 or t1 > t2:
            return False
        rect = shapely.MultiPoint([(x1, y1), (x2, y2)]).envelope  # a point or line if flat
        k_lo = math.floor(t1 / self.dtheta + 1e-9)
        k_hi = max(k_lo, math.ceil(t2 / self.dtheta - 1e-9) - 1)
        for k in range(k_lo, k_hi + 1):
            parts = self.regions.get(k)
            if not parts or not shapely.union_all(parts).covers(rect):
                return False
        return True

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """n poses (x, y, θ) drawn uniformly (by area × Δθ) from Q0, by rejection."""
        if self.empty or n <= 0:
            return np.zeros((0, 3))
        parts = [(k, r) for k, rs in sorted(self.regions.items()) for r in rs]
        areas = np.array([r.area for _, r in parts])
        if areas.sum() <= 0:
            return np.zeros((0, 3))
        out = []
        picks = rng.choice(len(parts), size=n, p=areas / areas.sum())
        for idx in picks:
            k, region = parts[idx]
            x0, y0, x1, y1 = region.bounds
            for _ in range(1000):
                x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
                if region.covers(shapely.Point(x, y)):
                    th = rng.uniform(k * self.dtheta, (k + 1) * self.dtheta)
                    out.append((x, y, th))
                    break
        return np.array(out).reshape(-1, 3)


def certified_initial_set(
    ps: PieceSet, fingers: np.ndarray, dtheta: float, k_limits: tuple[int, int]
) -> InitialSet:
    """Q0 for finger positions `fingers` (τ = 0), searching k within k_limits (inclusive)."""
    q0 = InitialSet(dtheta=dtheta)
    exact = components(slice_obstacles(ps, fingers, 0.0))
    for hole in exact.holes:
        if hole.covers(ORIGIN):
            q0.slice_theta0 = hole
            q0.area_at_theta0 = float(hole.area)
    lo, hi = k_limits
    ks = list(range(lo, hi + 1))
    cells = dict(
        zip(ks, (components(u) for u in dilated_obstacles(ps, fingers, dtheta, ks)), strict=True)
    )
    frontier = []
    for k in (-1, 0):
        if k in cells:
            for h, region in enumerate(cells[k].holes):
                if region.covers(ORIGIN):
                    frontier.append((k, h))
    seen = set(frontier)
    while frontier:
        k, h = frontier.pop()
        region = cells[k].holes[h]
        for nk in (k - 1, k + 1):
            if nk not in cells:
                continue
            for h2, other in enumerate(cells[nk].holes):
                if (nk, h2) not in seen and other.intersects(region):
                    seen.add((nk, h2))
                    frontier.append((nk, h2))
    for k, h in sorted(seen):
        q0.regions.setdefault(k, []).append(cells[k].holes[h])
    q0.inner_box = _best_inner_box(q0)
    return q0


def _best_inner_box(q0: InitialSet):
    """Largest volume box [x1,x2]×[y1,y2]×[-T,T] inside Q0, over symmetric T on the grid."""
    if q0.empty:
        return None
    best, best_vol = None, 0.0
    n = 1
    while (-n in q0.regions) and (n - 1 in q0.regions):
        common = None
        for k in range(-n, n):
            part = shapely.union_all(q0.regions[k])
            common = part if common is None else common.intersection(part)
        if common is None or common.is_empty:
            break
        rect = largest_box(common)
        if rect is not None:
            (x1, y1, x2, y2) = rect
            vol = (x2 - x1) * (y2 - y1) * 2 * n * q0.dtheta
            if vol > best_vol:
                best_vol = vol
                best = ((x1, x2), (y1, y2), (-n * q0.dtheta, n * q0.dtheta))
        n += 1 if n < 4 else max(1, n // 4)
    return best


def largest_box(region, grid: int = 40) -> tuple[float, float, float, float] | None:
    """A large axis-aligned rectangle inside `region`: the largest block of grid cells that
    lie entirely inside it (so the block is inside, exactly), found with the histogram
    method. Returns (x1, y1, x2, y2) or None.
    """
    if region.is_empty or region.area <= 0:
        return None
    x0, y0, x1, y1 = region.bounds
    xs, ys = np.linspace(x0, x1, grid + 1), np.linspace(y0, y1, grid + 1)
    gx, gy = np.meshgrid(np.arange(grid), np.arange(grid))  # [row j (y), col i (x)]
    boxes = shapely.box(xs[gx], ys[gy], xs[gx + 1], ys[gy + 1])
    shapely.prepare(region)
    inside = shapely.contains(region, boxes)  # [row j (y), col i (x)]
    best, best_area = None, 0.0
    heights = np.zeros(grid, dtype=int)
    for j in range(grid):
        heights = np.where(inside[j], heights + 1, 0)
        stack: list[int] = []
        for i in range(grid + 1):
            h = heights[i] if i < grid else 0
            while stack and heights[stack[-1]] >= h:
                top = stack.pop()
                left = stack[-1] + 1 if stack else 0
                height = heights[top]
                if height == 0:
                    continue
                area = (xs[i] - xs[left]) * (ys[j + 1] - ys[j + 1 - height])
                if area > best_area:
                    best_area = area
                    best = (xs[left], ys[j + 1 - height], xs[i], ys[j + 1])
            stack.append(i)
    return best
