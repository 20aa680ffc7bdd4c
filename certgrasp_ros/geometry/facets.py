"""Boundary facets of an object with outward normals, and the relations the MIQP needs.

Facets are the straight segments of the union's boundary (exterior ring and hole rings),
collinear runs merged into one facet. Normals point away from the object everywhere (into a
hole on hole rings). Contact constraints (`p = v1 + rho (v2 - v1)`), limit-orientation
contact types (opposite / non-co-directional facets) and the observability model use them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely.geometry import Point, Polygon
from shapely.geometry.polygon import orient

from certgrasp_ros.geometry.polygon_ops import cross2, polygon_parts, remove_collinear, ring_array


@dataclass(frozen=True, eq=False)
class Facet:
    """One boundary segment: start -> end with the object on the left (CCW outer ring).

    `piece` is the index of the convex piece the facet lies on (the one holding the longest
    part of it); `pieces` lists every piece holding a positive-length part of it. `ring` is
    0 for the exterior ring and k for the k-th hole; facets of one ring are consecutive and
    in boundary order (CCW around the object on the exterior).
    """

    index: int
    start: np.ndarray
    end: np.ndarray
    normal: np.ndarray
    length: float
    piece: int
    pieces: tuple[int, ...] = ()
    ring: int = 0

    def point(self, rho: float) -> np.ndarray:
        """The point start + rho (end - start)."""
        return self.start + rho * (self.end - self.start)


def boundary_facets(obj, tol: float = 1e-9) -> list[Facet]:
    """The facets of `obj.polygon` (exterior first, then holes), each with its piece index.

    `obj` is a PlanarObject (anything with `.polygon` and `.pieces`).
    """
    facets: list[Facet] = []
    for part in polygon_parts(obj.polygon):
        part = orient(part, 1.0)  # exterior CCW, holes CW: object always on the left
        for ring_index, ring in enumerate((part.exterior, *part.interiors)):
            verts = remove_collinear(ring_array(ring), tol=tol)
            for k in range(len(verts)):
                a, b = verts[k], verts[(k + 1) % len(verts)]
                d = b - a
                length = float(np.linalg.norm(d))
                normal = np.array([d[1], -d[0]]) / length
                owners = _owners(a, b, obj.pieces, tol=max(tol, 1e-7))
                if owners:
                    piece = max(owners, key=lambda kv: kv[1])[0]
                else:  # not on any piece edge within tolerance: the nearest piece
                    mid = Point(0.5 * (a + b))
                    piece = min(
                        range(len(obj.pieces)),
                        key=lambda i: Polygon(obj.pieces[i]).exterior.distance(mid),
                    )
                facets.append(
                    Facet(
                        index=len(facets),
                        start=a.copy(),
                        end=b.copy(),
                        normal=normal,
                        length=length,
                        piece=piece,
                        pieces=tuple(i for i, _ in owners),
                        ring=ring_index,
                    )
                )
    return facets


def _owners(a: np.ndarray, b: np.ndarray, pieces, tol: float) -> list[tuple[int, float]]:
    """Pieces with an edge collinear with a->b, and the overlap length of each."""
    d = b - a
    length = float(np.linalg.norm(d))
    u = d / length
    out = []
    for i, piece in enumerate(pieces):
        best = 0.0
        for k in range(len(piece)):
            r, s = piece[k], piece[(k + 1) % len(piece)]
            if abs(cross2(u, r - a)) > tol or abs(cross2(u, s - a)) > tol:
                continue
            t0, t1 = sorted((float(np.dot(r - a, u)), float(np.dot(s - a, u))))
            best += max(0.0, min(length, t1) - max(0.0, t0))
        if best > tol:
            out.append((i, best))
    return out


def facet_relations(facets: list[Facet], angle_tol: float = 1e-6) -> dict[str, np.ndarray]:
    """Boolean (L, L) matrices over facet pairs, normals compared within `angle_tol` rad.

    - `opposite`: antiparallel normals (two fingers on such facets can squeeze).
    - `codirectional`: the same normal direction (diagonal True).
    - `parallel`: parallel or antiparallel (= opposite | codirectional).
    """
    normals = np.array([f.normal for f in facets]).reshape(-1, 2)
    cos = np.clip(normals @ normals.T, -1.0, 1.0)
    threshold = np.cos(angle_tol)
    codirectional = cos >= threshold
    opposite = cos <= -threshold
    return {
        "opposite": opposite,
        "parallel": opposite | codirectional,
        "codirectional": codirectional,
    }


def facet_arrays(facets: list[Facet]) -> dict[str, np.ndarray]:
    """Facets as stacked arrays: start (L,2), end (L,2), normal (L,2), length (L,), piece (L,)."""
    return {
        "start": np.array([f.start for f in facets]),
        "end": np.array([f.end for f in facets]),
        "normal": np.array([f.normal for f in facets]),
        "length": np.array([f.length for f in facets]),
        "piece": np.array([f.piece for f in facets], dtype=int),
    }
