"""Benchmark the planner: plan and verify every benchmark object, print times, write a plot.

Per object: certified (by the independent verifier), time to the first certified plan,
total time, cost, the certified Q0 orientation range and inner box, binaries. Then median
and worst times to a certified plan (an uncertified object counts as its total time, and
the worst is reported as such). `--json` prints exactly one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

from certgrasp_ros.cli.plan import add_workers_argument
from certgrasp_ros.errors import InputError

SIM_TRIALS = 100  # initial poses per certified plan with --simulate


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--theta",
        type=float,
        default=22.5,
        metavar="DEG",
        help="rotation range +-DEG (default 22.5)",
    )
    parser.add_argument(
        "--objects",
        default=None,
        metavar="NAME,...",
        help="objects to plan (default: the benchmark set T, rpg01..rpg12)",
    )
    parser.add_argument(
        "--fingers",
        type=int,
        default=4,
        metavar="N",
        help="point fingers, 4 to 8 (default 4; the thin bar needs 6)",
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=60.0,
        metavar="S",
        help="per-object planning limit (default 60)",
    )
    parser.add_argument(
        "--plot",
        default="bench/results/bench.png",
        metavar="FILE",
        help="plot file (default bench/results/bench.png; 'none' to skip)",
    )
    parser.add_argument(
        "--robot",
        default=None,
        metavar="NAME",
        help="plan with the robot's gripper constraints (config/NAME.yaml); an "
        "object counts as certified only with an executable joint "
        "trajectory, as in `certgrasp plan --robot`",
    )
    parser.add_argument(
        "--q0",
        default=None,
        metavar="x1,x2,y1,y2,th1,th2",
        help="plan every object for this box of initial poses (m, deg), as "
        "`certgrasp plan --q0`: certified only if the verifier's Q0 "
        "holds it",
    )
    add_workers_argument(parser)
    parser.add_argument(
        "--simulate",
        action="store_true",
        help=f"also simulate each certified plan from {SIM_TRIALS} initial "
        "poses in its Q0 (MuJoCo, frictionless) and add the success rate",
    )


def machine() -> dict:
    import casadi

    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "casadi": casadi.__version__,
        "platform": platform.platform(),
    }


def simulate_row(plan: dict, name: str) -> dict:
    """Success rate and L1 errors (mm + deg) of the certified plan in MuJoCo."""
    from certgrasp_ros.simulation import plan_from_dict, simulate_plan

    t0 = time.perf_counter()
    _, outcome = simulate_plan(plan_from_dict(plan, name), SIM_TRIALS, seed=0)
    s = outcome.summary()
    keys = ("trials", "success_rate", "median_error_l1", "max_error_l1", "immobilised", "jammed")
    return {**{k: s[k] for k in keys}, "time_s": round(time.perf_counter() - t0, 2)}


def run_object(
    name: str,
    theta_deg: float,
    time_limit: float,
    simulate: bool = False,
    robot: str | None = None,
    q0_box: tuple[float, ...] | None = None,
    fingers: int = 4,
    workers: int | None = None,
) -> dict:
    """One benchmark row. With a robot the trajectory's IK and checks count in the times:
    a certified plan the arms cannot execute is no use on that robot."""
    from certgrasp_ros import api
    from certgrasp_ros.geometry.objects import load_object
    from certgrasp_ros.planner import PlanOptions

    obj = load_object(name)
    gc = api.robot_gripper_constraints(robot) if robot else None
    t0 = time.perf_counter()  # the object and the robot's constraints are not the planner's
    outcome = api.plan(
        obj,
        PlanOptions(
            fingers=fingers,
            time_limit=time_limit,
            q0_box=q0_box,
            gripper_constraints=gc,
            **({} if workers is None else {"workers": workers}),
        ),
        theta_deg=theta_deg,
        robot=robot,
    )
    res, plan = outcome.result, outcome.plan
    certified, reason = outcome.certified, outcome.reason
    total = time.perf_counter() - t0
    extra = total - res.total_time_s  # IK and trajectory checks (0 without a robot)
    q0 = (res.certificate or {}).get("q0") or {}
    inner = q0.get("inner_box") or None
    row = {
        "object": name,
        "certified": certified,
        "time_to_certified_s": round(res.time_to_certified_s + extra, 3) if certified else None,
        "total_time_s": round(total, 3),
        "cost": res.solver.get("cost") if certified else None,
        "theta_range_deg": q0.get("theta_range_deg") if certified else None,
        "goal_theta_range_deg": q0.get("goal_theta_range_deg") if certified else None,
        "inner_box": inner if certified else None,
        "binaries": res.solver.get("binaries"),
        "mip_time_s": res.solver.get("solve_time_s"),
        "candidates_tried": len(res.attempts),
        "reason": "" if certified else reason,
    }
    if robot:
        row["robot"] = robot
    if simulate:
        row["simulation"] = simulate_row(plan, name) if certified else None
    return row


def main(args: argparse.Namespace) -> int:
    plot, q0_box, names = _checked_inputs(args)
    from certgrasp_ros.planner.options import available_cores

    # resolved once: the runs and the report's "workers" are then the same number
    workers = args.workers if args.workers is not None else available_cores()
    results = []
    for name in names:
        row = run_object(
            name,
            args.theta,
            args.time_limit,
            args.simulate,
            args.robot,
            q0_box,
            args.fingers,
            workers,
        )
        results.append(row)
        if not args.json:
            print(_row_text(row), flush=True)
    out = _report(args, results, workers)
    if plot:
        from certgrasp_ros.file_io import write_with

        write_with(plot, lambda path: write_plot(results, path, args.theta), what="--plot")
    if args.json:
        print(json.dumps(out))
    else:
        _print_summary(args, out)
    return 0


def _checked_inputs(args: argparse.Namespace) -> tuple[str | None, tuple | None, list[str]]:
    """(plot file or None, Q0 box or None, object names), every option checked before
    planning: a bad one must not cost the benchmark."""
    from certgrasp_ros.geometry.objects import benchmark_names
    from certgrasp_ros.verifier.certificate import parse_q0_box

    if not (0 < args.theta < 60):
        raise InputError("--theta must be in (0, 60) degrees")
    plot = args.plot if args.plot and args.plot.lower() != "none" else None
    if plot:  # an unwritable plot must not cost the benchmark
        from certgrasp_ros.file_io import check_output_file

        check_output_file(plot, "--plot")
    q0_box = parse_q0_box(args.q0, args.theta)
    names = (
        benchmark_names()
        if not args.objects
        else [n.strip() for n in args.objects.split(",") if n.strip()]
    )
    if not names:
        raise InputError("--objects: no object names given")
    if args.robot:  # a bad robot name fails before any planning
        from certgrasp_ros.api import robot_gripper_constraints

        robot_gripper_constraints(args.robot)
    return plot, q0_box, names


def _report(args: argparse.Namespace, results: list[dict], workers: int) -> dict:
    """The benchmark's one JSON object: settings, machine, rows, and the median and worst
    time to a certified plan (an uncertified object counts as its total time)."""
    times = _times(results)
    return {
        "machine": machine(),
        "theta_deg": args.theta,
        "fingers": args.fingers,
        "workers": workers,
        "robot": args.robot,
        "q0": args.q0,
        "results": results,
        "median_time_to_certified_s": round(statistics.median(times), 3),
        "worst_time_to_certified_s": round(max(times), 3),
        "certified": sum(r["certified"] for r in results),
        "objects": len(results),
    }


def _times(results: list[dict]) -> list[float]:
    """Each row's time to a certified plan, or its total time if it was not certified:
    a failure is no faster than the time it took to fail."""
    return [r["time_to_certified_s"] if r["certified"] else r["total_time_s"] for r in results]


def _print_summary(args: argparse.Namespace, out: dict) -> None:
    """The lines after the rows: how many certified and how fast, the simulation's
    success, and the machine the times were measured on."""
    results = out["results"]
    times = _times(results)
    median, worst = statistics.median(times), max(times)
    n_ok = out["certified"]
    on = f" on {args.robot} (with an executable joint trajectory)" if args.robot else ""
    on += f", Q0 holding the box {args.q0}" if args.q0 else ""
    on += f" with {args.fingers} fingers" if args.fingers != 4 else ""
    print(
        f"certified {n_ok}/{len(results)} at +-{args.theta:g} deg{on}; time to certified: "
        f"median {median:.2f} s, worst {worst:.2f} s"
        + ("" if n_ok == len(results) else " (uncertified objects count their total)")
    )
    sims = [r["simulation"] for r in results if r.get("simulation")]
    if sims:
        ok = sum(round(s_["success_rate"] * s_["trials"]) for s_ in sims)
        print(
            f"simulated (MuJoCo, frictionless): {ok}/{sum(s_['trials'] for s_ in sims)} "
            f"trials of {len(sims)} certified plans within 2 mm / 1 deg"
        )
    m = out["machine"]
    print(
        f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, CasADi {m['casadi']}",
        file=sys.stdout,
    )


def _row_text(r: dict) -> str:
    if not r["certified"]:
        return (
            f"{r['object']:>10}  NOT certified  total {r['total_time_s']:6.2f} s  ({r['reason']})"
        )
    lo, hi = r["theta_range_deg"]
    g_lo, g_hi = r.get("goal_theta_range_deg") or (lo, hi)
    at_goal = f" (goal [{g_lo:.1f}, {g_hi:.1f}])" if (g_lo, g_hi) != (lo, hi) else ""
    box = r["inner_box"]
    size = (
        f"{1e3 * (box['x'][1] - box['x'][0]):.1f} x {1e3 * (box['y'][1] - box['y'][0]):.1f}"
        f" mm x {box['theta_deg'][1] - box['theta_deg'][0]:.0f} deg"
        if box
        else "-"
    )
    sim = r.get("simulation")
    sim_text = f"  simulated {sim['success_rate'] * 100:.0f}% of {sim['trials']}" if sim else ""
    return (
        f"{r['object']:>10}  certified  {r['time_to_certified_s']:6.2f} s  total "
        f"{r['total_time_s']:6.2f} s  cost {r['cost']:.2e}  Q0 theta [{lo:.1f}, {hi:.1f}]"
        f"{at_goal}  box {size}  binaries {r['binaries']}{sim_text}"
    )


def write_plot(results: list[dict], path: str, theta: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [r["object"] for r in results]
    vals = _times(results)
    colors = ["tab:green" if r["certified"] else "tab:red" for r in results]
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.bar(names, vals, color=colors)
    ax.set_ylabel("time to certified plan [s]")
    ax.set_title(f"certgrasp bench, +-{theta:g} deg (green: certified by the verifier)")
    ax.tick_params(axis="x", rotation=45)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
