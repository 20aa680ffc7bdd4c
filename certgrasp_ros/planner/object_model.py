"""The object as the MIQP sees it: centimetres, H-representations, facets, free regions.

The model is built in centimetres (objects are about 10 cm, so coordinates, margins and
big-M constants are all O(1)-O(10) and the LP is well scaled); results go back in metres.
Which approximation of the finger-offset object O_r = O ⊕ disc(r) is used where matters
for soundness:
- C-obstacles (loops, caps) use the INNER offset: a loop through the inner offset lies in
  the true C-obstacles, so an enclosure found by the MIP is a true enclosure;
- free regions use the geometry's cover of box \\ O_r built from the OUTER offset, so a finger
  in a region is truly collision-free;
- contacts use the facets offset by exactly r (both offsets agree on facets).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certgrasp_ros.geometry.facets import boundary_facets
from certgrasp_ros.geometry.free_space import free_space_cover
from certgrasp_ros.geometry.minkowski import halfplanes
from certgrasp_ros.geometry.offset import offset_pieces

CM = 100.0  # model units per metre
WORKSPACE_MARGIN = 0.04  # m of room around the object for the fingers


@dataclass(frozen=True)
class Piece:
    """A convex piece as A x <= b (cm), with its vertices and the max |x| over it."""

    vertices: np.ndarray
    A: np.ndarray
    b: np.ndarray

    @property
    def radius(self) -> float:
        return float(np.max(np.linalg.norm(self.vertices, axis=1)))


@dataclass(frozen=True)
class ContactFacet:
    """A boundary facet of O shifted out by the finger radius (cm): where a finger touches."""

    index: int
    start: np.ndarray
    end: np.ndarray
    normal: np.ndarray
    length: float
    ring_order: int  # position along its boundary ring (CCW), for cyclic finger order

    def point(self, rho: float) -> np.ndarray:
        return self.start + rho * (self.end - self.start)


@dataclass(frozen=True)
class ObjectModel:
    name: str
    finger_radius: float  # m
    obstacle_pieces: list[Piece]  # inner offset pieces, cm
    regions: list[Piece]  # free-space cover regions, cm
    facets: list[ContactFacet]  # exterior facets offset by r, cm
    box: tuple[float, float, float, float]  # finger workspace, cm (xmin, ymin, xmax, ymax)
    adjacency: np.ndarray

    @property
    def box_radius(self) -> float:
        """Largest |p| over the workspace box (cm): bounds every finger and witness."""
        x0, y0, x1, y1 = self.box
        return float(np.hypot(max(abs(x0), abs(x1)), max(abs(y0), abs(y1))))

    @property
    def object_radius(self) -> float:
        return max(p.radius for p in self.obstacle_pieces)


def _piece(vertices_cm: np.ndarray) -> Piece:
    a, b = halfplanes(vertices_cm)
    return Piece(np.asarray(vertices_cm, float), np.asarray(a, float), np.asarray(b, float))


def build_object_model(obj, finger_radius: float, margin: float = WORKSPACE_MARGIN) -> ObjectModel:
    """Everything the MIQP needs from a PlanarObject, in centimetres."""
    from certgrasp_ros.geometry.decomposition import piece_adjacency

    r = float(finger_radius)
    inner = offset_pieces(obj.pieces, r, segments_per_quarter=1, mode="inner")
    xmin, ymin, xmax, ymax = obj.polygon.bounds
    box_m = (xmin - r - margin, ymin - r - margin, xmax + r + margin, ymax + r + margin)
    cover = free_space_cover(obj, r, box=box_m)
    facets = []
    exterior = [f for f in boundary_facets(obj)]
    n_ext = len(obj.polygon.exterior.coords) - 1 if hasattr(obj.polygon, "exterior") else None
    for order, f in enumerate(exterior):
        if n_ext is not None and order >= _exterior_count(obj):
            break
        shift = r * np.asarray(f.normal)
        facets.append(
            ContactFacet(
                index=f.index,
                start=(np.asarray(f.start) + shift) * CM,
                end=(np.asarray(f.end) + shift) * CM,
                normal=np.asarray(f.normal, float),
                length=float(f.length) * CM,
                ring_order=order,
            )
        )
    return ObjectModel(
        name=obj.name,
        finger_radius=r,
        obstacle_pieces=[_piece(p * CM) for p in inner],
        regions=[_piece(reg.vertices * CM) for reg in cover],
        facets=facets,
        box=tuple(c * CM for c in box_m),
        adjacency=np.asarray(piece_adjacency(obj.pieces), bool),
    )


def _exterior_count(obj) -> int:
    """Number of facets on the exterior ring (boundary_facets lists the exterior first)."""
    from shapely.geometry.polygon import orient

    from certgrasp_ros.geometry.polygon_ops import polygon_parts, remove_collinear, ring_array

    parts = polygon_parts(obj.polygon)
    part = orient(parts[0], 1.0)
    return len(remove_collinear(ring_array(part.exterior), tol=1e-9))
