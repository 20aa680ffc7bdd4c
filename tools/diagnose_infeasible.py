"""Which constraint families of MIQP1 conflict for an object? (planner development tool)

For the first (final grasp, loop order) pairs the planner would try at one level, solve the
MILP with every family alone and every pair of families, and, when the whole model is
infeasible, with each family left out: the smallest infeasible combinations and the
families whose removal restores feasibility name what to relax or reformulate. Dropping a
family only ever removes constraints, so "Optimal" for a pair means those two families
alone are consistent.

    python tools/diagnose_infeasible.py OBJECT THETA_DEG [--level 1..4] [--pairs N]
                                        [--robot NAME] [--fingers N]

With --robot the final grasps are the ones the robot's grippers can hold and the gripper
groups (closing axis, opening, reach, hand distance) are diagnosed one by one.
"""

from __future__ import annotations

import argparse
import itertools
import math
import time

from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.planner import PlanOptions
from certgrasp_ros.planner.candidates import grasp_candidates
from certgrasp_ros.planner.gripper_candidates import gripper_grasp_candidates
from certgrasp_ros.planner.gripper_constraints import add_gripper_constraints
from certgrasp_ros.planner.levels import LEVELS, attempt_lanes
from certgrasp_ros.planner.model import ModelOptions, build_miqp1
from certgrasp_ros.planner.object_model import CM, build_object_model
from certgrasp_ros.planner.program import solve
from certgrasp_ros.planner.schedule import make_schedule
from certgrasp_ros.planner.solve import check_request
from certgrasp_ros.robot.planning_constraints import gripper_constraints


def _family(group: str) -> str:
    """Constraint family of a group name: its prefix; the robot's groups one by one."""
    return group if group.startswith("robot.") else group.split(".")[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("object")
    ap.add_argument("theta", type=float, help="rotation range +-DEG")
    ap.add_argument("--level", type=int, default=1, choices=range(1, len(LEVELS) + 1))
    ap.add_argument("--pairs", type=int, default=2, help="(grasp, loop) pairs to diagnose")
    ap.add_argument("--time-limit", type=float, default=10.0, help="per MILP (s)")
    ap.add_argument("--robot", default=None, help="config/NAME.yaml or a robot YAML path")
    ap.add_argument("--fingers", type=int, default=4)
    args = ap.parse_args()
    obj = load_object(args.object)
    opts = PlanOptions(theta=math.radians(args.theta), fingers=args.fingers)
    radius = check_request(obj, opts)
    om = build_object_model(obj, radius)
    gap = 2.0 * radius * CM + 0.2
    cands = grasp_candidates(om.facets, opts.fingers, gap)
    gc = None
    if args.robot:
        gc = gripper_constraints(args.robot)
        cands = gripper_grasp_candidates(om, cands, gc, gap)
    level = args.level - 1
    lanes = attempt_lanes(om, cands, opts, time.perf_counter())
    pairs = [(c, lp, var) for lane in lanes for c, lp, lv, var in lane if lv == level][: args.pairs]
    settings, schedule_settings, _ = LEVELS[level]
    schedule = make_schedule(opts.theta, opts.steps, **schedule_settings)
    for cand, loop, variant in pairs:
        model = build_miqp1(
            om, schedule, cand, ModelOptions(fingers=opts.fingers, **settings, **variant), loop
        )
        if gc is not None:
            add_gripper_constraints(model, gc)
        prog = model.program
        groups = list(prog.groups)
        full = solve(prog, time_limit=args.time_limit).status
        print(f"final facets {cand.facets}, loop {loop} {variant or ''}: {full}", flush=True)
        families = sorted({_family(g.name) for g in groups})
        for size in (1, 2):
            for combo in itertools.combinations(families, size):
                prog.groups = [g for g in groups if _family(g.name) in combo]
                status = solve(prog, time_limit=args.time_limit).status
                if status != "Optimal":
                    print(f"  {' + '.join(combo)}: {status}", flush=True)
        if full != "Optimal":  # which families the conflict needs: drop one at a time
            for fam in families:
                prog.groups = [g for g in groups if _family(g.name) != fam]
                status = solve(prog, time_limit=args.time_limit).status
                print(f"  all but {fam}: {status}", flush=True)
        prog.groups = groups


if __name__ == "__main__":
    main()
