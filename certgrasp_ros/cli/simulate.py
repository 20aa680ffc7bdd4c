"""Simulate a plan from initial poses sampled in its certified Q0 (optionally vs. a naive baseline).

Quasi-static frictionless pushing (certgrasp_ros.simulation). Prints the success rate (final
pose within 1 mm and 1 degree of the goal) and the L1 final-pose error distribution; with
--baseline the paper's force-closure reaching plan runs from the same initial poses.
"""

from __future__ import annotations

import argparse
import json
import sys

from certgrasp_ros.errors import InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("plan", metavar="PLAN.json", help="plan file (certgrasp-plan/1)")
    parser.add_argument("--samples", type=int, default=100, help="initial poses (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--baseline", action="store_true",
                        help="also run the naive force-closure baseline from the same poses")
    parser.add_argument("--baseline-grasp", choices=["plan", "search", "both"],
                        default="plan",
                        help="baseline ends at the plan's final contacts (default), at an "
                             "independently searched best form-closure grasp, or run both")
    parser.add_argument("--q0", choices=["verifier", "box"], default="verifier",
                        help="sample initial poses from the re-verified exact Q0 (default) or "
                             "uniformly in the plan certificate's q0.inner_box")
    parser.add_argument("--step-mm", type=float, default=None,
                        help="longest finger move per simulation sub-step [mm] "
                             "(default finger radius / 4)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("-o", "--output", metavar="FIG.png", default=None,
                        help="write a figure: initial poses, final poses, error box plot")


def _format(summary: dict) -> str:
    l1 = summary["l1_error_m"]
    return (
        f"{summary['strategy']}: {summary['success_rate'] * 100:.0f}% of {summary['runs']} runs "
        f"within 1 mm / 1 deg; L1 error median {l1['median'] * 1e3:.3g} mm, "
        f"p90 {l1['p90'] * 1e3:.3g} mm, max {l1['max'] * 1e3:.3g} mm; "
        f"worst {summary['max_translation_error_m'] * 1e3:.3g} mm / "
        f"{summary['max_rotation_error_deg']:.3g} deg; jammed {summary['jammed_runs']}, "
        f"started in collision {summary['started_in_collision']}, "
        f"max penetration {summary['max_penetration_m'] * 1e3:.3g} mm; "
        f"finger travel {summary['mean_finger_travel_m'] * 1e3:.3g} mm"
    )


def main(args: argparse.Namespace) -> int:
    from certgrasp_ros.simulation import compare_strategies, load_plan

    if args.samples < 1:
        raise InputError("--samples must be at least 1")
    if args.step_mm is not None and not args.step_mm > 0:
        raise InputError("--step-mm must be positive")
    if args.output and not str(args.output).lower().endswith((".png", ".pdf", ".svg")):
        raise InputError("-o must name a .png, .pdf or .svg file")
    plan = load_plan(args.plan)
    options = {"max_step": args.step_mm * 1e-3} if args.step_mm else {}
    poses, outcomes = compare_strategies(plan, args.samples, args.seed,
                                         baseline=args.baseline,
                                         baseline_grasp=args.baseline_grasp, q0=args.q0,
                                         **options)
    summaries = [o.summary() for o in outcomes]
    if args.output:
        from certgrasp_ros.simulation.figure import write_comparison_figure

        try:
            write_comparison_figure(args.output, plan.pieces, plan.finger_radius, poses,
                                    outcomes, title=f"{plan.name}: {args.samples} initial poses")
        except OSError as exc:
            raise InputError(f"cannot write {args.output}: {exc.strerror}") from exc
    if args.json:
        json.dump({"plan": args.plan, "object": plan.name, "samples": args.samples,
                   "seed": args.seed, "q0_sampler": args.q0, "strategies": summaries},
                  sys.stdout, indent=2)
        print()
    else:
        where = "the verifier's Q0" if args.q0 == "verifier" else "the certificate's Q0 box"
        print(f"{plan.name}: {args.samples} initial poses from {where} (seed {args.seed})")
        for s in summaries:
            print(_format(s))
        if args.output:
            print(f"figure: {args.output}")
    return 0
