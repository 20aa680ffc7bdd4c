"""Two attempts at a time: the spawned workers run the same attempts as one process does."""

from __future__ import annotations

import math
import time

import pytest

from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.planner import PlanOptions, plan_grasp
from certgrasp_ros.planner.candidates import grasp_candidates
from certgrasp_ros.planner.levels import (
    LEVELS,
    ONE_JUNCTION_LEVEL,
    SHARED_LEVELS,
    Lanes,
    attempt_lanes,
)
from certgrasp_ros.planner.object_model import build_object_model


def _attempted(workers: int):
    res = plan_grasp(
        load_object("thin_bar"),
        PlanOptions(theta=math.radians(10.0), time_limit=60.0, workers=workers),
    )
    return res, sorted((a.candidate, a.loop, a.status) for a in res.attempts)


@pytest.mark.slow
def test_parallel_attempts_cover_the_same_search_as_sequential():
    """The thin bar's MIPs are all infeasible (fast), so every attempt runs either way."""
    seq, seq_attempts = _attempted(1)
    par, par_attempts = _attempted(2)
    assert not seq.certified and not par.certified
    assert len(seq_attempts) >= 2 and par_attempts == seq_attempts
    assert "all infeasible: a smaller rotation range than ±10° may be feasible" in par.reason


@pytest.mark.slow  # plans with two spawned workers; the quick plan is test_planner_cli's
def test_parallel_plan_is_verified():
    res = plan_grasp(
        load_object("square"),
        PlanOptions(theta=math.radians(10.0), steps=4, time_limit=60.0, workers=2),
    )
    assert res.certified and res.certificate["certified"]


def _lanes(name: str):
    om = build_object_model(load_object(name), 0.004)
    opts = PlanOptions(theta=math.radians(15.0))
    return attempt_lanes(om, grasp_candidates(om.facets, 4, 1.0), opts, time.perf_counter())


def test_the_cheap_levels_come_pair_by_pair_then_the_rest_level_by_level():
    """Levels 1 and 2 of the best pair first (both cores take them at once: rpg04 is
    certified by its first pair's level 2), then the next pair's, then level 3 for all."""
    (lane,) = _lanes("rpg04")
    cheap = [job for job in lane if job[2] < SHARED_LEVELS]
    assert len(cheap) >= 4 and lane[: len(cheap)] == cheap
    for first, second in zip(cheap[::2], cheap[1::2], strict=True):
        assert (first[0].facets, first[1]) == (second[0].facets, second[1])
        assert (first[2], second[2]) == (0, 1)
    rest = [lv for _, _, lv, _ in lane[len(cheap) :]]
    assert rest and rest == sorted(rest)


def test_junction_attempts_get_a_lane_of_their_own_for_multi_piece_objects():
    (single,) = _lanes("square")  # one piece: no junction levels, one lane
    assert {lv for _, _, lv, _ in single} == set(range(len(LEVELS) - 2))
    main, junction = _lanes("T")
    assert {lv for _, _, lv, _ in main} == {0, 1, 2}
    assert [lv for _, _, lv, _ in junction] == sorted(lv for _, _, lv, _ in junction)
    one = [
        (c.facets, lp, v["junction_fingers"])
        for c, lp, lv, v in junction
        if lv == ONE_JUNCTION_LEVEL
    ]
    pairs = {(f, lp) for f, lp, _ in one}
    assert len(one) == 4 * len(pairs) and {j for *_, j in one} == {(0,), (1,), (2,), (3,)}


def test_lanes_share_the_cheap_levels_then_each_worker_takes_its_own():
    lanes = [
        [("a", None, 0, {}), ("b", None, 2, {}), ("c", None, 2, {})],
        [("j1", None, 3, {}), ("j2", None, 4, {})],
    ]
    q = Lanes(lanes, lambda name, loop, level, variant: name)
    assert SHARED_LEVELS == 2
    assert q.take(1) == ((0, 1), "a")  # lane 0 still at level 1: the junction worker helps
    assert q.take(1) == ((1, 1), "j1") and q.take(0) == ((0, 2), "b")
    assert q.take(0) == ((0, 3), "c")
    assert q.take(0) == ((1, 2), "j2")  # lane 0 empty: the other lane's next
    assert q.take(1) is None and q.done


def test_no_time_left_ends_every_lane():
    q = Lanes([[("a", None, 2, {})], [("j", None, 3, {})]], lambda *job: None)
    assert q.take(1) is None and q.done and q.take(0) is None


@pytest.mark.slow
def test_two_workers_return_the_plan_one_worker_returns():
    """The demo's request (square, YuMi, 4 steps, +-10 deg): two level-3 attempts certify,
    and the second one often finishes first; the answer is still the first in order."""
    from certgrasp_ros.robot.planning_constraints import gripper_constraints

    def plan(workers: int):
        res = plan_grasp(
            load_object("square"),
            PlanOptions(
                theta=math.radians(10.0),
                steps=4,
                time_limit=60.0,
                workers=workers,
                gripper_constraints=gripper_constraints("yumi"),
            ),
        )
        assert res.certified
        return res.solver["final_facets"], res.waypoints

    facets, waypoints = plan(1)
    for _ in range(3):
        par_facets, par_waypoints = plan(2)
        assert par_facets == facets
        assert abs(par_waypoints - waypoints).max() < 1e-9


def test_a_pair_whose_cheap_level_runs_out_of_time_gets_level_3_next():
    from types import SimpleNamespace

    from certgrasp_ros.planner.attempt import Attempt
    from certgrasp_ros.planner.levels import ESCALATE_TO

    a, b = SimpleNamespace(facets=(0, 1, 2, 3)), SimpleNamespace(facets=(1, 2, 3, 4))
    lane = [(b, (0, 1, 2, 3), 0, {}), (a, (0, 1, 2, 3), 2, {}), (b, (0, 1, 2, 3), 2, {})]
    q = Lanes([lane], lambda cand, loop, level, variant: (cand.facets, level))
    q.escalate(Attempt((1, 2, 3, 4), "Infeasible", "", 1.0, loop=(0, 1, 2, 3)), 0)
    assert q.take(0)[1] == ((1, 2, 3, 4), 0)  # infeasible: the order stays
    q.escalate(Attempt((1, 2, 3, 4), "Time limit reached", "", 10.0, loop=(0, 1, 2, 3)), 0)
    assert q.take(0)[1] == ((1, 2, 3, 4), ESCALATE_TO)  # out of time: its level 3 next
    assert q.take(0)[1] == ((0, 1, 2, 3), ESCALATE_TO)


def _sleep_then_echo(seconds: float):
    time.sleep(seconds)
    return seconds


@pytest.mark.slow
def test_attempts_still_running_past_the_deadline_are_stopped():
    """An attempt can outlive its share (the polish's ProxQP has no time limit): past the
    deadline the call stops waiting, reports it as stopped and ends its worker."""
    from certgrasp_ros.planner.scheduler import completed_attempts

    q = Lanes(
        [[(0.0, None, 2, {}), (30.0, None, 2, {})]],
        lambda seconds, loop, level, variant: (seconds,),
    )
    t0 = time.perf_counter()
    got = list(completed_attempts(q, 2, run=_sleep_then_echo, deadline=t0 + 3.0))
    assert [outcome for _, outcome, _ in got] == [0.0, None]
    assert time.perf_counter() - t0 < 15.0  # not the 30 s the second attempt wanted
    assert q.done


def test_a_grasp_without_a_loop_at_its_lp_contacts_still_gets_its_mips_if_none_has_one():
    """The thin bar with 2 mm fingers: no loop order passes at the candidate LP's contacts,
    so every attempt used to be skipped and the reason said the time limit was reached."""
    om = build_object_model(load_object("thin_bar"), 0.002)
    opts = PlanOptions(theta=math.radians(10.0))
    (lane,) = attempt_lanes(om, grasp_candidates(om.facets, 4, 0.6), opts, time.perf_counter())
    assert {(lv, loop) for _, loop, lv, _ in lane} == {
        (0, (0, 1, 2, 3)),
        (1, (0, 1, 2, 3)),
        (2, (0, 1, 2, 3)),
    }


def test_final_grasp_enumeration_stops_at_the_deadline():
    """The T with 8 fingers has 1547 candidates (106 s): a planning call must not spend
    longer than its time limit before the first MIP."""
    om = build_object_model(load_object("T"), 0.004)
    t0 = time.perf_counter()
    some = grasp_candidates(om.facets, 8, 1.0, deadline=t0 + 1.0)
    assert time.perf_counter() - t0 < 5.0 and len(some) < 1547
