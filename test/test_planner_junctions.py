"""Junction loops: the shipped hand-made certified T plan (Q0 from -24 to +28.5 deg) is a
feasible point of MIQP1's invariance constraints only when a loop may pass through both
convex pieces of one finger's C-obstacle. With one piece per C-obstacle no loop of its
fingers exists beyond ~10 deg of rotation, which is why the planner found no T plan at
+-15 deg before (levels 1-3 infeasible for every final grasp)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.paths import config_path
from certgrasp_ros.plan_file import load_plan, plan_finger_radius, plan_waypoints
from certgrasp_ros.planner.candidates import grasp_candidates
from certgrasp_ros.planner.model import ModelOptions, build_miqp1
from certgrasp_ros.planner.object_model import CM, build_object_model
from certgrasp_ros.planner.program import solve
from certgrasp_ros.planner.schedule import make_schedule


@pytest.fixture(scope="module")
def example():
    plan = load_plan(config_path("example_plan.json"))
    radius = plan_finger_radius(plan)
    om = build_object_model(load_object("T"), radius)
    wp = plan_waypoints(plan) * CM  # (N_T, N, 2) cm
    # which offset facet each final contact lies on (stem right and left, bar top, under
    # the bar's right wing), then the planner's candidate with those facets
    facets = [
        min(range(len(om.facets)), key=lambda j, q=q: _distance(om.facets[j], q)) for q in wp[-1]
    ]
    cands = grasp_candidates(om.facets, 4, 2.0 * radius * CM + 0.2)
    cand = next(c for c in cands if sorted(c.facets) == sorted(facets))
    order = [facets.index(j) for j in cand.facets]
    return om, cand, wp[:, order, :]


def _distance(facet, q) -> float:
    d = facet.end - facet.start
    t = np.clip((q - facet.start) @ d / (d @ d), 0.0, 1.0)
    return float(np.linalg.norm(q - (facet.start + t * d)))


def _invariance_status(
    example, junctions: bool, segment: int, junction_fingers: tuple[int, ...] | None = None
) -> str:
    om, cand, wp = example
    sch = make_schedule(math.radians(15.0), 5, cap_factor=1.25, cap_extra=math.radians(3.0))
    opts = replace(
        ModelOptions(fingers=4, junctions=junctions, junction_fingers=junction_fingers),
        loop_segments=(segment,),
    )
    model = build_miqp1(om, sch, cand, opts, (0, 2, 3, 1))
    prog = model.program
    prog.groups = [g for g in prog.groups if g.name.startswith("invariance.")]
    fixed = {
        pv.index(r, i): float(wp[t, i, r])
        for t, pv in enumerate(model.p)
        for i in range(4)
        for r in range(2)
    }
    return solve(prog, time_limit=60.0, fixed=fixed).status


def test_example_plan_needs_junction_loops(example):
    assert _invariance_status(example, junctions=False, segment=1) == "Infeasible"
    assert _invariance_status(example, junctions=True, segment=1) == "Optimal"


@pytest.mark.slow
def test_example_plan_needs_a_junction_at_one_finger_only(example):
    """The one-junction level's models: the plan's first two segments need a junction at
    finger 3 (in the candidate's finger order) and at no other; the later ones none."""
    for segment in (0, 1):
        status = {f: _invariance_status(example, True, segment, (f,)) for f in range(4)}
        assert status == {0: "Infeasible", 1: "Infeasible", 2: "Infeasible", 3: "Optimal"}
        assert _invariance_status(example, True, segment, ()) == "Infeasible"
    assert _invariance_status(example, True, 2, ()) == "Optimal"
