"""Experiment: plan one object with extra HiGHS MILP options (monkeypatched)."""
import json
import math
import sys
import time

import casadi as ca

import certgrasp_ros.planner.program as prog
from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.planner.solve import PlanOptions, plan_grasp

name, variant = sys.argv[1], sys.argv[2]
theta = float(sys.argv[3]) if len(sys.argv) > 3 else 15.0
VARIANTS = {"swap": {}, "swap_nopre": {"presolve": "off"},
    "base": {},
    "nopre": {"presolve": "off"},
    "heur": {"mip_heuristic_effort": 0.3},
    "nopre_heur": {"presolve": "off", "mip_heuristic_effort": 0.3},
}
extra = VARIANTS[variant]
_orig = ca.conic
def conic(name_, solver, spec, opts):
    if solver == "highs" and "discrete" in opts:
        opts = dict(opts)
        opts["highs"] = {**opts["highs"], **extra}
    return _orig(name_, solver, spec, opts)
prog.ca.conic = conic
import certgrasp_ros.planner.solve as ps  # noqa: E402  (after the patch)

if "swap" in variant:  # loose-caps restricted level first
    ps.LEVELS = (ps.LEVELS[1], ps.LEVELS[0], ps.LEVELS[2])
obj = load_object(name)
t = time.perf_counter()
r = plan_grasp(obj, PlanOptions(theta=math.radians(theta), time_limit=60.0))
print(json.dumps({"obj": name, "variant": variant, "theta": theta, "certified": r.certified,
  "ttc": r.time_to_certified_s, "total": round(r.total_time_s, 1), "level": r.solver.get("level"),
  "attempts": [(a.status, round(a.solve_time_s, 1), a.reason[:60]) for a in r.attempts]}))
