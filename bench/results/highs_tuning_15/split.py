"""Experiment: MILP presolve on for a fraction of the budget, then presolve off (monkeypatched)."""
import json
import math
import sys

import casadi as ca

import certgrasp_ros.planner.program as prog
import certgrasp_ros.planner.solve as ps
from certgrasp_ros.geometry.objects import load_object
from certgrasp_ros.planner.solve import PlanOptions, plan_grasp

name, frac = sys.argv[1], float(sys.argv[2])
EXTRA = {}
_orig = ca.conic
def conic(name_, solver, spec, opts):
    if solver == "highs" and "discrete" in opts:
        opts = dict(opts)
        opts["highs"] = {**opts["highs"], **EXTRA}
    return _orig(name_, solver, spec, opts)
prog.ca.conic = conic
_solve = prog.solve
def solve2(program, *, solver="highs", time_limit=60.0, fixed=None, quadratic=False,
           verbose=False):
    if fixed or quadratic:
        return _solve(program, solver=solver, time_limit=time_limit, fixed=fixed,
                      quadratic=quadratic)
    EXTRA.clear()
    r = _solve(program, solver=solver, time_limit=frac * time_limit)
    if r.success or "time limit" not in r.status.lower():
        return r
    EXTRA["presolve"] = "off"
    r2 = _solve(program, solver=solver, time_limit=max(time_limit - r.solve_time_s, 0.5))
    EXTRA.clear()
    r2.solve_time_s += r.solve_time_s
    return r2
ps.solve = solve2
obj = load_object(name)
r = plan_grasp(obj, PlanOptions(theta=math.radians(15), time_limit=60.0))
print(json.dumps({"obj": name, "variant": f"split{frac}", "certified": r.certified,
  "ttc": r.time_to_certified_s, "total": round(r.total_time_s, 1), "level": r.solver.get("level"),
  "attempts": [(a.status[:4], round(a.solve_time_s, 1)) for a in r.attempts]}))
