"""Free C-space of the object over cells (time interval × orientation interval), both ways.

Object pose q = (x, y, θ) places the object at R(θ)·O + (x, y). A disc finger of radius r
at p hits it iff p − (x, y) ∈ R(θ)·O_r with O_r = O ⊕ disc(r), so its C-obstacle in the
θ-slice is CO_i(θ) = p_i − R(θ)·O_r, a union of convex pieces p_i − R(θ)·P_a,r.

Two approximations per cell, each with a proof sketch:

* SURE obstacle (inside int CO at *every* (θ, τ) of the cell) ⇒ its complement, the
  "possible free space", contains every free pose of the cell. For a convex piece P and
  the cell [τa, τb] × [θk, θk+1] we take the intersection of the four corner copies
  p(τ) − R(θ)·(P ⊖ s) with s = ρ·(1 − cos(Δθ/2)) + margin, ρ = max |vertex| of P:
  - along τ the finger moves on a segment and P is convex: in both end copies ⇒ in all;
  - along θ the point R(−θ)y moves on an arc whose chord lies in P ⊖ s (convexity) and
    the arc is within the sagitta |y|·(1 − cos(Δθ/2)) <= s of its chord, so it stays in P.
  P itself is an INNER polygon of P ⊕ disc(r) (chords inscribed in the round corners).
  The margin (1 nm) keeps the sure set strictly inside the open obstacle, so two obstacles
  that merely touch never close a gap.
* CERTAIN-FREE space (free at every θ of an interval; used for Q0 at τ = 0): obstacles
  dilated to an OUTER polygon of ∪θ R(θ)·P_r, namely conv(R(θk)P⁺ ∪ R(θk+1)P⁺) with P⁺
  the inner disc sum moved out by the chord sagitta plus s.

Components of the possible free space are the holes of the shapely union (a hole minus the
islands inside it) and the unbounded outside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon

from certgrasp_ros.verifier.polygons import (
    chord_sagitta,
    disc_sum_inner,
    halfplanes,
    intersect_sorted_halfplanes,
    offset_polygon,
)

SURE_MARGIN = 1e-9  # m: keeps sure obstacles strictly inside the open C-obstacles
# rad: the half-plane path needs every interval this much wider than nothing and narrower
# than the piece's smallest turn between edges (its corners then are well conditioned)
TURN_GUARD = 1e-5
ORIGIN = Point(0.0, 0.0)


@dataclass
class Cell:
    """Components of one cell's free-space approximation.

    holes: bounded components (closed shapely polygons, prepared for fast tests).
    cover: union of the filled obstacle outlines; the outside component is its complement.
    """

    holes: list[Polygon]
    cover: Polygon | MultiPolygon | None

    def touches_outside(self, region: Polygon) -> bool:
        """Does the closed `region` meet the closure of the unbounded component?"""
        if self.cover is None or self.cover.is_empty:
            return True
        return not self.cover.contains_properly(region)

    def origin_outside(self) -> bool:
        return self.touches_outside(ORIGIN)


@dataclass
class PieceSet:
    """The object's pieces prepared for one orientation step Δθ."""

    sure: list[np.ndarray]  # inner pieces of O_r eroded by s_a (may be empty arrays)
    dilated: list[np.ndarray]  # outer pieces of O_r dilated by s_a (rotation sweep)
    outer: list[np.ndarray]  # outer polygons of P_a ⊕ disc(r) (no rotation sweep)
    rho: float  # max distance of a piece vertex (of O_r outer) from the object origin
    sweep: list[float] = field(default_factory=list)  # s_a used per piece
    # per sure piece: outward normals, offsets, smallest turn (rad) between consecutive edges
    sure_halfplanes: list[tuple[np.ndarray, np.ndarray, float]] = field(default_factory=list)


def prepare_pieces(
    pieces: list[np.ndarray], radius: float, dtheta: float, disc_step: float
) -> PieceSet:
    """Offset every piece by the finger radius, once, in both directions."""
    sure, dilated, outer, sweeps = [], [], [], []
    disc_sag = chord_sagitta(radius, disc_step)
    rho = 0.0
    for piece in pieces:
        inner = disc_sum_inner(piece, radius, disc_step)
        out = offset_polygon(inner, disc_sag) if radius > 0 else inner.copy()
        rho_in = float(np.max(np.linalg.norm(inner, axis=1)))
        rho_out = float(np.max(np.linalg.norm(out, axis=1)))
        s_in = rho_in * (1.0 - math.cos(dtheta / 2.0)) + SURE_MARGIN
        s_out = rho_out * (1.0 - math.cos(dtheta / 2.0)) + SURE_MARGIN
        sure.append(offset_polygon(inner, -s_in))
        dilated.append(offset_polygon(out, s_out))
        outer.append(out)
        sweeps.append(s_in)
        rho = max(rho, rho_out)
    return PieceSet(
        sure=sure,
        dilated=dilated,
        outer=outer,
        rho=rho,
        sweep=sweeps,
        sure_halfplanes=[_halfplanes_with_gap(v) for v in sure],
    )


def _halfplanes_with_gap(verts: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    if len(verts) < 3:
        return np.zeros((0, 2)), np.zeros(0), 0.0
    normals, offsets = halfplanes(verts)
    angles = np.arctan2(normals[:, 1], normals[:, 0])
    turns = np.mod(np.roll(angles, -1) - angles, 2.0 * math.pi)
    return normals, offsets, float(turns.min())


def _rotated(vertices: np.ndarray, thetas: np.ndarray) -> np.ndarray:
    """(len(thetas), m, 2): R(θ)·vertices for each θ."""
    c, s = np.cos(thetas)[:, None], np.sin(thetas)[:, None]
    x, y = vertices[None, :, 0], vertices[None, :, 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def _copies(p: np.ndarray, rv: np.ndarray) -> np.ndarray:
    """Polygons p_i − R(θ)V for every θ (axis 0) and finger i (axis 1), as shapely array."""
    coords = p[None, :, None, :] - rv[:, None, :, :]
    return shapely.polygons(coords.reshape(-1, rv.shape[1], 2)).reshape(rv.shape[0], p.shape[0])


def sure_obstacles(
    ps: PieceSet, pa: np.ndarray, pb: np.ndarray | None, dtheta: float, ks: list[int]
) -> list:
    """Union of the sure obstacles of cells ([τa, τb], [kΔθ, (k+1)Δθ]) for each k in ks.

    pa, pb: finger positions (N, 2) at the two ends of the time interval (pb None or equal
    to pa for an instant).
    """
    ks_arr = np.asarray(ks, dtype=float)
    return sure_obstacles_between(ps, pa, pb, ks_arr * dtheta, (ks_arr + 1.0) * dtheta)


def sure_obstacles_between(
    ps: PieceSet, pa: np.ndarray, pb: np.ndarray | None, th0: np.ndarray, th1: np.ndarray
) -> list:
    """Sure obstacles for orientation intervals [th0[i], th1[i]], each no wider than the Δθ
    the pieces were prepared for (a narrower interval only makes the erosion generous)."""
    moving = pb is not None and not np.array_equal(pa, pb)
    ends = pb if moving else None
    width = np.asarray(th1, float) - np.asarray(th0, float)
    parts = []
    for verts, (normals, offsets, gap) in zip(ps.sure, ps.sure_halfplanes, strict=True):
        if len(verts) < 3:
            continue
        if np.all((width > TURN_GUARD) & (width < gap - TURN_GUARD)):
            parts.append(_corner_copies(normals, offsets, pa, ends, th0, th1))
        else:
            parts.append(_corner_copies_by_overlay(verts, pa, ends, th0, th1))
    if not parts:
        return [Polygon() for _ in th0]
    stacked = np.concatenate(parts, axis=1)
    unions = shapely.union_all(stacked, axis=1)
    return [polygonal(u) for u in np.atleast_1d(unions)]


def _corner_copies(
    normals: np.ndarray,
    offsets: np.ndarray,
    pa: np.ndarray,
    pb: np.ndarray | None,
    th0: np.ndarray,
    th1: np.ndarray,
) -> np.ndarray:
    """(len(th0), fingers) shapely array: the intersection of the corner copies
    p(τ) − R(θ)P, τ ∈ {a, b}, θ ∈ {th0, th1}, of the piece P = {y : normals y <= offsets}.

    x ∈ p − R(θ)P iff (−R(θ)n)·x <= c + (−R(θ)n)·p for every edge (n, c): the two finger
    positions keep the normals and take the smaller offset, and the two angles interleave
    their normals (each interval is narrower than the piece's smallest turn between
    edges), so the 2m half-planes come in the same angular order for every copy.
    """
    th = np.stack([np.asarray(th0, float), np.asarray(th1, float)], axis=1)  # (T, 2)
    c, s = np.cos(th)[..., None], np.sin(th)[..., None]
    nx, ny = normals[:, 0], normals[:, 1]
    rot = -np.stack([c * nx - s * ny, s * nx + c * ny], axis=-1)  # (T, 2, m, 2)
    rot = rot.transpose(0, 2, 1, 3).reshape(th.shape[0], -1, 2)  # (T, 2m, 2)
    reach = np.einsum("tkj,fj->tfk", rot, pa)
    if pb is not None:
        reach = np.minimum(reach, np.einsum("tkj,fj->tfk", rot, pb))
    bounds = np.repeat(offsets, 2)[None, None, :] + reach  # (T, fingers, 2m)
    t_count, fingers, k = bounds.shape
    normals_b = np.broadcast_to(rot[:, None], (t_count, fingers, k, 2)).reshape(-1, k, 2)
    corners, kept = intersect_sorted_halfplanes(normals_b, bounds.reshape(-1, k))
    counts = kept.sum(axis=1)
    out = np.array([Polygon()] * len(counts), dtype=object)
    full = counts > 0
    if full.any():
        rings = shapely.linearrings(
            corners[kept], indices=np.repeat(np.arange(full.sum()), counts[full])
        )
        out[full] = shapely.polygons(rings)
    return out.reshape(t_count, fingers)


def _corner_copies_by_overlay(
    verts: np.ndarray, pa: np.ndarray, pb: np.ndarray | None, th0: np.ndarray, th1: np.ndarray
) -> np.ndarray:
    """The same intersection by polygon overlay, for intervals too wide (or empty) for the
    half-plane order of `_corner_copies`."""
    per_angle = []
    for th in (th0, th1):
        rv = _rotated(verts, th)
        g = _copies(pa, rv)
        if pb is not None:
            g = shapely.intersection(g, _copies(pb, rv))
        per_angle.append(g)
    return shapely.intersection(per_angle[0], per_angle[1])


def dilated_obstacles(ps: PieceSet, p: np.ndarray, dtheta: float, ks: list[int]) -> list:
    """Union over the interval of all obstacle positions (outer approximation), per k."""
    ks_arr = np.asarray(ks, dtype=float)
    th0, th1 = ks_arr * dtheta, (ks_arr + 1.0) * dtheta
    parts = []
    for verts in ps.dilated:
        both = np.concatenate([_rotated(verts, th0), _rotated(verts, th1)], axis=1)
        g = shapely.convex_hull(_copies(p, both))
        parts.append(g)
    unions = shapely.union_all(np.concatenate(parts, axis=1), axis=1)
    return [polygonal(u) for u in np.atleast_1d(unions)]


def slice_obstacles(ps: PieceSet, p: np.ndarray, theta: float = 0.0):
    """Obstacles of one exact slice (outer polygon of the disc sum; exact when r = 0)."""
    parts = [_copies(p, _rotated(v, np.array([theta])))[0] for v in ps.outer]
    return polygonal(shapely.union_all(np.concatenate(parts)))


def components(union) -> Cell:
    """Bounded components (holes minus islands) and the cover of a union of obstacles."""
    union = polygonal(union)
    if union.is_empty:
        return Cell(holes=[], cover=None)
    polys = list(union.geoms) if isinstance(union, MultiPolygon) else [union]
    filled = [Polygon(p.exterior) for p in polys]
    cover = shapely.union_all(filled)
    holes = []
    for p in polys:
        for ring in p.interiors:
            hole = Polygon(ring)
            islands = [f for f in filled if f is not None and _inside(f, hole)]
            region = hole.difference(shapely.union_all(islands)) if islands else hole
            region = polygonal(region)
            if region.is_empty:
                continue
            # A hole minus islands is connected; keep any sliver pieces together.
            shapely.prepare(region)
            holes.append(region)
    shapely.prepare(cover)
    return Cell(holes=holes, cover=cover)


def _inside(inner: Polygon, outer: Polygon) -> bool:
    ib, ob = inner.bounds, outer.bounds
    if ib[0] < ob[0] or ib[1] < ob[1] or ib[2] > ob[2] or ib[3] > ob[3]:
        return False
    return outer.contains(inner.representative_point())


def polygonal(g):
    """Keep only the areal part of a GEOS result (lower-dimensional bits carry no area)."""
    if g is None or g.is_empty:
        return Polygon()
    if isinstance(g, Polygon | MultiPolygon):
        return g
    polys = []
    for part in getattr(g, "geoms", []):
        if isinstance(part, Polygon):
            polys.append(part)
        elif isinstance(part, MultiPolygon):
            polys.extend(part.geoms)
    if not polys:
        return Polygon()
    return shapely.union_all(polys) if len(polys) > 1 else polys[0]
