"""The paper's naive baseline: reach a force-closure grasp by straight perpendicular approaches.

"We design this naive motion by searching for a force closure grasp and approaching each
contact with a trajectory perpendicularly to the goal facet, starting all fingers with the
same separation" (certified-grasping §7). Two grasps are offered: the certified plan's own
final contacts (``grasp="plan"``: both strategies end at identical finger positions, so the
comparison isolates the reaching motion), or an independent search for the frictionless
form-closure grasp of best quality (``grasp="search"``: the paper's grasp-planning view).
Each finger starts at the same distance along its contact normal and moves in with as many
waypoints as the certified plan.
"""

from __future__ import annotations

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.simulation.contact_geometry import object_distance, pack_pieces
from certgrasp_ros.simulation.mass_properties import mass_properties


def contact_normals(pieces: list, finger_radius: float, fingers: np.ndarray) -> np.ndarray:
    """Outward object normal at the point nearest to each finger centre (object at goal)."""
    packed = pack_pieces(pieces)
    d, normal = object_distance(packed, np.asarray(fingers, dtype=float))
    far = np.abs(d - finger_radius) > max(0.25 * finger_radius, 1e-3)
    if np.any(far):
        i = int(np.argmax(far))
        raise InputError(
            f"final finger {i + 1} is {(d[i] - finger_radius) * 1e3:.2f} mm from contact; "
            "the baseline needs the plan's final waypoint to be a grasp"
        )
    return normal


def force_closure_baseline(
    pieces: list,
    finger_radius: float,
    waypoints: object,
    *,
    separation: float | None = None,
    grasp: str = "plan",
    clear_of: np.ndarray | None = None,
) -> np.ndarray:
    """Naive waypoints (N_T, N, 2): each finger moves straight along its contact normal.

    separation: start distance of every finger from its final contact (metres); default is
    the certified plan's mean finger travel, so both strategies sweep comparable distances.
    grasp: "plan" (the plan's final contacts) or "search" (best form-closure quality).
    clear_of: initial poses (M,3); the separation is then grown in 1 mm steps until no
    finger starts on the object in any of them (a finger cannot be put down on the object).
    """
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 3 or wp.shape[2] != 2 or wp.shape[0] < 2:
        raise InputError("baseline needs waypoints of shape (time steps >= 2, fingers, 2)")
    if grasp == "plan":
        final = wp[-1]
        normals = contact_normals(pieces, finger_radius, final)
    elif grasp == "search":
        final, normals, _ = search_form_closure_grasp(pieces, finger_radius, wp.shape[1])
    else:
        raise InputError(f"unknown baseline grasp {grasp!r} (use 'plan' or 'search')")
    if separation is None:
        separation = float(np.mean(np.linalg.norm(wp[0] - wp[-1], axis=1)))
    if not separation > 0:
        raise InputError("baseline start separation must be positive")
    if clear_of is not None:
        separation = clear_separation(pieces, finger_radius, final, normals, clear_of, separation)
    fractions = np.linspace(1.0, 0.0, wp.shape[0])
    return final[None] + fractions[:, None, None] * separation * normals[None]


def clear_separation(
    pieces: list,
    finger_radius: float,
    final: np.ndarray,
    normals: np.ndarray,
    poses: np.ndarray,
    start: float,
    increment: float = 1e-3,
    limit: float = 0.5,
) -> float:
    """Smallest start + k * increment at which every finger start is off the object."""
    packed = pack_pieces(pieces)
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    separation = start
    while separation <= limit:
        fingers = final + separation * normals
        clear = True
        for x, y, th in poses:
            c, s_ = np.cos(th), np.sin(th)
            local = (fingers - [x, y]) @ np.array([[c, -s_], [s_, c]])
            d, _ = object_distance(packed, local)
            if d.min() < finger_radius:
                clear = False
                break
        if clear:
            return separation
        separation += increment
    raise InputError(f"no baseline start separation up to {limit:g} m clears the object")


def boundary_samples(pieces: list, finger_radius: float, per_facet: int = 9):
    """Candidate contacts on the union's boundary: points, outward normals, finger centres.

    Points sit at interior fractions of each facet; a candidate is kept only if the disc
    touching there is clear of every other part of the object (concave corners).
    """
    from shapely.geometry import Polygon
    from shapely.geometry.polygon import orient
    from shapely.ops import unary_union

    union = unary_union([Polygon(p) for p in pieces]).buffer(0)
    polys = list(union.geoms) if hasattr(union, "geoms") else [union]
    points, normals = [], []
    fractions = (np.arange(per_facet) + 0.5) / per_facet
    for poly in polys:
        poly = orient(poly, 1.0)  # exterior CCW, holes CW: (dy, -dx) points out of material
        for ring in [poly.exterior, *poly.interiors]:
            v = np.asarray(ring.coords)[:-1]
            for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
                e = b - a
                length = float(np.hypot(*e))
                if length < 1e-9:
                    continue
                n = np.array([e[1], -e[0]]) / length
                for f in fractions:
                    points.append(a + f * e)
                    normals.append(n)
    points, normals = np.array(points), np.array(normals)
    centres = points + finger_radius * normals
    d, _ = object_distance(pack_pieces(pieces), centres)
    keep = d >= finger_radius * (1 - 1e-6) - 1e-9
    return points[keep], normals[keep], centres[keep]


def contact_wrenches(
    points: np.ndarray, normals: np.ndarray, centroid: np.ndarray, char_length: float
) -> np.ndarray:
    """Unit frictionless contact wrenches (M, 3): force -n, torque about the centroid
    divided by the characteristic length, so that force and torque weigh alike."""
    f = -np.asarray(normals, dtype=float)
    arm = np.asarray(points, dtype=float) - centroid
    return np.column_stack([f, (arm[:, 0] * f[:, 1] - arm[:, 1] * f[:, 0]) / char_length])


def form_closure_quality(
    points: np.ndarray, normals: np.ndarray, centroid: np.ndarray, char_length: float
) -> float:
    """Frictionless grasp quality: distance from the origin to the boundary of the convex
    hull of the unit contact wrenches (f = -n, torque / l), negative if not form closure.

    This is the Ferrari-Canny measure for frictionless point contacts; for exactly four
    contacts in the plane the hull is a tetrahedron and the test is closed-form.
    """
    from scipy.spatial import ConvexHull, QhullError

    w = contact_wrenches(points, normals, centroid, char_length)
    if np.linalg.matrix_rank(w, tol=1e-9) < 3:
        return -1.0
    try:
        hull = ConvexHull(w)
    except QhullError:
        return -1.0
    # hull.equations: a . x + b <= 0 inside, with unit a; origin distance is -b
    return float(np.min(-hull.equations[:, 3]))


# 4-sets scored exhaustively, vectorised: the T's ~1 M take about a second (docs/simulation.md)
MAX_COMBINATIONS = 3_000_000


def tetrahedron_quality(w: np.ndarray) -> np.ndarray:
    """Ferrari-Canny quality of 4-wrench sets (K, 4, 3): the origin's distance to the
    nearest face of their tetrahedron, negative (or -1 if flat) when it lies outside.

    Closed form of `form_closure_quality` for four contacts, vectorised so that every
    contact set of the boundary grid can be scored rather than a random sample of them.
    """
    w = np.asarray(w, dtype=float)
    q = np.full(w.shape[0], np.inf)
    for k in range(4):
        a, b, c = (w[:, j] for j in range(4) if j != k)
        n = np.cross(b - a, c - a)
        side = np.einsum("ij,ij->i", n, w[:, k] - a)  # the opposite vertex: inside
        norm = np.linalg.norm(n, axis=1)
        flat = np.abs(side) <= 1e-12 * np.maximum(norm, 1e-300)
        dist = -np.sign(side) * np.einsum("ij,ij->i", n, a) / np.maximum(norm, 1e-300)
        q = np.minimum(q, np.where(flat, -1.0, dist))
    return q


def _grid_samples(pieces: list, finger_radius: float, n_fingers: int):
    """The finest boundary grid (<= 9 points per facet) whose 4-sets fit MAX_COMBINATIONS."""
    from math import comb

    for per_facet in range(9, 0, -1):
        points, normals, centres = boundary_samples(pieces, finger_radius, per_facet)
        if comb(len(points), 4) <= MAX_COMBINATIONS:
            break
    if len(points) < n_fingers:
        raise InputError("object boundary too small for a baseline grasp")
    return points, normals, centres


def search_form_closure_grasp(pieces: list, finger_radius: float, n_fingers: int):
    """The best-quality frictionless form-closure grasp on a grid of boundary contacts.

    Returns finger centres (N,2), outward normals (N,2) and the quality. The paper's naive
    baseline is "a force close grasp" that "optimizes some criteria of grasp quality", so
    every 4-set of the grid is scored (a random sample found grasps 5-17 % below the best
    on the T, a different one per seed). More than 4 fingers: the best 4-set, then each
    further finger where it raises the quality most. Fingers stay one diameter apart so
    they can coexist. Deterministic: ties go to the first set in grid order.
    """
    from itertools import combinations

    if n_fingers < 4:
        raise InputError("a frictionless planar form-closure grasp needs at least 4 fingers")
    points, normals, centres = _grid_samples(pieces, finger_radius, n_fingers)
    props = mass_properties(pieces)
    wrench = contact_wrenches(points, normals, props.centroid, props.radius_of_gyration)
    apart = np.linalg.norm(centres[:, None] - centres[None], axis=2) >= (2.0 * finger_radius + 1e-4)
    n = len(points)
    sets = np.fromiter(combinations(range(n), 4), dtype=np.dtype((np.int32, 4)))
    best, best_q = None, 0.0
    for chunk in np.array_split(sets, max(1, len(sets) // 200_000)):
        ok = np.all([apart[chunk[:, i], chunk[:, j]] for i, j in combinations(range(4), 2)], axis=0)
        q = np.where(ok, tetrahedron_quality(wrench[chunk]), -1.0)
        k = int(np.argmax(q))
        if q[k] > best_q:
            best, best_q = list(chunk[k]), float(q[k])
    if best is None:
        raise InputError("no form-closure grasp found for the baseline")
    while len(best) < n_fingers:
        free = [i for i in range(n) if all(apart[i, j] for j in best)]
        if not free:
            raise InputError(f"no room on the object for {n_fingers} baseline fingers")
        gains = [
            form_closure_quality(
                points[best + [i]], normals[best + [i]], props.centroid, props.radius_of_gyration
            )
            for i in free
        ]
        k = int(np.argmax(gains))
        best, best_q = best + [free[k]], float(gains[k])
    return centres[best], normals[best], best_q
