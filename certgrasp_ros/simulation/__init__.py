"""Simulated validation of finger plans in MuJoCo, and the paper's force-closure baseline.

Public API:
- ``simulate_plan(plan, trials, seed, friction=...)`` -> (initial poses, StrategyOutcome):
  the plan run from poses sampled in the verifier's certified Q0.
- ``compare_strategies(plan, trials, seed, ...)`` -> (initial poses, [certified, baseline]).
- ``force_closure_baseline(pieces, finger_radius, waypoints)`` -> naive waypoints.
- ``build_scene`` / ``run_trial``: one MuJoCo scene and one execution in it.
"""

from certgrasp_ros.simulation.experiment import (
    PlanForSimulation,
    StrategyOutcome,
    compare_strategies,
    load_plan,
    plan_from_dict,
    pose_errors,
    run_strategy,
    sample_initial_poses,
    simulate_plan,
)
from certgrasp_ros.simulation.force_closure_baseline import force_closure_baseline
from certgrasp_ros.simulation.mass_properties import mass_properties
from certgrasp_ros.simulation.mujoco_scene import SceneOptions, build_scene
from certgrasp_ros.simulation.trial import TrialOptions, TrialResult, run_trial

__all__ = [
    "PlanForSimulation",
    "SceneOptions",
    "StrategyOutcome",
    "TrialOptions",
    "TrialResult",
    "build_scene",
    "compare_strategies",
    "force_closure_baseline",
    "load_plan",
    "mass_properties",
    "plan_from_dict",
    "pose_errors",
    "run_strategy",
    "run_trial",
    "sample_initial_poses",
    "simulate_plan",
]
