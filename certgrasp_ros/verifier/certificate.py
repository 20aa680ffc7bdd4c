"""verify_plan: decide a plan's certificate from pieces, finger radius and waypoints only.

The verdict is the conjunction of:
  goal_free            no finger penetrates the object at the goal pose, at any time
                       (exact: segment-to-polygon distances); a witness that the goal's
                       component exists all along;
  caged_at_start       the goal's component at t = 1 is bounded in x, y and θ;
  compact_throughout   no reachable pose escapes or turns to ±θ_max at any sub-step;
  unique_throughout    the reachable poses form one linked group in every time interval;
  monotone_shrinking   the width of the limit orientations does not grow (± one Δθ);
  converges_to_goal    at the end every reachable pose is within eps of q*;
  form_closure         the final contacts are in first-order form closure (LP);
  q0_nonempty          the certified initial set Q0 has poses (not only q* itself);
and, for a plan file with a joint trajectory (verify_plan_dict, verifier/trajectory.py):
  trajectory_matches_fingers  every configuration the executor streams puts the fingers
                       on the certified paths (forward kinematics); the certificate then
                       names that trajectory by its digest.
Time t in messages counts waypoints from 1, as in the paper.

Why "certified" can be trusted: every pose the object can reach, from any pose of the caging
component at t = 1, lies in the reached nodes (reach.py), so escapes, turning past θ_max and
a final spread beyond eps cannot be missed. Q0 is an under-approximation (initial_set.py).
Known limits: results are "up to the resolution" (the final set is within final_extent of
q*); a sub-pocket of the true component that splits off and vanishes (a jam) while staying
within one cell's slack of the main pocket is not distinguishable from it — finer --dtheta
and --max-finger-step shrink that slack; friction (wedging) is outside the model.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from certgrasp_ros.errors import InputError
from certgrasp_ros.plan_file import (
    check_finger_radius,
    check_pieces,
    check_waypoints,
    load_plan,
    plan_finger_radius,
    plan_pieces,
    plan_waypoints,
)
from certgrasp_ros.q0_box import box_text, check_q0_box, parse_q0_box
from certgrasp_ros.verifier.cspace_cells import prepare_pieces
from certgrasp_ros.verifier.form_closure import FormClosure, form_closure
from certgrasp_ros.verifier.initial_set import InitialSet, certified_initial_set
from certgrasp_ros.verifier.reach import Reach, ReachResult

# parse_q0_box and box_text are imported here by callers that predate certgrasp_ros.q0_box.
__all__ = [
    "DEFAULTS",
    "Certificate",
    "VerifierOptions",
    "box_text",
    "check_q0_box",
    "parse_q0_box",
    "verify_plan",
    "verify_plan_dict",
    "verify_plan_file",
]

# The checks of every certificate, in the order the certificate lists them; a requested Q0
# box adds q0_holds_box and a joint trajectory trajectory_matches_fingers after them.
CHECKS = (
    "goal_free",
    "caged_at_start",
    "compact_throughout",
    "unique_throughout",
    "monotone_shrinking",
    "converges_to_goal",
    "form_closure",
    "q0_nonempty",
)


@dataclass(frozen=True)
class VerifierOptions:
    """The verifier's resolution and tolerances, checked when made (InputError), and the box
    of initial poses Q0 must contain (q0_box: x1, x2, y1, y2 in m, θ1, θ2 in degrees)."""

    dtheta_deg: float = 0.5
    max_finger_step: float = 0.002  # m
    theta_max_deg: float = 90.0
    eps_xy: float = 1.5e-3  # m
    eps_theta_deg: float = 1.5
    contact_tol: float = 5e-4  # m
    penetration_tol: float = 1e-6  # m
    disc_step_deg: float = 15.0
    q0_box: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for key in DEFAULTS:
            value = getattr(self, key)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
                or value <= 0
            ):
                raise InputError(f"verifier option {key} must be a positive number, got {value!r}")
            object.__setattr__(self, key, float(value))
        if self.dtheta_deg > 10:
            raise InputError(f"dtheta {self.dtheta_deg}° is too coarse (at most 10°)")
        if self.eps_theta_deg < self.dtheta_deg:
            raise InputError(
                f"eps_theta ({self.eps_theta_deg}°) must be at least dtheta "
                f"({self.dtheta_deg}°): the final set is at least one Δθ wide"
            )
        if self.theta_max_deg < 2 * self.dtheta_deg or self.theta_max_deg > 180:
            raise InputError("theta_max must be between 2·dtheta and 180°")
        if self.max_finger_step > 0.1:
            raise InputError(f"max finger step {self.max_finger_step} m is too coarse")
        object.__setattr__(self, "q0_box", check_q0_box(self.q0_box))

    @classmethod
    def given(cls, **options) -> VerifierOptions:
        """The options as verify_plan takes them, where None stands for the default."""
        return cls(**{key: value for key, value in options.items() if value is not None})

    @property
    def dtheta(self) -> float:
        """The orientation cell width in radians."""
        return math.radians(self.dtheta_deg)

    def resolution(self) -> dict:
        """The certificate's record of the resolution the verdict holds at (SI names)."""
        return {
            "dtheta_deg": self.dtheta_deg,
            "max_finger_step_m": self.max_finger_step,
            "theta_max_deg": self.theta_max_deg,
            "eps_xy_m": self.eps_xy,
            "eps_theta_deg": self.eps_theta_deg,
            "contact_tol_m": self.contact_tol,
            "penetration_tol_m": self.penetration_tol,
            "disc_chord_deg": self.disc_step_deg,
        }


DEFAULTS = {f.name: f.default for f in fields(VerifierOptions) if f.name != "q0_box"}


@dataclass
class Certificate:
    certified: bool
    checks: dict[str, bool]
    form_closure_margin: float
    q0: dict
    limit_orientations: list[tuple[float, float] | None]  # radians, per waypoint
    final_extent_mm: float | None
    final_extent_deg: float | None
    reasons: list[str]
    verify_time_s: float
    resolution: dict
    stats: dict = field(default_factory=dict)
    trajectory: dict | None = None  # the joint trajectory verdict (verify_plan_dict)
    # Kept for pictures and simulations (not serialised).
    initial_set: InitialSet | None = None
    reach: ReachResult | None = None
    closure: FormClosure | None = None

    def sample_q0(self, n: int, rng: np.random.Generator | None = None) -> np.ndarray:
        """n certified initial poses (x, y, θ) drawn from Q0 (empty if Q0 is empty)."""
        if self.initial_set is None:
            return np.zeros((0, 3))
        return self.initial_set.sample(n, rng if rng is not None else np.random.default_rng(0))

    def to_dict(self) -> dict:
        lim = [
            None if x is None else [math.degrees(x[0]), math.degrees(x[1])]
            for x in self.limit_orientations
        ]
        return {
            "certified": self.certified,
            **self.checks,
            "form_closure_margin": self.form_closure_margin,
            "q0": self.q0,
            "limit_orientations_deg": lim,
            "final_extent_mm": self.final_extent_mm,
            "final_extent_deg": self.final_extent_deg,
            "reasons": list(self.reasons),
            "verify_time_s": self.verify_time_s,
            "resolution": self.resolution,
            "stats": self.stats,
            **({} if self.trajectory is None else {"trajectory": self.trajectory}),
            "verifier": "certgrasp_ros.verifier (independent polygon C-space reachability)",
        }


# A check's outcome: whether it holds, and the reasons it does not (none when it holds, and
# none when an earlier failure already says why it cannot be decided).
Verdict = tuple[bool, list[str]]


def verify_plan(
    pieces,
    finger_radius: float,
    waypoints,
    *,
    dtheta_deg: float | None = None,
    max_finger_step: float | None = None,
    theta_max_deg: float | None = None,
    eps_xy: float | None = None,
    eps_theta_deg: float | None = None,
    contact_tol: float | None = None,
    penetration_tol: float | None = None,
    disc_step_deg: float | None = None,
    q0_box: tuple[float, ...] | None = None,
    first_failure: bool = False,
) -> Certificate:
    """Certify (or refuse) a plan. pieces: convex CCW (k,2) arrays in metres (object frame =
    goal frame); waypoints: (N_T, N, 2) finger centres. Options default to DEFAULTS.
    q0_box (x1, x2, y1, y2 in m, θ1, θ2 in degrees): a box of initial poses the plan is asked
    to certify; then Q0 must contain it (check `q0_holds_box`). first_failure: the planner
    needs only the verdict for an answer it may reject, so the reachability stops where the
    caging component first splits (the certificate then gives that reason alone); a plan
    that certifies gets the same certificate either way."""
    t_start = time.perf_counter()
    opt = VerifierOptions.given(
        dtheta_deg=dtheta_deg,
        max_finger_step=max_finger_step,
        theta_max_deg=theta_max_deg,
        eps_xy=eps_xy,
        eps_theta_deg=eps_theta_deg,
        contact_tol=contact_tol,
        penetration_tol=penetration_tol,
        disc_step_deg=disc_step_deg,
        q0_box=q0_box,
    )
    pieces, radius, wp = _checked_input(pieces, finger_radius, waypoints)
    return _certificate(pieces, radius, wp, opt, t_start, first_failure)


def _certificate(
    pieces: list[np.ndarray],
    radius: float,
    wp: np.ndarray,
    opt: VerifierOptions,
    t_start: float,
    first_failure: bool,
) -> Certificate:
    """verify_plan on checked input: the reachability, then each check on its results."""
    n_t = len(wp)
    goal_free = _check_goal_free(pieces, radius, wp, opt)
    ps = prepare_pieces(pieces, radius, opt.dtheta, math.radians(opt.disc_step_deg))
    reach, res = _reachability(ps, wp, opt, first_failure)
    limits = _limit_orientations(reach, res, n_t)
    final = _final_extent(reach, res, n_t)  # (mm, deg), None when the end is not reached
    closure = form_closure(pieces, radius, wp[-1], opt.contact_tol)
    q0 = InitialSet(dtheta=opt.dtheta)
    if res.start is not None:
        q0 = certified_initial_set(ps, wp[0], opt.dtheta, res.start.k_range)

    # In the order their reasons are listed; the certificate lists the checks as CHECKS.
    verdicts: dict[str, Verdict] = {
        "goal_free": goal_free,
        "caged_at_start": (res.start is not None, []),
        "compact_throughout": _check_compact(res),
        "unique_throughout": _check_unique(res),
        "converges_to_goal": _check_converges(final, opt),
        "monotone_shrinking": _check_monotone(limits, final, opt),
        "form_closure": (closure.closed, [] if closure.closed else [closure.reason]),
        "q0_nonempty": _check_q0_nonempty(q0, res),
    }
    if opt.q0_box is not None:
        verdicts["q0_holds_box"] = _check_q0_holds_box(q0, opt.q0_box)
    order = [*CHECKS, *(name for name in verdicts if name not in CHECKS)]
    checks = {name: verdicts[name][0] for name in order}
    reasons = [reason for _, why in verdicts.values() for reason in why]
    return Certificate(
        # a reason always means not certified, even if every check claims to hold
        certified=all(checks.values()) and not reasons,
        checks=checks,
        form_closure_margin=float(closure.margin),
        q0=_q0_dict(q0, opt.q0_box),
        limit_orientations=limits,
        final_extent_mm=None if final is None else final[0],
        final_extent_deg=None if final is None else final[1],
        reasons=reasons,
        verify_time_s=round(time.perf_counter() - t_start, 3),
        resolution=opt.resolution(),
        stats={
            "cells": res.cells_evaluated,
            "time_intervals": len(reach.layers),
            "contacts": len(closure.contacts),
        },
        initial_set=q0,
        reach=res,
        closure=closure,
    )


def verify_plan_file(path, **options) -> Certificate:
    """Load a plan file (InputError on bad input) and verify it (verify_plan_dict)."""
    return verify_plan_dict(load_plan(path), **options)


def verify_plan_dict(plan: dict, **options) -> Certificate:
    """Verify a loaded plan: its waypoints (verify_plan) and, when it carries one, its joint
    trajectory against them (trajectory_matches_fingers); certified only if both hold."""
    from certgrasp_ros.verifier.trajectory import check_plan_trajectory, mismatch_reason

    check = check_plan_trajectory(plan)  # first: a malformed trajectory fails fast
    cert = verify_plan(plan_pieces(plan), plan_finger_radius(plan), plan_waypoints(plan), **options)
    if check is not None:
        cert.checks["trajectory_matches_fingers"] = check.matches
        cert.trajectory = check.to_dict()
        if not check.matches:
            cert.reasons.append(mismatch_reason(check))
            cert.certified = False
        cert.verify_time_s = round(cert.verify_time_s + check.check_time_s, 3)
    return cert


def _checked_input(pieces, finger_radius, waypoints) -> tuple[list[np.ndarray], float, np.ndarray]:
    """The plan-file checks on verify_plan's arguments: convex pieces made CCW (the
    half-plane geometry relies on it), finite waypoints of one finger count, radius >= 0."""
    raw_pieces = [np.asarray(p, dtype=float).tolist() for p in pieces]
    if isinstance(finger_radius, np.generic):
        finger_radius = finger_radius.item()
    raw_waypoints = np.asarray(waypoints, dtype=float).tolist()
    pieces = check_pieces(raw_pieces, "verify_plan")
    radius = check_finger_radius(finger_radius, "verify_plan")
    wp = check_waypoints(raw_waypoints, "verify_plan")
    if wp.ndim != 3 or wp.shape[2] != 2:
        raise InputError("verify_plan: waypoints must have shape (time steps, fingers, 2)")
    return pieces, radius, wp


def _check_goal_free(pieces, radius: float, wp: np.ndarray, opt: VerifierOptions) -> Verdict:
    reasons = _goal_free(
        shapely.union_all([Polygon(p) for p in pieces]), radius, wp, opt.penetration_tol
    )
    return not reasons, reasons


def _check_compact(res: ReachResult) -> Verdict:
    """No reachable pose escapes or turns to ±θ_max (the reachability's failure)."""
    return res.failure is None, [] if res.failure is None else [res.failure.text]


def _check_unique(res: ReachResult) -> Verdict:
    """One linked group of reachable poses in every time interval."""
    split = [lr for lr in res.layers if lr.groups > 1]
    reasons = [f"the caging component splits at t = {split[0].layer.ta + 1:.2f}"] if split else []
    return res.failure is None and not split, reasons


def _reachability(
    ps, wp: np.ndarray, opt: VerifierOptions, first_failure: bool
) -> tuple[Reach, ReachResult]:
    """The search over the free configuration space at the options' resolution, and its
    result; the search is kept for the checks that read its cells."""
    reach = Reach(
        ps,
        wp,
        opt.dtheta,
        math.radians(opt.theta_max_deg),
        opt.max_finger_step,
        stop_at_split=first_failure,
    )
    return reach, reach.run()


def _snapshots(res: ReachResult) -> list:
    """The reachable set at each waypoint reached: the caged start, then each instant."""
    return ([res.start] if res.start is not None else []) + res.instants


def _limit_orientations(
    reach: Reach, res: ReachResult, n_t: int
) -> list[tuple[float, float] | None]:
    """The reachable orientation range at each waypoint (radians), None past the last one
    reached."""
    limits: list[tuple[float, float] | None] = [None] * n_t
    for w, snap in enumerate(_snapshots(res)[:n_t]):
        limits[w] = reach.theta_range(snap)
    return limits


def _final_extent(reach: Reach, res: ReachResult, n_t: int) -> tuple[float, float] | None:
    """How far the final reachable set spreads from the goal (mm, degrees); None when the
    reachability failed or stopped before the last waypoint, so there is no final set."""
    snaps = _snapshots(res)
    if res.failure is not None or len(snaps) != n_t:
        return None
    lo, hi = reach.theta_range(snaps[-1])
    final_deg = math.degrees(max(abs(lo), abs(hi)))
    final_mm = 1e3 * max(_max_norm(r) for r in reach.regions(snaps[-1]))
    return final_mm, final_deg


def _check_converges(final: tuple[float, float] | None, opt: VerifierOptions) -> Verdict:
    """Every final reachable pose within eps of q*; undecided (False, no reason of its own)
    without a final set."""
    if final is None:
        return False, []
    final_mm, final_deg = final
    if final_mm <= opt.eps_xy * 1e3 and final_deg <= opt.eps_theta_deg + 1e-9:
        return True, []
    return False, [
        f"the reachable set at the end does not shrink to the goal: it spans "
        f"{final_mm:.2f} mm and ±{final_deg:.2f}° (allowed {opt.eps_xy * 1e3:.2f} mm"
        f" and ±{opt.eps_theta_deg:.2f}°)"
    ]


def _check_monotone(
    limits: list[tuple[float, float] | None],
    final: tuple[float, float] | None,
    opt: VerifierOptions,
) -> Verdict:
    """The limit orientations' width never grows by more than one Δθ from one waypoint to
    the next; undecided (False, no reason of its own) without a final set."""
    if final is None:
        return False, []
    widths = [hi - lo for lo, hi in (x for x in limits if x is not None)]
    grow = [w for w in range(1, len(widths)) if widths[w] > widths[w - 1] + opt.dtheta + 1e-12]
    if not grow:
        return True, []
    w = grow[0]
    return False, [
        f"the limit orientations widen from t = {w} to t = {w + 1} "
        f"({math.degrees(widths[w - 1]):.1f}° to {math.degrees(widths[w]):.1f}°)"
    ]


def _check_q0_nonempty(q0: InitialSet, res: ReachResult) -> Verdict:
    """Q0 holds poses besides q*; the reason is given only when the start is caged (else
    caged_at_start already fails)."""
    if res.start is not None and q0.empty:
        return False, [
            "the certified initial set Q0 is empty: no pose with any slack around "
            "the goal is guaranteed (the fingers start in contact)"
        ]
    return not q0.empty, []


def _check_q0_holds_box(q0: InitialSet, box: tuple[float, ...]) -> Verdict:
    x1, x2, y1, y2, t1, t2 = box
    if q0.holds_box((x1, x2, y1, y2, math.radians(t1), math.radians(t2))):
        return True, []
    return False, [
        f"the certified initial set Q0 does not contain the requested box {box_text(box)}"
    ]


def _goal_free(obj, radius: float, wp: np.ndarray, tol: float) -> list[str]:
    """Exact: every finger centre keeps signed distance >= r - tol from the object at q*,
    at every waypoint and along every straight segment between waypoints."""
    reasons = []
    n_t, n_f = wp.shape[:2]
    shrunk = None if radius > tol else obj.buffer(-(tol - radius), join_style="mitre")
    for i in range(n_f):
        for w in range(n_t):
            p = Point(wp[w, i])
            depth = radius - (-obj.boundary.distance(p) if obj.contains(p) else obj.distance(p))
            if depth > tol:
                where = "at the goal" if w == n_t - 1 else f"at t = {w + 1}"
                reasons.append(
                    f"finger {i + 1} penetrates the object {where} (depth {1e3 * depth:.3f} mm)"
                )
                break
        else:
            for w in range(n_t - 1):
                seg = LineString([wp[w, i], wp[w + 1, i]])
                if seg.length == 0:
                    continue
                hits = (
                    (obj.distance(seg) < radius - tol) if shrunk is None else seg.intersects(shrunk)
                )
                if hits:
                    reasons.append(
                        f"finger {i + 1} passes through the object at the goal pose "
                        f"between t = {w + 1} and t = {w + 2}"
                    )
                    break
    return reasons


def _max_norm(region) -> float:
    b = region.bounds
    corners = np.array([[b[0], b[1]], [b[0], b[3]], [b[2], b[1]], [b[2], b[3]]])
    return float(np.max(np.linalg.norm(corners, axis=1)))


def _q0_dict(q0: InitialSet, required: tuple[float, ...] | None) -> dict:
    """The certificate's record of Q0 and, when one was asked, of the box it must hold."""
    lo, hi = q0.theta_range()
    box = None
    if q0.inner_box is not None:
        (x1, x2), (y1, y2), (t1, t2) = q0.inner_box
        box = {
            "x": [float(x1), float(x2)],
            "y": [float(y1), float(y2)],
            "theta_deg": [math.degrees(t1), math.degrees(t2)],
        }
    g_lo, g_hi = q0.goal_theta_range()
    record = {
        "theta_range_deg": [math.degrees(lo), math.degrees(hi)],
        "goal_theta_range_deg": [math.degrees(g_lo), math.degrees(g_hi)],
        "area_at_theta0_m2": float(q0.area_at_theta0),
        "inner_box": box,
    }
    if required is not None:
        x1, x2, y1, y2, t1, t2 = required
        record["required_box"] = {"x": [x1, x2], "y": [y1, y2], "theta_deg": [t1, t2]}
    return record
