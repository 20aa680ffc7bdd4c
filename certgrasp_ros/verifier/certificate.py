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
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from certgrasp_ros.errors import InputError
from certgrasp_ros.verifier.cspace_cells import prepare_pieces
from certgrasp_ros.verifier.form_closure import FormClosure, form_closure
from certgrasp_ros.verifier.initial_set import InitialSet, certified_initial_set
from certgrasp_ros.verifier.reach import Reach, ReachResult

DEFAULTS = {
    "dtheta_deg": 0.5,
    "max_finger_step": 0.002,  # m
    "theta_max_deg": 90.0,
    "eps_xy": 1.5e-3,  # m
    "eps_theta_deg": 1.5,
    "contact_tol": 5e-4,  # m
    "penetration_tol": 1e-6,  # m
    "disc_step_deg": 15.0,
}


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
        lim = [None if x is None else [math.degrees(x[0]), math.degrees(x[1])]
               for x in self.limit_orientations]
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


def verify_plan(pieces, finger_radius: float, waypoints, *, dtheta_deg: float | None = None,
                max_finger_step: float | None = None, theta_max_deg: float | None = None,
                eps_xy: float | None = None, eps_theta_deg: float | None = None,
                contact_tol: float | None = None, penetration_tol: float | None = None,
                disc_step_deg: float | None = None,
                q0_box: tuple[float, ...] | None = None) -> Certificate:
    """Certify (or refuse) a plan. pieces: convex CCW (k,2) arrays in metres (object frame =
    goal frame); waypoints: (N_T, N, 2) finger centres. Options default to DEFAULTS.
    q0_box (x1, x2, y1, y2 in m, θ1, θ2 in degrees): a box of initial poses the plan is asked
    to certify; then Q0 must contain it (check `q0_holds_box`)."""
    t_start = time.perf_counter()
    opt = _options(locals())
    box = check_q0_box(q0_box)
    # Same validation as plan files: convex pieces made CCW (the half-plane geometry
    # relies on it), finite waypoints of one finger count, radius >= 0.
    from certgrasp_ros.plan_file import plan_finger_radius, plan_pieces, plan_waypoints

    as_plan = {"object": {"pieces": [np.asarray(p, dtype=float).tolist() for p in pieces]},
               "finger_radius": finger_radius.item() if isinstance(finger_radius, np.generic)
               else finger_radius,
               "waypoints": np.asarray(waypoints, dtype=float).tolist()}
    pieces = plan_pieces(as_plan, "verify_plan")
    radius = plan_finger_radius(as_plan, "verify_plan")
    wp = plan_waypoints(as_plan, "verify_plan")
    if wp.ndim != 3 or wp.shape[2] != 2:
        raise InputError("verify_plan: waypoints must have shape (time steps, fingers, 2)")
    dtheta = math.radians(opt["dtheta_deg"])
    checks = dict.fromkeys(
        ("goal_free", "caged_at_start", "compact_throughout", "unique_throughout",
         "monotone_shrinking", "converges_to_goal", "form_closure", "q0_nonempty"), False)
    reasons: list[str] = []

    obj = shapely.union_all([Polygon(p) for p in pieces])
    goal_reasons = _goal_free(obj, radius, wp, opt["penetration_tol"])
    checks["goal_free"] = not goal_reasons
    reasons += goal_reasons

    ps = prepare_pieces(pieces, radius, dtheta, math.radians(opt["disc_step_deg"]))
    reach = Reach(ps, wp, dtheta, math.radians(opt["theta_max_deg"]), opt["max_finger_step"])
    res = reach.run()
    fail = res.failure
    n_t = len(wp)

    checks["caged_at_start"] = res.start is not None
    if fail is not None:
        reasons.append(fail.text)
    checks["compact_throughout"] = fail is None
    split = [lr for lr in res.layers if lr.groups > 1]
    checks["unique_throughout"] = fail is None and not split
    if split:
        reasons.append(f"the caging component splits at t = {split[0].layer.ta + 1:.2f}")

    # Limit orientations per waypoint (instants), and the final set.
    snaps = ([res.start] if res.start is not None else []) + res.instants
    limits: list[tuple[float, float] | None] = [None] * n_t
    for w, snap in enumerate(snaps[:n_t]):
        limits[w] = reach.theta_range(snap)
    final_mm = final_deg = None
    if fail is None and len(snaps) == n_t:
        last = snaps[-1]
        lo, hi = reach.theta_range(last)
        final_deg = math.degrees(max(abs(lo), abs(hi)))
        final_mm = 1e3 * max(_max_norm(r) for r in reach.regions(last))
        checks["converges_to_goal"] = (final_mm <= opt["eps_xy"] * 1e3
                                       and final_deg <= opt["eps_theta_deg"] + 1e-9)
        if not checks["converges_to_goal"]:
            reasons.append(
                f"the reachable set at the end does not shrink to the goal: it spans "
                f"{final_mm:.2f} mm and ±{final_deg:.2f}° (allowed {opt['eps_xy'] * 1e3:.2f} mm"
                f" and ±{opt['eps_theta_deg']:.2f}°)")
        widths = [hi - lo for lo, hi in (x for x in limits if x is not None)]
        grow = [w for w in range(1, len(widths)) if widths[w] > widths[w - 1] + dtheta + 1e-12]
        checks["monotone_shrinking"] = not grow
        if grow:
            w = grow[0]
            reasons.append(
                f"the limit orientations widen from t = {w} to t = {w + 1} "
                f"({math.degrees(widths[w - 1]):.1f}° to {math.degrees(widths[w]):.1f}°)")

    closure = form_closure(pieces, radius, wp[-1], opt["contact_tol"])
    checks["form_closure"] = closure.closed
    if not closure.closed:
        reasons.append(closure.reason)

    q0 = InitialSet(dtheta=dtheta)
    if res.start is not None:
        q0 = certified_initial_set(ps, wp[0], dtheta, res.start.k_range)
    q0_dict = _q0_dict(q0)
    checks["q0_nonempty"] = not q0.empty
    if res.start is not None and q0.empty:
        reasons.append("the certified initial set Q0 is empty: no pose with any slack around "
                       "the goal is guaranteed (the fingers start in contact)")
    if box is not None:
        x1, x2, y1, y2, t1, t2 = box
        q0_dict["required_box"] = {"x": [x1, x2], "y": [y1, y2], "theta_deg": [t1, t2]}
        checks["q0_holds_box"] = q0.holds_box((x1, x2, y1, y2, math.radians(t1),
                                               math.radians(t2)))
        if not checks["q0_holds_box"]:
            reasons.append(f"the certified initial set Q0 does not contain the requested box "
                           f"{box_text(box)}")

    certified = all(checks.values())
    if certified and reasons:  # defensive: a reason always means not certified
        certified = False
    return Certificate(
        certified=certified,
        checks=checks,
        form_closure_margin=float(closure.margin),
        q0=q0_dict,
        limit_orientations=limits,
        final_extent_mm=final_mm,
        final_extent_deg=final_deg,
        reasons=reasons,
        verify_time_s=round(time.perf_counter() - t_start, 3),
        resolution={
            "dtheta_deg": opt["dtheta_deg"],
            "max_finger_step_m": opt["max_finger_step"],
            "theta_max_deg": opt["theta_max_deg"],
            "eps_xy_m": opt["eps_xy"],
            "eps_theta_deg": opt["eps_theta_deg"],
            "contact_tol_m": opt["contact_tol"],
            "penetration_tol_m": opt["penetration_tol"],
            "disc_chord_deg": opt["disc_step_deg"],
        },
        stats={"cells": res.cells_evaluated, "time_intervals": len(reach.layers),
               "contacts": len(closure.contacts)},
        initial_set=q0,
        reach=res,
        closure=closure,
    )


def verify_plan_file(path, **options) -> Certificate:
    """Load a plan file (InputError on bad input) and verify it (verify_plan_dict)."""
    from certgrasp_ros.plan_file import load_plan

    return verify_plan_dict(load_plan(path), **options)


def verify_plan_dict(plan: dict, **options) -> Certificate:
    """Verify a loaded plan: its waypoints (verify_plan) and, when it carries one, its joint
    trajectory against them (trajectory_matches_fingers); certified only if both hold."""
    from certgrasp_ros.plan_file import plan_finger_radius, plan_pieces, plan_waypoints
    from certgrasp_ros.verifier.trajectory import check_plan_trajectory, mismatch_reason

    check = check_plan_trajectory(plan)  # first: a malformed trajectory fails fast
    cert = verify_plan(plan_pieces(plan), plan_finger_radius(plan), plan_waypoints(plan),
                       **options)
    if check is not None:
        cert.checks["trajectory_matches_fingers"] = check.matches
        cert.trajectory = check.to_dict()
        if not check.matches:
            cert.reasons.append(mismatch_reason(check))
            cert.certified = False
        cert.verify_time_s = round(cert.verify_time_s + check.check_time_s, 3)
    return cert


def _options(given: dict) -> dict:
    opt = {}
    for key, default in DEFAULTS.items():
        value = given.get(key)
        value = default if value is None else value
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value) or value <= 0:
            raise InputError(f"verifier option {key} must be a positive number, got {value!r}")
        opt[key] = float(value)
    if opt["dtheta_deg"] > 10:
        raise InputError(f"dtheta {opt['dtheta_deg']}° is too coarse (at most 10°)")
    if opt["eps_theta_deg"] < opt["dtheta_deg"]:
        raise InputError(f"eps_theta ({opt['eps_theta_deg']}°) must be at least dtheta "
                         f"({opt['dtheta_deg']}°): the final set is at least one Δθ wide")
    if opt["theta_max_deg"] < 2 * opt["dtheta_deg"] or opt["theta_max_deg"] > 180:
        raise InputError("theta_max must be between 2·dtheta and 180°")
    if opt["max_finger_step"] > 0.1:
        raise InputError(f"max finger step {opt['max_finger_step']} m is too coarse")
    return opt


def check_q0_box(q0_box, theta: float | None = None) -> tuple[float, ...] | None:
    """The box as six floats (m, m, m, m, deg, deg), or InputError; None stays None. With
    `theta` (deg) its θ range must also lie within ±theta, the range a plan certifies."""
    if q0_box is None:
        return None
    try:
        box = tuple(float(v) for v in q0_box)
    except (TypeError, ValueError):
        raise InputError(f"q0_box must be six numbers x1,x2,y1,y2,th1,th2, got {q0_box!r}") \
            from None
    if len(box) != 6 or not all(math.isfinite(v) for v in box):
        raise InputError(f"q0_box must be six finite numbers x1,x2,y1,y2,th1,th2, got "
                         f"{q0_box!r}")
    x1, x2, y1, y2, t1, t2 = box
    if not (x1 <= 0 <= x2 and y1 <= 0 <= y2 and t1 <= 0 <= t2):
        raise InputError("the Q0 box must contain the goal (x1 <= 0 <= x2, y1 <= 0 <= y2, "
                         "th1 <= 0 <= th2)")
    if theta is not None and (t1 < -theta - 1e-9 or t2 > theta + 1e-9):
        raise InputError(f"--q0 θ range [{t1:g}, {t2:g}]° must lie within the certified "
                         f"range ±{theta:g}° (--theta)")
    return box


def parse_q0_box(text: str | None, theta: float | None = None) -> tuple[float, ...] | None:
    """A --q0 / q0_box text as (x1, x2, y1, y2 in m, th1, th2 in degrees), or InputError;
    here, not in a CLI module, because the nodes parse the same text. With `theta` (deg)
    its θ range must also lie within ±theta, the range a plan certifies."""
    if text is None:
        return None
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != 6:
        raise InputError(f"--q0 '{text}': expected six numbers x1,x2,y1,y2,th1,th2")
    return check_q0_box(vals, theta)


def box_text(box: tuple[float, ...]) -> str:
    """x [a, b] mm, y [c, d] mm, θ [e, f]° for a box in m, m, m, m, deg, deg."""
    x1, x2, y1, y2, t1, t2 = box
    return (f"x [{x1 * 1e3:g}, {x2 * 1e3:g}] mm, y [{y1 * 1e3:g}, {y2 * 1e3:g}] mm, "
            f"θ [{t1:g}, {t2:g}]°")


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
                reasons.append(f"finger {i + 1} penetrates the object {where} "
                               f"(depth {1e3 * depth:.3f} mm)")
                break
        else:
            for w in range(n_t - 1):
                seg = LineString([wp[w, i], wp[w + 1, i]])
                if seg.length == 0:
                    continue
                hits = (obj.distance(seg) < radius - tol) if shrunk is None \
                    else seg.intersects(shrunk)
                if hits:
                    reasons.append(f"finger {i + 1} passes through the object at the goal pose "
                                   f"between t = {w + 1} and t = {w + 2}")
                    break
    return reasons


def _max_norm(region) -> float:
    b = region.bounds
    corners = np.array([[b[0], b[1]], [b[0], b[3]], [b[2], b[1]], [b[2], b[3]]])
    return float(np.max(np.linalg.norm(corners, axis=1)))


def _q0_dict(q0: InitialSet) -> dict:
    lo, hi = q0.theta_range()
    box = None
    if q0.inner_box is not None:
        (x1, x2), (y1, y2), (t1, t2) = q0.inner_box
        box = {"x": [float(x1), float(x2)], "y": [float(y1), float(y2)],
               "theta_deg": [math.degrees(t1), math.degrees(t2)]}
    g_lo, g_hi = q0.goal_theta_range()
    return {
        "theta_range_deg": [math.degrees(lo), math.degrees(hi)],
        "goal_theta_range_deg": [math.degrees(g_lo), math.degrees(g_hi)],
        "area_at_theta0_m2": float(q0.area_at_theta0),
        "inner_box": box,
    }
