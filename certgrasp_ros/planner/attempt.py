"""One attempt: for one final grasp, loop order and model level, the MILP (HiGHS), the QP
polish of its trajectory, and the independent verifier.

The MIQP1 cost is quadratic; HiGHS does not solve MIQPs through CasADi, so the discrete
part is solved as a MILP (feasibility, zero objective: fastest), then every binary is fixed
and the convex QP with the paper's exact cost sum ||p''||^2 is solved over the same
constraints. The returned trajectory is the QP's, so the reported cost is exactly the
paper's cost of the returned waypoints.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from certgrasp_ros.planner.candidates import GraspCandidate
from certgrasp_ros.planner.model import ModelOptions, build_miqp1
from certgrasp_ros.planner.object_model import CM, ObjectModel
from certgrasp_ros.planner.options import PlanOptions
from certgrasp_ros.planner.program import solve
from certgrasp_ros.planner.schedule import Schedule, make_schedule


@dataclass
class Attempt:
    candidate: tuple[int, ...]
    status: str
    reason: str
    solve_time_s: float
    certified: bool = False
    loop: tuple[int, ...] = ()
    # seconds per stage ("build", "milp", "polish", "verify"): where an attempt's time goes
    stages: dict[str, float] = field(default_factory=dict)


def run_attempt(
    obj,
    om: ObjectModel,
    cand: GraspCandidate,
    loop: tuple[int, ...],
    level: int,
    settings: dict,
    schedule_settings: dict,
    variant: dict,
    options: PlanOptions,
    radius: float,
    time_limit: float,
):
    """One (final grasp, loop order, level, variant) attempt: MILP, QP polish, verifier.
    `settings` and `schedule_settings` are the level's model and schedule options (levels.py).
    Returns (Attempt, (waypoints, certificate, solver stats) or None, limit orientations,
    level)."""
    schedule = make_schedule(options.theta, options.steps, **schedule_settings)
    box_cm = (
        None
        if options.q0_box is None
        else tuple(v * CM for v in options.q0_box[:4])
        + tuple(math.radians(t) for t in options.q0_box[4:])
    )
    model_options = ModelOptions(fingers=options.fingers, q0_box=box_cm, **settings, **variant)
    attempt, result = try_candidate(
        obj, om, schedule, cand, loop, options, time_limit, radius, model_options
    )
    if result is not None:
        result[2].update(variant, level=level + 1)
    return attempt, result, schedule.limit_orientations(), level


def try_candidate(
    obj,
    om: ObjectModel,
    schedule: Schedule,
    cand: GraspCandidate,
    loop: tuple[int, ...],
    options: PlanOptions,
    time_limit: float,
    radius: float,
    model_options: ModelOptions,
):
    """The MILP, its QP polish and the verifier for one model; (Attempt, None) when the MILP
    has no answer."""
    t0 = time.perf_counter()
    stages: dict[str, float] = {}
    model = build_miqp1(om, schedule, cand, model_options, loop)
    if options.gripper_constraints is not None:
        from certgrasp_ros.planner.gripper_constraints import add_gripper_constraints, near_sectors

        gc = options.gripper_constraints
        sectors = getattr(cand, "yaw_indices", ())  # the final grasp's, from the filter
        add_gripper_constraints(model, near_sectors(gc, sectors) if sectors else gc)
    prog = model.program
    stages["build"] = time.perf_counter() - t0
    milp = solve(prog, solver=options.solver, time_limit=max(time_limit - 0.3, 0.5))
    stages["milp"] = time.perf_counter() - t0 - stages["build"]
    if not milp.success:
        return Attempt(
            cand.facets,
            milp.status,
            f"MILP {milp.status}",
            time.perf_counter() - t0,
            False,
            loop,
            stages,
        ), None
    fixed = {int(i): float(milp.x[i]) for b in prog.blocks.values() if b.binary for i in b.indices}
    qp_solver = "highs" if options.solver == "bonmin" else options.solver
    qp = solve(
        prog,
        solver=qp_solver,
        time_limit=max(time_limit - milp.solve_time_s, 1.0),
        fixed=fixed,
        quadratic=True,
    )
    waypoints = model.waypoints_cm(qp.x if qp.success else milp.x) / CM
    stages["polish"] = time.perf_counter() - t0 - stages["build"] - stages["milp"]
    stats = _solver_stats(options, milp, qp, qp_solver, prog, waypoints, cand, loop)
    certificate, certified, reason = None, False, ""
    if options.verify:
        waypoints, certificate, certified, reason = _certify(
            obj, radius, model, milp, qp, waypoints, stats, options
        )
    elapsed = time.perf_counter() - t0
    stages["verify"] = elapsed - stages["build"] - stages["milp"] - stages["polish"]
    return (
        Attempt(cand.facets, milp.status, reason, elapsed, certified, loop, stages),
        (waypoints, certificate, stats),
    )


def _certify(obj, radius: float, model, milp, qp, waypoints, stats: dict, options):
    """(waypoints, certificate, certified, reason): the verifier's word on the polished
    trajectory, else on the MILP's own (`stats` then names it)."""
    certificate = _verify(obj, radius, waypoints, options)
    certified = bool(certificate.get("certified"))
    if not certified and qp.success:
        raw, raw_certificate = _unpolished(obj, radius, model, milp, options)
        if raw_certificate.get("certified"):
            waypoints, certificate, certified = raw, raw_certificate, True
            stats.update(cost=trajectory_cost(raw), trajectory="milp")
    reason = ""
    if not certified:
        reason = "verifier rejected the plan: " + "; ".join(
            certificate.get("reasons") or ["no reason given"]
        )
    return waypoints, certificate, certified, reason


def _unpolished(obj, radius: float, model, milp, options: PlanOptions):
    """The MILP's own trajectory and its certificate, for when the polished one fails.

    The polish moves the trajectory inside the MIP's polytope for these binaries; the
    verifier also looks between the slices, where the MIP does not, so the MILP's own answer
    may pass where the polished one fails. A verifier call takes under a second, little next
    to the MILP."""
    raw = model.waypoints_cm(milp.x) / CM
    return raw, _verify(obj, radius, raw, options)


def _solver_stats(
    options: PlanOptions,
    milp,
    qp,
    qp_solver: str,
    prog,
    waypoints: np.ndarray,
    cand: GraspCandidate,
    loop: tuple[int, ...],
) -> dict:
    """The plan file's `solver` record of one answered attempt."""
    return {
        "solver": options.solver,
        "status": milp.status,
        "qp_solver": qp.stats.get("polish_solver", qp_solver),
        "qp_status": qp.status,
        "solve_time_s": round(milp.solve_time_s + qp.solve_time_s, 4),
        "milp_time_s": round(milp.solve_time_s, 4),
        "qp_time_s": round(qp.solve_time_s, 4),
        "binaries": prog.num_binaries,
        "constraints": prog.num_constraints,
        "variables": prog.num_variables,
        "cost": trajectory_cost(waypoints),
        "trajectory": "qp" if qp.success else "milp",
        "final_facets": list(cand.facets),
        "loop_order": list(loop),
        "form_closure_lp_margin_cm": cand.margin,
    }


def trajectory_cost(waypoints: np.ndarray) -> float:
    """The paper's cost: sum over fingers and inner steps of ||p(t+1) - 2p(t) + p(t-1)||^2 (m^2)."""
    w = np.asarray(waypoints, dtype=float)
    acc = w[2:] - 2.0 * w[1:-1] + w[:-2]
    return float(np.sum(acc**2))


def _verify(obj, radius, waypoints, options) -> dict:
    from certgrasp_ros.verifier import verify_plan

    cert = verify_plan(
        [np.asarray(p) for p in obj.pieces],
        radius,
        waypoints.tolist(),
        q0_box=options.q0_box,
        first_failure=True,  # only a certified answer's certificate is kept
        **options.verify_options,
    )
    return cert.to_dict()
