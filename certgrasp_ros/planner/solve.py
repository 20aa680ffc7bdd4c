"""Plan a certified grasp: candidates -> MILP (HiGHS) -> QP polish -> independent verifier.

The MIQP1 cost is quadratic; HiGHS does not solve MIQPs through CasADi, so the discrete
part is solved as a MILP (feasibility, zero objective: fastest), then every binary is fixed
and the convex QP with the paper's exact cost sum ||p''||^2 is solved over the same
constraints. The returned trajectory is the QP's, so the reported cost is exactly the
paper's cost of the returned waypoints.

Nothing is called certified unless `certgrasp_ros.verifier.verify_plan` says so; when the
verifier rejects a plan, the next final-grasp candidate is tried within the time limit.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from dataclasses import dataclass, field

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.geometry.objects import MAX_FINGER_RADIUS
from certgrasp_ros.planner.candidates import GraspCandidate, grasp_candidates
from certgrasp_ros.planner.loop_orders import loop_orders
from certgrasp_ros.planner.model import ModelOptions, build_miqp1, final_contacts_guess
from certgrasp_ros.planner.object_model import CM, ObjectModel, build_object_model
from certgrasp_ros.planner.program import SOLVERS, solve
from certgrasp_ros.planner.schedule import Schedule, make_schedule

DEFAULT_FINGER_RADIUS = 0.004  # m: YuMi's thin cylindrical fingers (8 mm diameter)
MIN_FINGERS = 4
# Loop orders are enumerated over all (N-1)! cyclic orders: 5040 for 8 fingers (under 2 s
# for the T), 40 k for 9 and 40 M for 12, which would run for hours before any MIP.
MAX_FINGERS = 8
MAX_LOOPS_PER_GRASP = 2
# Least time one (grasp, loop, level) MILP may use (s). At 5 s nearly every attempt at level
# 1 stopped at the floor and rpg12 was never certified at +-15 deg; 10 s certified it and
# sped up rpg02 (bench/results/highs_tuning_15, docs/planner.md). Since a level-1/2 time-out
# sends its pair to level 3 (ESCALATE_TO), 7 s is enough for rpg12 and frees time for the
# pairs after it: rpg06 at +-15 deg 14.4 s instead of 45.7 s (2026-12-16 bench).
MIN_ATTEMPT_TIME = 7.0
# ...for 4 fingers; the MILP grows with the fingers, and so does the floor (x N/4): the thin
# bar's 6-finger level-1 MILPs at +-7.5 deg solve in 6.1-6.6 s alone, and ran out of 7 s
# with the other core busy (2026-12-17).
# Least time for a junction-loop MILP (levels 4-5). The T's first junction attempt certifies
# in 32 s at +-22.5 deg and 48-66 s at +-15 deg on this machine; with 10 s or 30 % of what
# is left of 60 s it timed out at +-22.5 deg, and with 40 s (two attempts at a time, 150 s
# limit) every junction attempt at +-15 deg timed out (measured 2026-12-16).
JUNCTION_ATTEMPT_TIME = 70.0
# Per final grasp, a cascade of models from the most restricted (few binaries, solved in a
# fraction of a second) to the most flexible; each level is a sound MIQP1 on its own (the
# restrictions only remove options), with the share of the remaining time it may use.
# Each level: (model options, schedule options, share of the remaining time); an attempt
# gets at least MIN_ATTEMPT_TIME (junction loops: JUNCTION_ATTEMPT_TIME).
# 1. tight caps (limit orientations hug the schedule: monotone shrinking), restricted;
# 2. loose caps (easier to cover, kinder near the final grasp) with a short final squeeze;
# 3. loose caps, every nearby free region, more sector layouts and cap hubs.
_TIGHT = {"cap_factor": 1.25, "cap_extra": math.radians(3.0)}
_LOOSE = {"cap_factor": 1.0, "cap_extra": math.radians(12.0)}
_JUNCTION_MODEL = {"region_radius": 0.0, "layout_variants": 1, "cap_hubs": 4,
                   "final_approach": 1.0, "junctions": True}
# Levels 1-2 offer the caps every triangulation of the loop as a cover, not only one fan
# (loops of 6+ nodes only; see `cap_covers`): no fan caps the thin bar's 6-finger cage, a
# triangulation across the bar's diagonal does (certified at +-7.5 deg, 2026-12-17).
LEVELS = (
    ({"region_radius": 0.0, "layout_variants": 1, "cap_hubs": 1, "final_approach": 50.0,
      "last_segment_cage": False, "every_cover": True}, _TIGHT, 0.1),
    ({"region_radius": 0.0, "layout_variants": 1, "cap_hubs": 1, "final_approach": 1.0,
      "every_cover": True}, _LOOSE, 0.1),
    ({"region_radius": 2.5, "layout_variants": 3, "cap_hubs": 2, "final_approach": 1.0},
     _LOOSE, 0.4),
    # 4-5. multi-piece objects only: junction loops (a loop may pass through two convex
    # pieces of one C-obstacle). The T at +-15 deg has no single-piece loop beyond ~10 deg
    # of rotation, so levels 1-3 are infeasible for every grasp, while the hand-made
    # certified T plan satisfies this model (test_planner_junctions). Twice the witnesses
    # and piece binaries: slow (the T: 39-102 s per MILP over HiGHS seeds), hence last.
    # 4. one finger at a time may host a junction (one attempt per finger): the T's +-15 deg
    # MILP then takes 27-36 s, and its certified plans switch pieces at one finger or two.
    (_JUNCTION_MODEL, _TIGHT, 0.3),
    # 5. every finger may.
    (_JUNCTION_MODEL, _TIGHT, 0.3),
)
ONE_JUNCTION_LEVEL = 3  # index in LEVELS whose attempts give one finger a junction each
# Levels 1-2 (indices below this) take a fraction of a second to a few seconds per attempt:
# all workers run them before the junction lane gets a worker of its own (rpg12 at +-15
# deg, certified at level 1: 20.3 s with one worker on levels 1-2, 13 s with two).
SHARED_LEVELS = 2
ESCALATE_TO = 2  # level index a pair jumps to when a cheaper level runs out of time
# Past the time limit, attempts still running in the workers get this long to finish (their
# MILP is limited to their share; the polish and the verifier take seconds), then they
# are stopped.
OVERRUN_GRACE = 5.0


@dataclass
class PlanOptions:
    fingers: int = 4
    steps: int = 5
    theta: float = math.radians(22.5)  # rad, requested +- range
    finger_radius: float | None = None  # m; None: the object's, else DEFAULT_FINGER_RADIUS
    solver: str = "highs"
    time_limit: float = 60.0  # s, whole planning call
    max_candidates: int = 12
    # The paper's robust inner box Q0 (x1, x2, y1, y2 in m, th1, th2 in deg: the verifier's
    # and `--q0`'s units) the plan must certify: modelled in the MIP, and the verifier's Q0
    # must contain it.
    q0_box: tuple[float, ...] | None = None
    gripper_constraints: object | None = None  # planner.gripper_constraints.GripperConstraints
    verify: bool = True
    verify_options: dict = field(default_factory=dict)
    workers: int = field(default_factory=lambda: min(2, os.cpu_count() or 1))  # attempts at once


@dataclass
class Attempt:
    candidate: tuple[int, ...]
    status: str
    reason: str
    solve_time_s: float
    certified: bool = False
    loop: tuple[int, ...] = ()


@dataclass
class PlanResult:
    certified: bool
    waypoints: np.ndarray | None  # (N_T, N, 2) m, goal frame
    limit_orientations: list[list[float]]
    certificate: dict | None
    solver: dict
    attempts: list[Attempt]
    reason: str
    time_to_certified_s: float | None
    total_time_s: float
    finger_radius: float

    def plan_dict(self, obj) -> dict:
        """The plan-file contract (DESIGN §6) for this result."""
        return {
            "format": "certgrasp-plan/1",
            "object": obj.to_dict(),
            "finger_radius": self.finger_radius,
            "goal": [0.0, 0.0, 0.0],
            "waypoints": self.waypoints.tolist() if self.waypoints is not None else [],
            "limit_orientations": self.limit_orientations,
            "certificate": self.certificate or {"certified": False, "reasons": [self.reason]},
            "solver": self.solver,
        }


def check_request(obj, options: PlanOptions) -> float:
    """Validate the request; returns the finger radius (m)."""
    if options.fingers < 1:
        raise InputError(f"--fingers must be a positive integer (got {options.fingers})")
    if options.fingers < MIN_FINGERS:
        raise InputError(
            "first-order form closure in the plane needs at least 4 fingers "
            f"(asked for {options.fingers})")
    if options.fingers > MAX_FINGERS:
        raise InputError(f"--fingers must be at most {MAX_FINGERS} (got {options.fingers}): "
                         "the caging-loop orders are enumerated outside the MIP")
    if options.steps < 3:
        raise InputError(f"--steps must be >= 3 (got {options.steps})")
    if not (0.0 < options.theta < math.radians(60.0)):
        raise InputError("--theta must be in (0, 60) degrees")
    if options.solver not in SOLVERS:
        raise InputError(f"--solver must be one of {', '.join(SOLVERS)}")
    if not (options.time_limit > 0):
        raise InputError("--time-limit must be > 0 s")
    if options.q0_box is not None:
        from certgrasp_ros.q0_box import check_q0_box

        check_q0_box(options.q0_box, math.degrees(options.theta))
    radius = options.finger_radius
    if radius is None:
        radius = obj.finger_radius if obj.finger_radius is not None else DEFAULT_FINGER_RADIUS
    if not (math.isfinite(radius) and 0.0 <= radius <= MAX_FINGER_RADIUS):
        raise InputError(f"--finger-radius {radius} must be in [0, {MAX_FINGER_RADIUS:g}] m "
                         "(units are metres)")
    return float(radius)


def plan_grasp(obj, options: PlanOptions) -> PlanResult:
    """Plan, polish and verify; the first verified candidate wins."""
    t_start = time.perf_counter()
    try:
        radius = check_request(obj, options)
    except ValueError as exc:
        if isinstance(exc, InputError):
            raise
        return _failed(str(exc), [], t_start, options, None)
    om = build_object_model(obj, radius)
    gap = 2.0 * radius * CM + 0.2
    candidates = grasp_candidates(om.facets, options.fingers, gap,
                                  deadline=t_start + options.time_limit)
    if options.gripper_constraints is not None and candidates:  # grasps the grippers can hold
        from certgrasp_ros.planner.gripper_candidates import gripper_grasp_candidates

        candidates = gripper_grasp_candidates(om, candidates, options.gripper_constraints, gap)
        if not candidates:
            return _failed("no final grasp in first-order form closure that the robot's "
                           "grippers can hold (stroke, reach, the two hands' footprints)", [],
                           t_start, options, radius)
    if not candidates:
        return _failed("no final grasp in first-order form closure exists on this object's "
                       "facets for the finger radius (contacts do not fit)", [], t_start,
                       options, radius)
    attempts: list[Attempt] = []
    last_solver: dict = {}
    jobs = _Lanes(_attempt_lanes(om, candidates, options, t_start),
                  lambda cand, loop, level, variant: _attempt_args(
                      obj, om, cand, loop, level, variant, options, radius, t_start))
    # The answer is the lane's first job in order that certifies, as with one worker: a
    # certified attempt waits for the attempts of its lane that were started before it, so
    # the same request gives the same plan however the solves interleave.
    best = None  # (ticket, attempt, result, limits, level)
    deadline = t_start + options.time_limit + OVERRUN_GRACE
    for ticket, outcome, running in _completed_attempts(jobs, options.workers, deadline):
        if outcome is None:  # still running at the deadline: stopped
            facets, loop = jobs.describe(ticket)
            attempts.append(Attempt(facets, "Time limit reached",
                                    "stopped at the planning time limit", 0.0, False, loop))
            continue
        attempt, result, limits, level = outcome
        attempts.append(attempt)
        jobs.escalate(attempt, level)
        if result is not None:
            last_solver = result[2]
            if (attempt.certified or not options.verify) and (
                    best is None or (ticket[0] == best[0][0] and ticket < best[0])):
                best = (ticket, attempt, result, limits, level)
                jobs.done = True  # start nothing new
        if best is not None and not any(r[0] == best[0][0] and r < best[0] for r in running):
            return _answer(best, attempts, t_start, radius)
    if best is not None:  # earlier attempts of its lane were stopped at the deadline
        return _answer(best, attempts, t_start, radius)
    reason = _summary(attempts, options, time.perf_counter() - t_start)
    res = _failed(reason, attempts, t_start, options, radius)
    res.solver = last_solver
    return res


def _answer(best, attempts: list[Attempt], t_start: float, radius: float) -> PlanResult:
    _, attempt, (waypoints, certificate, solver_stats), limits, _ = best
    now = time.perf_counter() - t_start
    return PlanResult(attempt.certified, waypoints, limits, certificate, solver_stats,
                      attempts, "" if attempt.certified else attempt.reason,
                      now if attempt.certified else None, now, radius)


def _attempt_args(obj, om: ObjectModel, cand: GraspCandidate, loop: tuple[int, ...],
                  level: int, variant: dict, options: PlanOptions, radius: float,
                  t_start: float):
    """The arguments of one attempt with its share of the time left (None: no time left)."""
    remaining = options.time_limit - (time.perf_counter() - t_start)
    if remaining <= 0.5:
        return None
    settings, _, share = LEVELS[level]
    floor = (JUNCTION_ATTEMPT_TIME if settings.get("junctions")
             else MIN_ATTEMPT_TIME * max(1.0, options.fingers / 4))
    return (obj, om, cand, loop, level, variant, options, radius,
            min(remaining, max(share * remaining, floor)))


def _run_attempt(obj, om: ObjectModel, cand: GraspCandidate, loop: tuple[int, ...], level: int,
                 variant: dict, options: PlanOptions, radius: float, time_limit: float):
    """One (final grasp, loop order, level, variant) attempt: MILP, QP polish, verifier."""
    settings, schedule_settings, _ = LEVELS[level]
    schedule = make_schedule(options.theta, options.steps, **schedule_settings)
    box_cm = None if options.q0_box is None else tuple(
        v * CM for v in options.q0_box[:4]) + tuple(math.radians(t) for t in options.q0_box[4:])
    model_options = ModelOptions(fingers=options.fingers, q0_box=box_cm, **settings, **variant)
    attempt, result = _try_candidate(obj, om, schedule, cand, loop, options, time_limit,
                                     radius, model_options)
    if result is not None:
        result[2].update(variant, level=level + 1)
    return attempt, result, schedule.limit_orientations(), level


def _completed_attempts(jobs, workers: int, deadline: float | None = None,
                        run=_run_attempt):
    """Run attempts, up to `workers` at a time; yields (ticket, outcome, tickets of the
    attempts still running) as they finish. Past `deadline` (perf_counter) the workers'
    attempts still running are stopped and yielded with outcome None: an attempt keeps to
    its share of the time limit in the MILP, but the QP polish's ProxQP fallback has no
    time limit of its own (56 s once on the T's 9.6 k-row QP) and must not hold the call.

    Each attempt is one single-threaded HiGHS solve, so two cores run two attempts in the
    time of one. The first attempt runs in this process while one spawned worker starts
    (~1 s of imports) and takes the second, so an object certified by its first attempt
    pays nothing and no core is oversubscribed; the next worker starts once this process is
    free. Workers are killed when the caller stops (certified, or out of time). A daemonic
    process may not have children: there, attempts run one after another (the planner
    node's worker is not daemonic for this reason).
    """
    if workers <= 1 or multiprocessing.current_process().daemon:
        while (job := jobs.take(0)) is not None:
            yield job[0], run(*job[1]), []
        return
    first = jobs.take(0)
    if first is None:
        return
    ctx = multiprocessing.get_context("spawn")
    # [pool, (ticket, async result) or None, lane]: worker k takes from lane k first (the
    # first attempt's core: lane 0)
    slots: list[list] = [[ctx.Pool(1), None, (k + 1) % jobs.count] for k in range(workers - 1)]

    def running() -> list[tuple[int, int]]:
        return [slot[1][0] for slot in slots if slot[1] is not None]

    try:
        def fill() -> None:
            for slot in slots:
                if slot[1] is None and not jobs.done:
                    job = jobs.take(slot[2])
                    if job is not None:
                        slot[1] = (job[0], slot[0].apply_async(run, job[1]))

        fill()
        outcome = run(*first[1])
        yield first[0], outcome, running()
        slots.append([ctx.Pool(1), None, 0])  # the core this process ran the first attempt on
        while True:
            fill()
            busy = [slot for slot in slots if slot[1] is not None]
            if not busy:
                return
            done = [slot for slot in busy if slot[1][1].ready()]
            if not done and deadline is not None and time.perf_counter() > deadline:
                jobs.done = True
                for slot in busy:
                    (ticket, _), slot[1] = slot[1], None
                    yield ticket, None, running()
                return
            if not done:
                time.sleep(0.01)
                continue
            for slot in done:
                (ticket, pending), slot[1] = slot[1], None
                outcome = pending.get()
                yield ticket, outcome, running()
    finally:
        for pool, _, _ in slots:
            pool.terminate()
            pool.join()


class _Lanes:
    """Attempts in lanes (lists of (grasp, loop, level, variant)); `take(k)` gives the next
    attempt from lane k, else from the next non-empty lane, else None. While
    lane 0 is at a level below SHARED_LEVELS every worker takes from it. A None from
    `make_args` (no time left) ends every lane."""

    def __init__(self, lanes: list[list], make_args) -> None:
        self._lanes = [list(lane) for lane in lanes] or [[]]
        self._make_args = make_args
        self._taken = [0] * len(self._lanes)
        self._given: dict[tuple[int, int], tuple] = {}
        self.done = False

    @property
    def count(self) -> int:
        return len(self._lanes)

    def escalate(self, attempt: Attempt, level: int) -> None:
        """A pair whose cheap-level MILP ran out of time gets its flexible level (3) next:
        when an object's restricted models are slow rather than infeasible, working through
        every pair at every cheap level first can use up the whole time limit (rpg03)."""
        if level >= ESCALATE_TO or not attempt.status.lower().startswith("time limit"):
            return
        lane = self._lanes[0]
        for k, (cand, loop, lv, _) in enumerate(lane):
            if lv == ESCALATE_TO and cand.facets == attempt.candidate and loop == attempt.loop:
                lane.insert(0, lane.pop(k))
                return

    def describe(self, ticket: tuple[int, int]) -> tuple[tuple[int, ...], tuple[int, ...]]:
        """(final facets, loop) of the attempt a ticket was given for."""
        cand, loop = self._given[ticket][:2]
        return tuple(cand.facets), tuple(loop)

    def take(self, lane: int):
        """(ticket, arguments) of the next attempt, or None; ticket = (lane, number in it)."""
        first = self._lanes[0][0] if self._lanes[0] else None
        if first is not None and first[2] < SHARED_LEVELS:
            lane = 0  # every worker helps with the cheap levels first
        for k in range(self.count):
            index = (lane + k) % self.count
            queue = self._lanes[index]
            if queue and not self.done:
                job = queue.pop(0)
                args = self._make_args(*job)
                if args is None:
                    self.done = True
                    return None
                self._taken[index] += 1
                ticket = (index, self._taken[index])
                self._given[ticket] = job
                return ticket, args
        self.done = True
        return None


def _attempt_lanes(om: ObjectModel, candidates: list[GraspCandidate], options: PlanOptions,
                   t_start: float) -> list[list[tuple]]:
    """The attempts, (final grasp, loop order, level, model-option variant), in two lanes.

    The (grasp, loop) pairs best first; a grasp whose C-obstacles form no enclosing loop
    near its LP contacts is skipped, unless no grasp has one (then each gets the finger
    order as its loop). Lane 0: the cheap levels 1-2 pair by pair (two workers take both of
    the best pair at once: rpg04, certified by its best pair's level 2 after four
    infeasible level-1 MIPs, 2.6 s instead of 3.5 s), then level 3. Lane 1 (multi-piece
    objects): the junction levels, each pair once per finger at the one-junction level,
    then with every finger. With two workers each takes its own lane first, so an object
    that needs junctions (the T) does not wait for every level-3 proof of infeasibility,
    and one that level 3 certifies keeps a core; one worker runs lane 0, then lane 1.
    """
    pairs = []
    for cand in candidates:
        if len(pairs) >= options.max_candidates:
            break
        if time.perf_counter() - t_start > options.time_limit:
            return []
        contacts = final_contacts_guess(om, cand)
        normals = np.array([om.facets[j].normal for j in cand.facets])
        orders = loop_orders(om, contacts, normals, with_depth=True)[:MAX_LOOPS_PER_GRASP]
        pairs += [(depth, -cand.margin, k, cand, loop) for k, (loop, depth) in enumerate(orders)]
    if not pairs:
        # The loop test looks at the candidate LP's contacts only (often at the facets'
        # ends), and the MIP may move them: with no passing order for any grasp, the finger
        # order is still tried (the thin bar with 2 mm fingers got no MIP at all before, and
        # the reason said "time limit reached before any MIP was solved", after 0.6 s).
        pairs = [(-math.inf, -cand.margin, 0, cand, tuple(range(options.fingers)))
                 for cand in candidates[: options.max_candidates]]
    # deepest loop near the final grasp first: the cage there has the most room to open up
    pairs = [(c, lp) for _, _, _, c, lp in sorted(pairs, key=lambda q: (-q[0], q[1], q[2]))]
    pairs = pairs[: options.max_candidates]
    multi = len(om.obstacle_pieces) > 1  # junction loops need two pieces to join
    # the cheap levels pair by pair (both levels of the best pair first), then the others
    # level by level
    lanes: list[list[tuple]] = [
        [(cand, loop, level, {}) for cand, loop in pairs for level in range(SHARED_LEVELS)], []]
    for level, (settings, _, _) in enumerate(LEVELS):
        if level < SHARED_LEVELS or (settings.get("junctions") and not multi):
            continue
        variants = ([{"junction_fingers": (f,)} for f in range(options.fingers)]
                    if level == ONE_JUNCTION_LEVEL else [{}])
        lanes[1 if settings.get("junctions") else 0] += [
            (cand, loop, level, variant) for cand, loop in pairs for variant in variants]
    return [lane for lane in lanes if lane]


def _try_candidate(obj, om: ObjectModel, schedule: Schedule, cand: GraspCandidate,
                   loop: tuple[int, ...], options: PlanOptions, time_limit: float,
                   radius: float, model_options: ModelOptions):
    t0 = time.perf_counter()
    model = build_miqp1(om, schedule, cand, model_options, loop)
    if options.gripper_constraints is not None:
        from certgrasp_ros.planner.gripper_constraints import add_gripper_constraints, near_sectors

        gc = options.gripper_constraints
        sectors = getattr(cand, "yaw_indices", ())  # the final grasp's, from the filter
        add_gripper_constraints(model, near_sectors(gc, sectors) if sectors else gc)
    prog = model.program
    milp = solve(prog, solver=options.solver, time_limit=max(time_limit - 0.3, 0.5))
    if not milp.success:
        return Attempt(cand.facets, milp.status, f"MILP {milp.status}",
                       time.perf_counter() - t0, False, loop), None
    fixed = {int(i): float(milp.x[i]) for b in prog.blocks.values() if b.binary
             for i in b.indices}
    qp_solver = "highs" if options.solver == "bonmin" else options.solver
    qp = solve(prog, solver=qp_solver, time_limit=max(time_limit - milp.solve_time_s, 1.0),
               fixed=fixed, quadratic=True)
    waypoints = model.waypoints_cm(qp.x if qp.success else milp.x) / CM
    stats = {
        "solver": options.solver, "status": milp.status,
        "qp_solver": qp.stats.get("polish_solver", qp_solver), "qp_status": qp.status,
        "solve_time_s": round(milp.solve_time_s + qp.solve_time_s, 4),
        "milp_time_s": round(milp.solve_time_s, 4), "qp_time_s": round(qp.solve_time_s, 4),
        "binaries": prog.num_binaries, "constraints": prog.num_constraints,
        "variables": prog.num_variables, "cost": trajectory_cost(waypoints),
        "trajectory": "qp" if qp.success else "milp",
        "final_facets": list(cand.facets), "loop_order": list(loop),
        "form_closure_lp_margin_cm": cand.margin,
    }
    certificate = None
    certified = False
    reason = ""
    if options.verify:
        certificate = _verify(obj, radius, waypoints, options)
        certified = bool(certificate.get("certified"))
        if not certified and qp.success:
            # The polish moves the trajectory inside the MIP's polytope for these binaries;
            # the verifier also looks between the slices, where the MIP does not, so the
            # MILP's own answer may pass where the polished one fails (rpg05 at +-15 deg: 1
            # of 4 rejected polished answers, 2026-12-17). A verifier call is ~0.6 s.
            raw = model.waypoints_cm(milp.x) / CM
            raw_certificate = _verify(obj, radius, raw, options)
            if raw_certificate.get("certified"):
                waypoints, certificate, certified = raw, raw_certificate, True
                stats.update(cost=trajectory_cost(raw), trajectory="milp")
        if not certified:
            reason = "verifier rejected the plan: " + "; ".join(
                certificate.get("reasons") or ["no reason given"])
    elapsed = time.perf_counter() - t0
    return (Attempt(cand.facets, milp.status, reason, elapsed, certified, loop),
            (waypoints, certificate, stats))


def trajectory_cost(waypoints: np.ndarray) -> float:
    """The paper's cost: sum over fingers and inner steps of ||p(t+1) - 2p(t) + p(t-1)||^2 (m^2)."""
    w = np.asarray(waypoints, dtype=float)
    acc = w[2:] - 2.0 * w[1:-1] + w[:-2]
    return float(np.sum(acc**2))


def _verify(obj, radius, waypoints, options) -> dict:
    from certgrasp_ros.verifier import verify_plan

    cert = verify_plan([np.asarray(p) for p in obj.pieces], radius, waypoints.tolist(),
                       q0_box=options.q0_box, **options.verify_options)
    return cert.to_dict()


def _summary(attempts: list[Attempt], options: PlanOptions, elapsed: float) -> str:
    if not attempts:
        return f"time limit of {options.time_limit:g} s reached before any MIP was solved"
    rejected = [a for a in attempts if a.reason.startswith("verifier")]
    infeasible = [a for a in attempts if a.status.lower().startswith("infeasible")]
    grasps = len({a.candidate for a in attempts})
    parts = [f"{len(attempts)} MIPs over {grasps} final grasp{'s' if grasps > 1 else ''} "
             f"tried in {elapsed:.1f} s"]
    if len(infeasible) == len(attempts):
        # Every model level is a sound MIQP1: a smaller range or a box is a smaller demand.
        what = "Q0 box or " if options.q0_box is not None else ""
        parts.append(f"all infeasible: a smaller {what}rotation range than "
                     f"±{math.degrees(options.theta):g}° may be feasible")
    elif infeasible:
        parts.append(f"{len(infeasible)} MIPs infeasible")
    if rejected:
        parts.append(f"{len(rejected)} rejected by the verifier (last: {rejected[-1].reason})")
    others = [a for a in attempts if a not in rejected and a not in infeasible]
    if others:
        parts.append(f"{len(others)} without a solution ({others[-1].status})")
    return "; ".join(parts)


def _failed(reason, attempts, t_start, options, radius) -> PlanResult:
    return PlanResult(False, None, [], None, {}, attempts, reason, None,
                      time.perf_counter() - t_start, radius if radius is not None else 0.0)
