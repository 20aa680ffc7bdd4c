"""Final-grasp candidates: facet tuples in cyclic order ranked by form-closure margin.

First-order form closure of N frictionless point contacts in the plane (forces f_i = -n_i,
torques tau_i = p_i x f_i) holds iff some strictly positive lambda has F lambda = 0 and
tau . lambda = 0, with rank [F; tau] = 3. With the facets fixed, F is constant and the cone
{lambda >= 0 : F lambda = 0} has finitely many extreme rays e_j (computed here); tau is
linear in the contact positions, so form closure becomes LINEAR: tau . e_j >= m and
tau . e_k <= -m for a chosen pair (j, k) and a margin m > 0 (then a positive combination of
the rays has tau . lambda = 0, and tau is outside the row space of F, so the rank is 3).
The discrete choice of the final facets is made here, outside the MIP: the planner solves
one MIP per candidate, best margin first ("branching on the final facet assignment outside
the solver").
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from certgrasp_ros.planner.object_model import ContactFacet

CONTACT_END_MARGIN = 0.08  # fraction of a facet kept free at each end (rho in [m, 1 - m])


@dataclass(frozen=True)
class GraspCandidate:
    """Facet per finger (indices into ObjectModel.facets), the ray pair and its LP margin."""

    facets: tuple[int, ...]
    positive_ray: np.ndarray
    negative_ray: np.ndarray
    margin: float  # cm, best tau-margin the LP found
    rho: np.ndarray  # the LP's contact parameters (a feasible final grasp)


def extreme_rays(forces: np.ndarray, tol: float = 1e-9) -> list[np.ndarray]:
    """Extreme rays (unit-sum) of {lam >= 0 : forces @ lam = 0} for a (2, N) force matrix.

    Returned only when the cone contains a strictly positive vector (the normals positively
    span the plane); otherwise [].
    """
    n = forces.shape[1]
    _, s, vt = np.linalg.svd(forces)
    rank = int(np.sum(s > tol))
    if rank < 2:  # all normals parallel: translations along the facets are free
        return []
    basis = vt[rank:].T  # (N, d) null space
    d = basis.shape[1]
    if d == 0:
        return []
    rays: list[np.ndarray] = []
    for active in itertools.combinations(range(n), d - 1):
        if d == 1:
            cand = [basis[:, 0]]
        else:
            sub = basis[list(active)]
            _, ss, vv = np.linalg.svd(sub)
            if np.sum(ss > tol) < d - 1:
                continue
            y = vv[-1]
            cand = [basis @ y, -(basis @ y)]
        for lam in cand:
            if np.all(lam >= -tol) and lam.sum() > tol:
                lam = np.clip(lam, 0.0, None) / lam.sum()
                if not any(np.allclose(lam, r, atol=1e-7) for r in rays):
                    rays.append(lam)
    if not rays or np.min(np.sum(rays, axis=0)) <= tol:
        return []
    return rays


def cyclic_facet_tuples(num_facets: int, fingers: int):
    """Facet assignments in counter-clockwise order along the boundary (repeats allowed),
    one representative per cyclic rotation (finger 1 on the smallest facet index)."""
    yield from itertools.combinations_with_replacement(range(num_facets), fingers)


def torque_rows(facet: ContactFacet) -> tuple[float, float]:
    """tau(rho) = t0 + t1 rho for a finger on `facet` (force -n, torque p x f)."""
    f = -facet.normal
    p0, d = facet.start, facet.end - facet.start
    t0 = p0[0] * f[1] - p0[1] * f[0]
    t1 = d[0] * f[1] - d[1] * f[0]
    return t0, t1


def best_margin(
    facets: list[ContactFacet],
    tup: tuple[int, ...],
    pos: np.ndarray,
    neg: np.ndarray,
    gap_cm: float,
) -> tuple[float, np.ndarray] | None:
    """max m s.t. tau . pos >= m, tau . neg <= -m over contact parameters rho (an LP)."""
    n = len(tup)
    t0 = np.array([torque_rows(facets[j])[0] for j in tup])
    t1 = np.array([torque_rows(facets[j])[1] for j in tup])
    # variables [rho_1..rho_N, m]; maximise m
    c = np.zeros(n + 1)
    c[-1] = -1.0
    a_ub, b_ub = [], []
    a_ub.append(np.concatenate([-pos * t1, [1.0]]))
    b_ub.append(float(pos @ t0))
    a_ub.append(np.concatenate([neg * t1, [1.0]]))
    b_ub.append(float(-(neg @ t0)))
    for i in range(n - 1):  # two fingers on one facet: keep them apart, in order
        if tup[i] == tup[i + 1]:
            row = np.zeros(n + 1)
            row[i], row[i + 1] = 1.0, -1.0
            a_ub.append(row)
            b_ub.append(-gap_cm / facets[tup[i]].length)
    m = CONTACT_END_MARGIN
    bounds = [(m, 1.0 - m)] * n + [(None, 50.0)]
    res = linprog(c, A_ub=np.array(a_ub), b_ub=np.array(b_ub), bounds=bounds, method="highs")
    if res.status != 0:
        return None
    return float(res.x[-1]), res.x[:n]


def grasp_candidates(
    facets: list[ContactFacet],
    fingers: int,
    gap_cm: float,
    min_margin: float = 0.05,
    deadline: float | None = None,
) -> list[GraspCandidate]:
    """All cyclic facet tuples admitting first-order form closure, best margin first.

    Past `deadline` (time.perf_counter) the enumeration stops with what it has: the T with
    8 fingers has 1547 candidates and takes 106 s, more than a planning call's time."""
    out: list[GraspCandidate] = []
    for tup in cyclic_facet_tuples(len(facets), fingers):
        if deadline is not None and time.perf_counter() > deadline:
            break
        if sum(1 for i in range(fingers) if tup[i] == tup[(i + 1) % fingers]) > fingers - 3:
            continue  # at least three distinct facets are needed
        forces = np.array([-facets[j].normal for j in tup]).T
        rays = extreme_rays(forces)
        if len(rays) < 2:
            continue
        best = None
        for jp, jn in itertools.permutations(range(len(rays)), 2):
            got = best_margin(facets, tup, rays[jp], rays[jn], gap_cm)
            if got is not None and (best is None or got[0] > best.margin):
                best = GraspCandidate(tup, rays[jp], rays[jn], got[0], got[1])
        if best is not None and best.margin >= min_margin:
            out.append(best)
    out.sort(key=lambda c: -c.margin)
    return out
