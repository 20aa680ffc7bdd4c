"""MIQP1, the certified-grasp planner: model (model.py), final-grasp candidates
(candidates.py), schedule of limit orientations (schedule.py), the program builder and
solver interface (program.py), one attempt: MILP, polish, verifier (attempt.py), the levels
tried and their order (levels.py), the worker processes (scheduler.py), and the plan loop
(solve.py).

    from certgrasp_ros.planner import PlanOptions, plan_grasp
    result = plan_grasp(load_object("T"), PlanOptions(theta=math.radians(22.5)))
    result.certified, result.waypoints, result.plan_dict(obj)
"""

from certgrasp_ros.planner.attempt import trajectory_cost
from certgrasp_ros.planner.options import PlanOptions
from certgrasp_ros.planner.solve import DEFAULT_FINGER_RADIUS, PlanResult, plan_grasp

__all__ = ["DEFAULT_FINGER_RADIUS", "PlanOptions", "PlanResult", "plan_grasp", "trajectory_cost"]
