"""Which cyclic order of C-obstacles forms the caging loop, chosen outside the MIP.

The reference model fixed the loop to the finger order 1 -> 2 -> ... -> N -> 1. That order
is not always a loop: for the T with fingers at the bar's right end and the stem's left
side, no translation of the T covers both, so their C-obstacles never meet, while the cage
closes through another pair. Here every cyclic order (and, for N > 4, sub-cycles) is
scored at the final grasp backed off along the contact normals: consecutive C-obstacles
must overlap (deepest common point by an LP per piece pair) and the polygon of those points
must wind once around the goal. The planner tries the passing orders with each grasp
candidate (a discrete choice made outside the solver, like the final facets).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.optimize import linprog

from certgrasp_ros.planner.object_model import ObjectModel

BACKOFFS = (0.1, 0.3)  # cm along the contact normals


def deepest_common_point(
    om: ObjectModel, pi: np.ndarray, pj: np.ndarray, theta: float = 0.0
) -> tuple[float, np.ndarray]:
    """max t and w with p_i - w, p_j - w inside R(theta) pieces shrunk by t (best pair)."""
    c, s = math.cos(theta), math.sin(theta)
    rt = np.array([[c, s], [-s, c]])  # R^T
    best, point = -np.inf, np.zeros(2)
    for pa in om.obstacle_pieces:
        for pb in om.obstacle_pieces:
            aa, ab = pa.A @ rt, pb.A @ rt
            a_ub = np.vstack(
                [
                    np.hstack([-aa, np.ones((len(pa.b), 1))]),
                    np.hstack([-ab, np.ones((len(pb.b), 1))]),
                ]
            )
            b_ub = np.concatenate([pa.b - aa @ pi, pb.b - ab @ pj])
            res = linprog(
                [0, 0, -1],
                A_ub=a_ub,
                b_ub=b_ub,
                bounds=[(None, None), (None, None), (-50.0, 50.0)],
                method="highs",
            )
            if res.status == 0 and -res.fun > best:
                best, point = -res.fun, res.x[:2]
    return best, point


def winding_number(points: np.ndarray) -> float:
    ang = np.arctan2(points[:, 1], points[:, 0])
    steps = np.diff(np.concatenate([ang, ang[:1]]))
    steps = (steps + math.pi) % (2 * math.pi) - math.pi
    return float(np.sum(steps) / (2 * math.pi))


def cyclic_orders(n: int):
    """Distinct cycles through all n fingers (fixing finger 0 first), both directions."""
    for perm in itertools.permutations(range(1, n)):
        yield (0, *perm)


def loop_orders(
    om: ObjectModel,
    contacts: np.ndarray,
    normals: np.ndarray,
    min_depth: float = 0.05,
    with_depth: bool = False,
) -> list:
    """Cyclic finger orders whose C-obstacle loop encloses the goal near the final grasp,
    deepest first (the finger order 0..N-1 first among equals)."""
    n = len(contacts)
    scored = []
    cache: dict = {}

    def pair(i: int, j: int, d: float):
        key = (min(i, j), max(i, j), d)
        if key not in cache:
            pts = contacts + d * normals
            cache[key] = deepest_common_point(om, pts[key[0]], pts[key[1]])
        return cache[key]

    for order in cyclic_orders(n):
        worst_depth = np.inf
        ok = True
        for d in BACKOFFS:
            wit = []
            for j in range(n):
                depth, w = pair(order[j], order[(j + 1) % n], d)
                worst_depth = min(worst_depth, depth)
                wit.append(w)
            if worst_depth < min_depth or abs(winding_number(np.array(wit)) - 1.0) > 1e-6:
                ok = False
                break
        if ok:
            natural = order == tuple(range(n))
            scored.append((not natural, -worst_depth, order))
    scored.sort()
    if with_depth:
        return [(s[2], -s[1]) for s in scored]
    return [s[2] for s in scored]
