"""The level policy: which models are tried for each final grasp, in what order, and with how
much of the time limit.

Per final grasp, a cascade of models from the most restricted (few binaries, solved in a
fraction of a second) to the most flexible; each level is a sound MIQP1 on its own (the
restrictions only remove options), with the share of the remaining time it may use. The
attempts, (final grasp, loop order, level, model-option variant), form lanes (`Lanes`) that
the scheduler's workers take from (scheduler.py).
"""

from __future__ import annotations

import math
import time

import numpy as np

from certgrasp_ros.planner.attempt import Attempt
from certgrasp_ros.planner.candidates import GraspCandidate
from certgrasp_ros.planner.loop_orders import loop_orders
from certgrasp_ros.planner.model import final_contacts_guess
from certgrasp_ros.planner.object_model import ObjectModel
from certgrasp_ros.planner.options import PlanOptions

MAX_LOOPS_PER_GRASP = 2
# Least time one (grasp, loop, level) MILP may use (s). With much less, most level-1 MILPs
# stop at the floor before they finish and objects that only level 1 certifies go
# uncertified; with much more, a slow pair holds back the pairs after it. A level-1/2 time-out
# sends its pair to level 3 (ESCALATE_TO), so the floor only has to fit the MILPs that do
# finish at the cheap levels.
MIN_ATTEMPT_TIME = 7.0
# ...for 4 fingers; the MILP grows with the fingers, and so does the floor (x N/4): a
# 6-finger level-1 MILP takes most of the 4-finger floor alone on a core, and longer while
# the other core is busy.
# Least time for a junction-loop MILP (levels 4-5). These MILPs have twice the witnesses and
# piece binaries and take from half a minute to over a minute on the T; a floor of a share
# of what is left of the time limit, or of 40 s, stops every one of them before it finishes.
JUNCTION_ATTEMPT_TIME = 70.0
# Each level: (model options, schedule options, share of the remaining time); an attempt
# gets at least MIN_ATTEMPT_TIME (junction loops: JUNCTION_ATTEMPT_TIME).
# 1. tight caps (limit orientations hug the schedule: monotone shrinking), restricted;
# 2. loose caps (easier to cover, kinder near the final grasp) with a short final squeeze;
# 3. loose caps, every nearby free region, more sector layouts and cap hubs.
_TIGHT = {"cap_factor": 1.25, "cap_extra": math.radians(3.0)}
_LOOSE = {"cap_factor": 1.0, "cap_extra": math.radians(12.0)}
_JUNCTION_MODEL = {
    "region_radius": 0.0,
    "layout_variants": 1,
    "cap_hubs": 4,
    "final_approach": 1.0,
    "junctions": True,
}
# Levels 1-2 offer the caps every triangulation of the loop as a cover, not only one fan
# (loops of 6+ nodes only; see `cap_covers`): no fan caps the thin bar's 6-finger cage, a
# triangulation across the bar's diagonal does.
LEVELS = (
    (
        {
            "region_radius": 0.0,
            "layout_variants": 1,
            "cap_hubs": 1,
            "final_approach": 50.0,
            "last_segment_cage": False,
            "every_cover": True,
        },
        _TIGHT,
        0.1,
    ),
    (
        {
            "region_radius": 0.0,
            "layout_variants": 1,
            "cap_hubs": 1,
            "final_approach": 1.0,
            "every_cover": True,
        },
        _LOOSE,
        0.1,
    ),
    (
        {"region_radius": 2.5, "layout_variants": 3, "cap_hubs": 2, "final_approach": 1.0},
        _LOOSE,
        0.4,
    ),
    # 4-5. multi-piece objects only: junction loops (a loop may pass through two convex
    # pieces of one C-obstacle). The T at +-15 deg has no single-piece loop beyond ~10 deg
    # of rotation, so levels 1-3 are infeasible for every grasp, while the hand-made
    # certified T plan satisfies this model (test_planner_junctions). Twice the witnesses
    # and piece binaries: the slowest MILPs, hence last.
    # 4. one finger at a time may host a junction (one attempt per finger): a smaller MILP
    # than level 5's, and the T's certified plans switch pieces at one finger or two.
    (_JUNCTION_MODEL, _TIGHT, 0.3),
    # 5. every finger may.
    (_JUNCTION_MODEL, _TIGHT, 0.3),
)
ONE_JUNCTION_LEVEL = 3  # index in LEVELS whose attempts give one finger a junction each
# Levels 1-2 (indices below this) take a fraction of a second to a few seconds per attempt:
# all workers run them before the junction lane gets a worker of its own, so an object the
# cheap levels certify gets both cores.
SHARED_LEVELS = 2
ESCALATE_TO = 2  # level index a pair jumps to when a cheaper level runs out of time


def attempt_args(
    obj,
    om: ObjectModel,
    cand: GraspCandidate,
    loop: tuple[int, ...],
    level: int,
    variant: dict,
    options: PlanOptions,
    radius: float,
    t_start: float,
):
    """The arguments of one attempt (attempt.run_attempt) with its level's settings and its
    share of the time left (None: no time left)."""
    remaining = options.time_limit - (time.perf_counter() - t_start)
    if remaining <= 0.5:
        return None
    settings, schedule_settings, share = LEVELS[level]
    floor = (
        JUNCTION_ATTEMPT_TIME
        if settings.get("junctions")
        else MIN_ATTEMPT_TIME * max(1.0, options.fingers / 4)
    )
    return (
        obj,
        om,
        cand,
        loop,
        level,
        settings,
        schedule_settings,
        variant,
        options,
        radius,
        min(remaining, max(share * remaining, floor)),
    )


class Lanes:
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
        every pair at every cheap level first can use up the whole time limit."""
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


def attempt_lanes(
    om: ObjectModel, candidates: list[GraspCandidate], options: PlanOptions, t_start: float
) -> list[list[tuple]]:
    """The attempts, (final grasp, loop order, level, model-option variant), in two lanes.

    The (grasp, loop) pairs best first (`_ranked_pairs`). Lane 0: the cheap levels 1-2 pair
    by pair (two workers take both levels of the best pair at once, which pays when the
    best pair's level 2 certifies after its level 1 is infeasible), then level 3. Lane 1
    (multi-piece objects): the junction levels, each pair once per finger at the
    one-junction level, then with every finger. With two workers each takes its own lane
    first, so an object that needs junctions (the T) does not wait for every level-3 proof
    of infeasibility, and one that level 3 certifies keeps a core; one worker runs lane 0,
    then lane 1.
    """
    pairs = _ranked_pairs(om, candidates, options, t_start)
    multi = len(om.obstacle_pieces) > 1  # junction loops need two pieces to join
    # the cheap levels pair by pair (both levels of the best pair first), then the others
    # level by level
    lanes: list[list[tuple]] = [
        [(cand, loop, level, {}) for cand, loop in pairs for level in range(SHARED_LEVELS)],
        [],
    ]
    for level, (settings, _, _) in enumerate(LEVELS):
        if level < SHARED_LEVELS or (settings.get("junctions") and not multi):
            continue
        variants = (
            [{"junction_fingers": (f,)} for f in range(options.fingers)]
            if level == ONE_JUNCTION_LEVEL
            else [{}]
        )
        lanes[1 if settings.get("junctions") else 0] += [
            (cand, loop, level, variant) for cand, loop in pairs for variant in variants
        ]
    return [lane for lane in lanes if lane]


def _ranked_pairs(
    om: ObjectModel, candidates: list[GraspCandidate], options: PlanOptions, t_start: float
) -> list[tuple[GraspCandidate, tuple[int, ...]]]:
    """The (final grasp, loop order) pairs to try, best first, at most max_candidates; none
    when the time limit passes while they are ranked. A grasp whose C-obstacles form no
    enclosing loop near its LP contacts is skipped, unless no grasp has one (then each
    gets the finger order as its loop)."""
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
        # order is still tried, rather than no MIP at all.
        pairs = [
            (-math.inf, -cand.margin, 0, cand, tuple(range(options.fingers)))
            for cand in candidates[: options.max_candidates]
        ]
    # deepest loop near the final grasp first: the cage there has the most room to open up
    pairs = [(c, lp) for _, _, _, c, lp in sorted(pairs, key=lambda q: (-q[0], q[1], q[2]))]
    return pairs[: options.max_candidates]
