"""First-order form closure of the final contacts (the observability certificate).

A contact is a finger whose centre is within `contact_tol` of the offset boundary ∂(O ⊕
disc(r)). Its normal n points from the closest point c of the (true) object to the finger
centre; the finger can push the object along −n at c. First-order form closure holds iff the
contact wrenches w_i = [−n_i ; c_i × (−n_i) / L] positively span R³, i.e. rank W = 3 and
W λ = 0 for some λ > 0. The LP maximises t subject to W λ = 0, λ_i >= t, Σ λ_i = 1; its
optimum is the margin (> 0 iff form closure). L is the object's radius, so the margin does
not depend on units.

A point finger (r = 0) exactly at a convex vertex has no unique normal; the object may move
away from either facet, so every choice of facet normal is checked and the smallest margin
is kept (sound). A point finger in a reflex corner touches both facets: two contacts.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog


@dataclass
class Contact:
    finger: int
    point: np.ndarray  # on the object boundary
    normals: list[np.ndarray]  # one normal, or the alternatives at a convex vertex


@dataclass
class FormClosure:
    closed: bool
    margin: float
    contacts: list[Contact]
    reason: str  # empty when closed


def object_edges(pieces: list[np.ndarray]):
    """Boundary segments of the union of the pieces, with outward unit normals.

    A piece edge is on the boundary where it is not covered by another piece; the
    boundary of the union is found with shapely (orientation normalised to CCW shell).
    """
    import shapely
    from shapely.geometry import Polygon
    from shapely.geometry.polygon import orient

    union = shapely.union_all([Polygon(p) for p in pieces]).buffer(0)
    polys = list(union.geoms) if hasattr(union, "geoms") else [union]
    segs = []
    for poly in polys:
        poly = orient(poly, 1.0)  # shell CCW, holes CW: the object is on the left
        for ring in (poly.exterior, *poly.interiors):
            c = np.asarray(ring.coords)[:-1]
            for a, b in zip(c, np.roll(c, -1, axis=0), strict=True):
                e = b - a
                ln = float(np.linalg.norm(e))
                if ln > 1e-12:
                    segs.append((a, b, np.array([e[1], -e[0]]) / ln))
    return segs


def find_contacts(
    pieces: list[np.ndarray], radius: float, fingers: np.ndarray, contact_tol: float
) -> list[Contact]:
    segs = object_edges(pieces)
    a = np.array([s[0] for s in segs])
    b = np.array([s[1] for s in segs])
    n = np.array([s[2] for s in segs])
    contacts = []
    for i, p in enumerate(fingers):
        e = b - a
        t = np.clip(np.einsum("ij,ij->i", p - a, e) / np.einsum("ij,ij->i", e, e), 0.0, 1.0)
        closest = a + t[:, None] * e
        d = np.linalg.norm(p - closest, axis=1)
        near = np.abs(d - radius) <= contact_tol
        if not near.any():
            continue
        # Distinct contact points of this finger (a vertex shared by two edges counts once).
        points: list[tuple[np.ndarray, list[int]]] = []
        for j in np.flatnonzero(near):
            c = closest[j]
            for q, idx in points:
                if np.linalg.norm(q - c) < 1e-9:
                    idx.append(int(j))
                    break
            else:
                points.append((c, [int(j)]))
        for c, idx in points:
            gap = p - c
            g = float(np.linalg.norm(gap))
            if g > 1e-9:
                contacts.append(Contact(i, c, [gap / g]))  # unique direction to the centre
            elif len(idx) >= 2 and _is_reflex(c, segs[idx[0]], segs[idx[1]]):
                for j in idx:  # finger in a concave corner: both facets push
                    contacts.append(Contact(i, c, [n[j]]))
            else:
                contacts.append(Contact(i, c, [n[j] for j in idx]))
    return contacts


def _is_reflex(v: np.ndarray, seg0, seg1) -> bool:
    """Do two boundary edges meeting at v form a reflex (concave) corner of the object?

    At a convex corner the far end of each edge lies inside the other edge's half-plane.
    """
    far1 = seg1[1] if np.linalg.norm(seg1[0] - v) < 1e-9 else seg1[0]
    return float(np.dot(seg0[2], far1 - v)) > 0.0


def form_closure(
    pieces: list[np.ndarray], radius: float, fingers: np.ndarray, contact_tol: float
) -> FormClosure:
    contacts = find_contacts(pieces, radius, fingers, contact_tol)
    if len(contacts) < 4:
        return FormClosure(
            False,
            0.0,
            contacts,
            f"final contacts are not in first-order form closure: only "
            f"{len(contacts)} finger contact(s), planar form closure needs 4",
        )
    scale = max(float(np.max(np.linalg.norm(p, axis=1))) for p in pieces)
    worst, worst_reason = math.inf, ""
    choices = [range(len(c.normals)) for c in contacts]
    n_combos = math.prod(len(c) for c in choices)
    if n_combos > 256:
        return FormClosure(
            False, 0.0, contacts, "final contacts are not certified: too many vertex contacts"
        )
    for combo in itertools.product(*choices):
        normals = np.array([c.normals[j] for c, j in zip(contacts, combo, strict=True)])
        points = np.array([c.point for c in contacts])
        margin, reason = _margin(points, normals, scale)
        if margin < worst:
            worst, worst_reason = margin, reason
    closed = worst > 1e-9
    return FormClosure(closed, float(worst), contacts, "" if closed else worst_reason)


def _margin(points: np.ndarray, normals: np.ndarray, scale: float) -> tuple[float, str]:
    f = -normals
    torque = (points[:, 0] * f[:, 1] - points[:, 1] * f[:, 0]) / scale
    w = np.vstack([f[:, 0], f[:, 1], torque])  # 3 x n
    m = w.shape[1]
    if np.linalg.matrix_rank(w, tol=1e-7) < 3:
        return 0.0, ("final contacts are not in first-order form closure: " + _why_rank(w))
    # variables: lambda_1..m, t ; maximise t
    c = np.zeros(m + 1)
    c[-1] = -1.0
    a_eq = np.zeros((4, m + 1))
    a_eq[:3, :m] = w
    a_eq[3, :m] = 1.0
    b_eq = np.array([0.0, 0.0, 0.0, 1.0])
    a_ub = np.hstack([-np.eye(m), np.ones((m, 1))])  # t - lambda_i <= 0
    b_ub = np.zeros(m)
    bounds = [(0, None)] * m + [(None, 1.0)]
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs")
    if res.status != 0:
        return 0.0, (
            "final contacts are not in first-order form closure: the contact forces "
            "cannot balance (the object can slide or turn away from the fingers)"
        )
    t = float(-res.fun)
    if t <= 1e-9:
        return t, (
            "final contacts are not in first-order form closure: the contact forces "
            "cannot balance (the object can slide or turn away from the fingers)"
        )
    return t, ""


def _why_rank(w: np.ndarray) -> str:
    forces = w[:2]
    if np.linalg.matrix_rank(forces, tol=1e-7) < 2:
        return "all contact normals are parallel"
    return "all contact normals pass through one point"
