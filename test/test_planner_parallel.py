"""Two attempts at a time: the spawned workers run the same attempts as one process does."""

from __future__ import annotations

import math

from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.planner.solve import PlanOptions, plan_grasp


def _attempted(workers: int):
    res = plan_grasp(load_object("thin_bar"),
                     PlanOptions(theta=math.radians(10.0), time_limit=60.0, workers=workers))
    return res, sorted((a.candidate, a.loop, a.status) for a in res.attempts)


def test_parallel_attempts_cover_the_same_search_as_sequential():
    """The thin bar's MIPs are all infeasible (fast), so every attempt runs either way."""
    seq, seq_attempts = _attempted(1)
    par, par_attempts = _attempted(2)
    assert not seq.certified and not par.certified
    assert len(seq_attempts) >= 2 and par_attempts == seq_attempts
    assert "MIPs infeasible" in par.reason


def test_parallel_plan_is_verified():
    res = plan_grasp(load_object("square"),
                     PlanOptions(theta=math.radians(10.0), steps=4, time_limit=60.0, workers=2))
    assert res.certified and res.certificate["certified"]
