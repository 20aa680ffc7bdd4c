"""Quasi-static frictionless planar simulation of finger plans, and the paper's baseline.

Public API:
- ``simulate_plan(pieces, finger_radius, waypoints, initial_pose, **options)``
  -> ``SimulationResult`` (final pose, pose trajectory, max penetration, jam flag).
- ``force_closure_baseline(pieces, finger_radius, waypoints)`` -> naive waypoints.
- ``compare_strategies(plan, n_samples, seed)`` -> (initial poses, [StrategyOutcome]).
"""

from certgrasp_ros.simulation.experiment import (
    PlanForSimulation,
    StrategyOutcome,
    compare_strategies,
    load_plan,
    plan_from_dict,
    pose_errors,
    sample_initial_poses,
)
from certgrasp_ros.simulation.force_closure_baseline import force_closure_baseline
from certgrasp_ros.simulation.quasistatic import SimulationResult, mass_properties, simulate_plan

__all__ = [
    "PlanForSimulation",
    "SimulationResult",
    "StrategyOutcome",
    "compare_strategies",
    "force_closure_baseline",
    "load_plan",
    "mass_properties",
    "plan_from_dict",
    "pose_errors",
    "sample_initial_poses",
    "simulate_plan",
]
