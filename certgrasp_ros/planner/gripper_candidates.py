"""Final-grasp candidates a robot can hold: form closure AND the gripper constraints.

`candidates.grasp_candidates` ranks facet tuples by their best form-closure margin with the
contacts free on their facets; the best ones spread the fingers widely, and a parallel-jaw
gripper (two fingers on its closing axis, 9-57 mm apart on YuMi, centre in the arm's reach)
cannot hold them, so every MIP built on them is infeasible before it starts. Here the same
margin LP (contact parameters rho, margin m; linear because the facets are fixed) is
re-solved with the gripper constraints of the FINAL waypoint added, for one choice of the
discrete robot options at a time: each gripper's yaw sector, each separating direction
of the hand-distance condition, and each cyclic rotation of the facet tuple (which finger
pair lands on which facets and which arm holds them; the free-finger enumeration keeps one
rotation only because there all rotations are equivalent). The constraints are exactly
those `gripper_constraints.add_gripper_constraints` adds at t = N_T, in the same units (cm),
so the returned contacts are a feasible final grasp of the robot-constrained MIQP1.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from certgrasp_ros.planner.candidates import (
    CONTACT_END_MARGIN,
    GraspCandidate,
    extreme_rays,
    torque_rows,
)
from certgrasp_ros.planner.gripper_constraints import (
    Gripper,
    GripperConstraints,
    check_gripper_constraints,
    hands_apart,
    required_separation,
    separating_directions,
)
from certgrasp_ros.planner.object_model import CM, ContactFacet, ObjectModel

CONTACT_CLEARANCE = 1e-4  # cm, as model.CONTACT_CLEARANCE: final contacts just outside O_r
MARGIN_CAP = 50.0  # cm, the same cap on m as candidates.best_margin
FEASIBILITY_TOL = 1e-7  # cm, slack allowed when checking a contact set


@dataclass(frozen=True)
class GripperGraspCandidate(GraspCandidate):
    """A GraspCandidate whose LP contacts satisfy the gripper constraints; records the
    yaw sector per gripper and the separating direction (or -1 if not needed) it used."""

    yaw_indices: tuple[int, ...] = ()
    separating_direction: int = -1


class _RhoLP:
    """Linear rows over x = [rho_1..rho_N, m] for contact points p_i = s_i + rho_i e_i (cm)."""

    def __init__(self, facets: list[ContactFacet], tup: tuple[int, ...]) -> None:
        self.n = len(tup)
        self.s = np.array([facets[j].start + CONTACT_CLEARANCE * facets[j].normal for j in tup])
        self.e = np.array([facets[j].end - facets[j].start for j in tup])
        self.rows: list[np.ndarray] = []
        self.rhs: list[float] = []
        self.eq_rows: list[np.ndarray] = []
        self.eq_rhs: list[float] = []

    def linear(self, weights: dict[int, np.ndarray]) -> tuple[np.ndarray, float]:
        """sum_i w_i . p_i as (row over x, constant) for 2-vectors w_i."""
        row = np.zeros(self.n + 1)
        const = 0.0
        for i, w in weights.items():
            row[i] += float(w @ self.e[i])
            const += float(w @ self.s[i])
        return row, const

    def le(self, weights: dict[int, np.ndarray], bound: float, m_coef: float = 0.0) -> None:
        row, const = self.linear(weights)
        row[-1] += m_coef
        self.rows.append(row)
        self.rhs.append(bound - const)

    def eq(self, weights: dict[int, np.ndarray], value: float) -> None:
        row, const = self.linear(weights)
        self.eq_rows.append(row)
        self.eq_rhs.append(value - const)

    def solve(self) -> tuple[float, np.ndarray] | None:
        c = np.zeros(self.n + 1)
        c[-1] = -1.0
        bounds = [(CONTACT_END_MARGIN, 1.0 - CONTACT_END_MARGIN)] * self.n + [(None, MARGIN_CAP)]
        res = linprog(
            c,
            A_ub=np.array(self.rows) if self.rows else None,
            b_ub=np.array(self.rhs) if self.rows else None,
            A_eq=np.array(self.eq_rows) if self.eq_rows else None,
            b_eq=np.array(self.eq_rhs) if self.eq_rows else None,
            bounds=bounds,
            method="highs",
        )
        if res.status != 0:
            return None
        return float(res.x[-1]), np.asarray(res.x[: self.n])


def _add_gripper(lp: _RhoLP, g: Gripper, sector: int) -> None:
    """Yaw sector, stroke and reach of one gripper at the final grasp (cm)."""
    a, b = g.fingers
    for r, lb in g.sector_rows(sector):
        lp.le({b: -r, a: r}, -lb * CM)
    for r, ub in g.stroke_rows():
        lp.le({b: r, a: -r}, ub * CM)
    reach_a = np.asarray(g.reach_A, float)
    for row, rhs in zip(reach_a, np.asarray(g.reach_b, float) * CM, strict=True):
        lp.le({a: 0.5 * row, b: 0.5 * row}, float(rhs))


def _add_hand_distance(
    lp: _RhoLP, gc: GripperConstraints, direction: int, sectors: tuple[int, int]
) -> None:
    """u_k . (c_2 - c_1) >= the footprints' separation along u_k (as the MIP has it)."""
    (a1, b1), (a2, b2) = (g.fingers for g in gc.grippers)
    ang = separating_directions(gc)[direction]
    u = 0.5 * np.array([math.cos(ang), math.sin(ang)])
    lp.le({a2: -u, b2: -u, a1: u, b1: u}, -required_separation(gc, ang, sectors) * CM)


def _tau_and_spacing(
    lp: _RhoLP,
    facets: list[ContactFacet],
    tup: tuple[int, ...],
    pos: np.ndarray,
    neg: np.ndarray,
    gap_cm: float,
) -> None:
    """The form-closure margin rows (tau . pos >= m, tau . neg <= -m) and finger spacing."""
    t0 = np.array([torque_rows(facets[j])[0] for j in tup])
    t1 = np.array([torque_rows(facets[j])[1] for j in tup])
    n = lp.n
    lp.rows.append(np.concatenate([-pos * t1, [1.0]]))
    lp.rhs.append(float(pos @ t0))
    lp.rows.append(np.concatenate([neg * t1, [1.0]]))
    lp.rhs.append(float(-(neg @ t0)))
    for i in range(n - 1):
        if tup[i] == tup[i + 1]:
            row = np.zeros(n + 1)
            row[i], row[i + 1] = 1.0, -1.0
            lp.rows.append(row)
            lp.rhs.append(-gap_cm / facets[tup[i]].length)


def rotations(tup: tuple[int, ...]) -> list[tuple[int, ...]]:
    """Distinct cyclic rotations of a facet tuple whose repeated facets stay consecutive
    inside the tuple (the MIP orders fingers sharing a facet only for i, i + 1 < N)."""
    out: list[tuple[int, ...]] = []
    for k in range(len(tup)):
        rot = tup[k:] + tup[:k]
        if len(set(rot)) < len(rot) and rot[0] == rot[-1]:
            continue
        if rot not in out:
            out.append(rot)
    return out


def contacts(facets: list[ContactFacet], tup: tuple[int, ...], rho: np.ndarray) -> np.ndarray:
    """Final contact points (N, 2) cm, as the MIP places them."""
    return np.array(
        [
            facets[j].point(r) + CONTACT_CLEARANCE * facets[j].normal
            for j, r in zip(tup, rho, strict=True)
        ]
    )


def gripper_violation(points_cm: np.ndarray, gc: GripperConstraints) -> float:
    """Largest violation (cm) of the gripper constraints by final contacts, with each
    gripper's best yaw sector (a jaw vector on a sector boundary may use either) and the best
    separating direction (0 = satisfied)."""
    worst = 0.0
    centres, sectors = [], []
    for g in gc.grippers:
        a, b = g.fingers
        d = points_cm[b] - points_cm[a]
        stroke = max(float(r @ d) - ub * CM for r, ub in g.stroke_rows())
        per_sector = [
            max(lb * CM - float(r @ d) for r, lb in g.sector_rows(k))
            for k in range(len(g.yaw_candidates))
        ]
        best = min(per_sector)
        c = 0.5 * (points_cm[a] + points_cm[b])
        reach = np.asarray(g.reach_A, float) @ c - np.asarray(g.reach_b, float) * CM
        worst = max(worst, best, stroke, float(np.max(reach, initial=0.0)))
        centres.append(c)
        sectors.append([k for k, v in enumerate(per_sector) if v <= best + 1e-9])
    if hands_apart(gc):
        diff = centres[1] - centres[0]
        short = min(
            required_separation(gc, a, pair) * CM
            - float(np.array([math.cos(a), math.sin(a)]) @ diff)
            for a in separating_directions(gc)
            for pair in itertools.product(*sectors)
        )
        worst = max(worst, short)
    return worst


def _gripper_alone_feasible(facets, tup, g: Gripper, sector: int) -> bool:
    """Can this gripper alone hold its two fingers on their facets in this yaw sector? (LP)"""
    lp = _RhoLP(facets, tup)
    _add_gripper(lp, g, sector)
    lp.rows.append(np.eye(lp.n + 1)[-1])  # m <= 0: a pure feasibility problem
    lp.rhs.append(0.0)
    return lp.solve() is not None


def _best_for_rotation(
    facets, tup, gc: GripperConstraints, gap_cm: float, min_margin: float
) -> GripperGraspCandidate | None:
    rays = extreme_rays(np.array([-facets[j].normal for j in tup]).T)
    if len(rays) < 2:
        return None
    yaw_options = []
    for g in gc.grippers:
        ok = [k for k in range(len(g.yaw_candidates)) if _gripper_alone_feasible(facets, tup, g, k)]
        if not ok:
            return None
        yaw_options.append(ok)
    two = hands_apart(gc)
    best: GripperGraspCandidate | None = None
    for yaws in itertools.product(*yaw_options):
        for jp, jn in itertools.permutations(range(len(rays)), 2):
            # Without the hand distance first: adding it cannot raise the margin, so when the
            # answer already keeps the hands apart it is the best over all directions.
            for direction in (-1, *range(len(gc.directions))) if two else (-1,):
                lp = _RhoLP(facets, tup)
                _tau_and_spacing(lp, facets, tup, rays[jp], rays[jn], gap_cm)
                for g, k in zip(gc.grippers, yaws, strict=True):
                    _add_gripper(lp, g, k)
                if direction >= 0:
                    _add_hand_distance(lp, gc, direction, yaws)
                got = lp.solve()
                if got is None:
                    if direction < 0:
                        break  # infeasible without the hand distance: infeasible with it
                    continue
                if direction < 0 and two:
                    held = _separating(contacts(facets, tup, got[1]), gc, yaws)
                    if held is None:
                        continue
                    direction = held
                if got[0] >= min_margin and (best is None or got[0] > best.margin + 1e-9):
                    best = GripperGraspCandidate(
                        tup, rays[jp], rays[jn], got[0], got[1], tuple(yaws), direction
                    )
                break
    return best


def _separating(
    points_cm: np.ndarray, gc: GripperConstraints, sectors: tuple[int, int]
) -> int | None:
    """A separating direction k that keeps the footprints apart at these contacts, or None."""
    (a1, b1), (a2, b2) = (g.fingers for g in gc.grippers)
    diff = 0.5 * (points_cm[a2] + points_cm[b2] - points_cm[a1] - points_cm[b1])
    for k, ang in enumerate(separating_directions(gc)):
        if (
            math.cos(ang) * diff[0] + math.sin(ang) * diff[1]
            >= required_separation(gc, ang, sectors) * CM - 1e-9
        ):
            return k
    return None


def gripper_grasp_candidates(
    om: ObjectModel,
    candidates: list[GraspCandidate],
    gc: GripperConstraints,
    gap_cm: float,
    min_margin: float = 0.05,
) -> list[GripperGraspCandidate]:
    """Robot-holdable final grasps from the free-finger `candidates`, best margin first.

    Every rotation of every candidate's facet tuple is tried with all yaw / separating
    direction / ray-pair choices; per rotated tuple the best LP margin is kept. A tuple
    without free-finger form closure cannot have it with the grippers either, so the free
    candidates (all tuples with margin >= min_margin) are a complete starting set.
    """
    if not candidates:
        return []
    check_gripper_constraints(gc, len(candidates[0].facets))
    out: list[GripperGraspCandidate] = []
    seen: set[tuple[int, ...]] = set()
    for cand in candidates:
        for tup in rotations(tuple(cand.facets)):
            if tup in seen:
                continue
            seen.add(tup)
            best = _best_for_rotation(om.facets, tup, gc, gap_cm, min_margin)
            if best is not None:
                out.append(best)
    out.sort(key=lambda c: -c.margin)
    return out
