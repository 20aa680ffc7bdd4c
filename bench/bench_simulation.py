"""Speed and accuracy of the quasi-static simulator: certified plan vs. force-closure reach.

Run: .venv/bin/python bench/bench_simulation.py [--runs N] [--plan PLAN.json] [--seed S]
     .venv/bin/python bench/bench_simulation.py --benchmark [--runs N] [--theta DEG]
Default plan: config/example_plan.json (the verifier engineer's hand-made certified T grasp).
Prints one-run speed (sub-steps per second) and the comparison summary for both baselines.
--benchmark plans every benchmark object with the planner (the paper's fig. 12: T and 12
random polygons, +-15 deg) and simulates each certified plan against the searched baseline.
"""

from __future__ import annotations

import argparse
import time

from certgrasp_ros.paths import config_path
from certgrasp_ros.simulation import compare_strategies, load_plan, simulate_plan


def benchmark(runs: int, seed: int, theta_deg: float, time_limit: float) -> None:
    """Plan each benchmark object, then simulate the certified plans (fig. 12 of the paper)."""
    import math

    from certgrasp_ros.geometry.objects import benchmark_names, load_object
    from certgrasp_ros.planner import PlanOptions, plan_grasp
    from certgrasp_ros.simulation import plan_from_dict

    print("object | plan | certified: success, L1 max | baseline (searched): success, L1 p90")
    for name in benchmark_names():
        obj = load_object(name)
        t0 = time.perf_counter()
        result = plan_grasp(obj, PlanOptions(theta=math.radians(theta_deg),
                                             time_limit=time_limit))
        t_plan = time.perf_counter() - t0
        if not result.certified:
            print(f"{name} | not certified in {t_plan:.0f} s ({result.reason}) | - | -")
            continue
        plan = plan_from_dict(result.plan_dict(obj), name)
        _, outcomes = compare_strategies(plan, runs, seed=seed, baseline_grasp="search")
        cert, base = (o.summary() for o in outcomes)
        print(f"{name} | certified in {t_plan:.1f} s | {cert['success_rate'] * 100:.0f} %, "
              f"{cert['l1_error_m']['max'] * 1e3:.2g} mm | {base['success_rate'] * 100:.0f} %, "
              f"{base['l1_error_m']['p90'] * 1e3:.2g} mm", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--plan", default=None, help="plan file (default: example T plan)")
    parser.add_argument("--benchmark", action="store_true",
                        help="plan and simulate every benchmark object")
    parser.add_argument("--theta", type=float, default=15.0, help="deg, with --benchmark")
    parser.add_argument("--time-limit", type=float, default=60.0, help="s per plan")
    args = parser.parse_args()
    if args.benchmark:
        benchmark(args.runs, args.seed, args.theta, args.time_limit)
        return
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
