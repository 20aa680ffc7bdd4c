"""Speed and accuracy of the quasi-static simulator: certified plan vs. force-closure reach.

Run: .venv/bin/python bench/bench_simulation.py [--runs N] [--plan PLAN.json] [--seed S]
Default plan: config/example_plan.json (the verifier engineer's hand-made certified T grasp).
Prints one-run speed (sub-steps per second) and the comparison summary for both baselines.
"""

from __future__ import annotations

import argparse
import time

from certgrasp_ros.paths import config_path
from certgrasp_ros.simulation import compare_strategies, load_plan, simulate_plan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--plan", default=None, help="plan file (default: example T plan)")
    args = parser.parse_args()
    plan = load_plan(args.plan or config_path("example_plan.json"))
    t0 = time.perf_counter()
    res = simulate_plan(plan.pieces, plan.finger_radius, plan.waypoints, [0.002, 0.0, 0.1])
    dt = time.perf_counter() - t0
    print(f"{plan.name}: one run {dt * 1e3:.1f} ms, {res.n_substeps} sub-steps "
          f"({res.n_substeps / dt:.0f} sub-steps/s)")
    t0 = time.perf_counter()
    _, outcomes = compare_strategies(plan, args.runs, seed=args.seed, baseline_grasp="both")
    dt = time.perf_counter() - t0
    print(f"{args.runs} initial poses from the verifier's Q0 x {len(outcomes)} strategies "
          f"in {dt:.1f} s (including re-verification and grasp search)")
    for o in outcomes:
        s = o.summary()
        l1 = s["l1_error_m"]
        print(f"  {s['strategy']}: success {s['success_rate'] * 100:.0f}%, L1 median "
              f"{l1['median'] * 1e3:.3g} mm, p90 {l1['p90'] * 1e3:.3g} mm, "
              f"max {l1['max'] * 1e3:.3g} mm, jammed {s['jammed_runs']}, "
              f"max penetration {s['max_penetration_m'] * 1e3:.3g} mm")


if __name__ == "__main__":
    main()
