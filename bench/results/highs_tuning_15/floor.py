"""Experiment: raise the 5 s per-attempt floor to FLOOR s (monkeypatched), default HiGHS."""
import json
import math
import sys

import certgrasp_ros.planner.solve as ps
from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.planner.solve import PlanOptions, plan_grasp

name, floor = sys.argv[1], float(sys.argv[2])
_try = ps._try_candidate


def try_candidate(obj, om, schedule, cand, loop, options, time_limit, radius, model_options):
    if time_limit <= 5.0 + 1e-9:  # the floor applied: give the attempt FLOOR s instead
        time_limit = floor
    return _try(obj, om, schedule, cand, loop, options, time_limit, radius, model_options)


ps._try_candidate = try_candidate
r = plan_grasp(load_object(name), PlanOptions(theta=math.radians(15), time_limit=60.0))
print(json.dumps({"obj": name, "variant": f"floor{floor:g}", "certified": r.certified,
                  "ttc": r.time_to_certified_s, "total": round(r.total_time_s, 1),
                  "level": r.solver.get("level"),
                  "attempts": [(a.status[:4], round(a.solve_time_s, 1)) for a in r.attempts]}))
