"""Certified plan vs. the paper's naive force-closure reach, simulated from the same poses.

OBJECT is planned as `certgrasp plan OBJECT --theta DEG` would (or --plan PLAN.json is
used as is); initial poses are sampled in the verifier's Q0 and run through the certified
plan and through the baseline: the best-quality frictionless form-closure grasp, each
finger approaching perpendicularly to its facet from the same start separation. Exit 1 if
the planner finds no certified plan. -o draws the paper's fig. 13 (initial poses, final
poses per strategy, L1 error distributions).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from certgrasp_ros.cli.simulate import (
    add_simulation_arguments,
    check_simulation_arguments,
    format_summary,
    trial_options,
    write_figure,
)
from certgrasp_ros.errors import InputError, NotCertifiedError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "object",
        metavar="OBJECT",
        nargs="?",
        default=None,
        help="benchmark name (T, rpg01, ...) or object file; optional with --plan",
    )
    parser.add_argument(
        "--plan",
        metavar="PLAN.json",
        default=None,
        help="use this certified plan instead of planning OBJECT",
    )
    parser.add_argument(
        "--theta",
        type=float,
        default=22.5,
        metavar="DEG",
        help="certified rotation range +-DEG when planning (default 22.5, as `certgrasp plan`)",
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=60.0,
        metavar="S",
        help="planning time limit (default 60)",
    )
    parser.add_argument(
        "--baseline-grasp",
        choices=["search", "plan"],
        default="search",
        help="baseline grasp: best form-closure quality found independently "
        "(default, the paper's) or the plan's own final contacts",
    )
    add_simulation_arguments(parser)


def plan_object(name: str, theta_deg: float, time_limit: float):
    """Plan OBJECT like `certgrasp plan`; NotCertifiedError with the planner's reason."""
    from certgrasp_ros.geometry.objects import load_object
    from certgrasp_ros.planner import PlanOptions, plan_grasp
    from certgrasp_ros.simulation import plan_from_dict

    obj = load_object(name)  # the planner rejects a bad --theta / --time-limit itself
    result = plan_grasp(obj, PlanOptions(theta=math.radians(theta_deg), time_limit=time_limit))
    if not result.certified:
        raise NotCertifiedError(
            f"{name} at +-{theta_deg:g} deg: {result.reason} (try a "
            "smaller --theta, or --plan PLAN.json)"
        )
    return plan_from_dict(result.plan_dict(obj), name)


def main(args: argparse.Namespace) -> int:
    from certgrasp_ros.simulation import compare_strategies

    check_simulation_arguments(args)
    plan = _plan_to_compare(args)
    poses, outcomes = compare_strategies(
        plan,
        args.trials,
        args.seed,
        friction=args.friction,
        baseline_grasp=args.baseline_grasp,
        q0=args.q0,
        trial_options=trial_options(args),
    )
    certified, baseline = (o.summary() for o in outcomes)
    # Which naive grasp was reached: a symmetric object has tied best grasps (mirror
    # images) that can fare differently, so the comparison names the one it used.
    contacts = [[round(float(v), 6) for v in p] for p in outcomes[1].waypoints[-1]]
    if args.output:
        from certgrasp_ros.simulation.figure import write_comparison_figure

        write_figure(
            args.output,
            write_comparison_figure,
            plan.pieces,
            plan.finger_radius,
            poses,
            outcomes,
            title=f"{plan.name}: {args.trials} initial poses in Q0",
        )
    if args.json:
        json.dump(
            {
                "certified": certified,
                "baseline": baseline,
                "object": plan.name,
                "plan": args.plan,
                "seed": args.seed,
                "baseline_grasp": args.baseline_grasp,
                "baseline_fingers_m": contacts,
                "q0_sampler": args.q0,
            },
            sys.stdout,
            indent=2,
        )
        print()
    else:
        _print_text(args, plan.name, certified, baseline, contacts)
    return 0


def _plan_to_compare(args: argparse.Namespace):
    """The --plan file (which must be for OBJECT if both are given) or a fresh plan of
    OBJECT; InputError when neither is given."""
    from certgrasp_ros.simulation import load_plan

    if args.plan is None and args.object is None:
        raise InputError("give OBJECT to plan, or --plan PLAN.json")
    if args.plan is None:
        return plan_object(args.object, args.theta, args.time_limit)
    plan = load_plan(args.plan)
    if args.object is not None and args.object != plan.name:
        raise InputError(f"--plan is for object {plan.name!r}, not {args.object!r}")
    return plan


def _print_text(
    args: argparse.Namespace, name: str, certified: dict, baseline: dict, contacts: list
) -> None:
    """The comparison for a reader: where the poses came from, one line per strategy,
    and the naive grasp the baseline reached."""
    where = "the verifier's Q0" if args.q0 == "verifier" else "the certificate's Q0 box"
    print(
        f"{name}: {args.trials} initial poses from {where} "
        f"(seed {args.seed}), fingers at {args.speed:g} mm/s"
    )
    print(format_summary(certified))
    print(format_summary(baseline))
    print(
        "baseline final fingers (mm): "
        + ", ".join(f"({x * 1e3:.1f}, {y * 1e3:.1f})" for x, y in contacts)
    )
    if args.output:
        print(f"figure: {args.output}")
