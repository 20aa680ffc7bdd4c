"""Speed and accuracy of the quasi-static simulator on hand-made plans (no planner needed).

Run: .venv/bin/python bench/bench_simulation.py [--runs N] [--plan PLAN.json]
Prints sub-steps per second and, per plan, the certified-vs-baseline comparison summary.
Hand-made plans here are straight perpendicular squeezes into a form-closure grasp, so the
"plan" and the "baseline" coincide up to start separation; a planner plan is the real test.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from certgrasp_ros.simulation import compare_strategies, plan_from_dict, simulate_plan

R = 0.004  # m, finger radius


def square_plan() -> dict:
    a = 0.02
    grasp = np.array([[a + R, 0.01], [0.01, a + R], [-(a + R), -0.01], [-0.01, -(a + R)]])
    normals = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    wp = [grasp + f * 0.03 * normals for f in (1.0, 0.6, 0.3, 0.1, 0.0)]
    return _plan("square", [[[-a, -a], [a, -a], [a, a], [-a, a]]], wp)


def t_plan() -> dict:
    from certgrasp_ros.geometry.objects import load_object

    obj = load_object("T")
    pieces = [p.tolist() for p in obj.pieces]
    xs = np.concatenate([p[:, 0] for p in obj.pieces])
    ys = np.concatenate([p[:, 1] for p in obj.pieces])
    bar = next(p for p in obj.pieces if np.ptp(p[:, 0]) > 0.5 * np.ptp(xs))
    stem = next(p for p in obj.pieces if p is not bar)
    y_top, y_under = ys.max(), bar[:, 1].min()
    x_l, x_r = stem[:, 0].min(), stem[:, 0].max()
    # form closure: top of bar (+x side), under the bar (-x side), both faces of the stem
    grasp = np.array([[0.03, y_top + R], [-0.035, y_under - R], [x_l - R, -0.05],
                      [x_r + R, -0.02]])
    normals = np.array([[0.0, 1.0], [0.0, -1.0], [-1.0, 0.0], [1.0, 0.0]])
    wp = [grasp + f * 0.03 * normals for f in (1.0, 0.6, 0.3, 0.1, 0.0)]
    return _plan("T (hand-made squeeze)", pieces, wp)


def _plan(name, pieces, wp) -> dict:
    box = {"x": [-0.003, 0.003], "y": [-0.003, 0.003], "theta_deg": [-15.0, 15.0]}
    return {"object": {"name": name, "pieces": pieces}, "finger_radius": R,
            "waypoints": np.asarray(wp).tolist(),
            "certificate": {"certified": False, "q0": {"inner_box": box}}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--plan", default=None, help="also run this plan file")
    args = parser.parse_args()
    plans = [plan_from_dict(square_plan()), plan_from_dict(t_plan())]
    if args.plan:
        from certgrasp_ros.simulation import load_plan

        plans.append(load_plan(args.plan))
    for plan in plans:
        t0 = time.perf_counter()
        res = simulate_plan(plan.pieces, plan.finger_radius, plan.waypoints, [0.001, 0, 0.1])
        dt = time.perf_counter() - t0
        print(f"{plan.name}: one run {dt * 1e3:.1f} ms, {res.n_substeps} sub-steps "
              f"({res.n_substeps / dt:.0f} sub-steps/s)")
        t0 = time.perf_counter()
        _, outcomes = compare_strategies(plan, args.runs, seed=0)
        dt = time.perf_counter() - t0
        print(f"  {args.runs} initial poses x {len(outcomes)} strategies in {dt:.1f} s")
        for o in outcomes:
            s = o.summary()
            print(f"  {s['strategy']}: success {s['success_rate'] * 100:.0f}%, L1 median "
                  f"{s['l1_error_m']['median'] * 1e3:.3g} mm, "
                  f"max {s['l1_error_m']['max'] * 1e3:.3g}"
                  f" mm, jammed {s['jammed_runs']}, in collision at start "
                  f"{s['started_in_collision']}")


if __name__ == "__main__":
    main()
