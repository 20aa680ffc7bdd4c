"""Simulate a plan in MuJoCo from initial poses sampled in its certified Q0.

The object lies on a viscous table (quasi-static pushing); the fingers are kinematic
cylinders of the plan's radius following the waypoints slowly. Prints the success rate
(final pose within 2 mm and 1 degree of the goal), the L1 final-pose error (|dx| + |dy| in
mm plus |dtheta| in degrees), jams and whether the object ended immobilised. -o draws the
initial poses (grey) driven to the goal (purple) by the finger paths (blue).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from certgrasp_ros.errors import InputError


def add_simulation_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags shared with `certgrasp compare`."""
    parser.add_argument(
        "--trials", type=int, default=100, help="initial poses sampled in Q0 (default 100)"
    )
    parser.add_argument(
        "--friction",
        type=float,
        default=0.0,
        metavar="MU",
        help="finger-object friction coefficient (default 0: frictionless, "
        "as the certificates assume)",
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument(
        "--speed",
        type=float,
        default=10.0,
        metavar="MM_S",
        help="finger speed along the waypoints [mm/s] (default 10)",
    )
    parser.add_argument(
        "--q0",
        choices=["verifier", "box"],
        default="verifier",
        help="sample the re-verified exact Q0 (default) or uniformly the "
        "plan certificate's stored box: a held --q0 box, else "
        "q0.inner_box (the paper's Q0 when it is a box; edited plans)",
    )
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument(
        "-o",
        "--output",
        metavar="FIG.png",
        default=None,
        help="write a figure (.png, .pdf or .svg)",
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("plan", metavar="PLAN.json", help="plan file (certgrasp-plan/1)")
    add_simulation_arguments(parser)


def check_simulation_arguments(args: argparse.Namespace) -> None:
    """InputError for values argparse lets through."""
    if args.trials < 1:
        raise InputError("--trials must be at least 1")
    if not 0 <= args.seed < 2**63:  # NumPy seeds are non-negative
        raise InputError(f"--seed must be a non-negative integer, got {args.seed}")
    if not (math.isfinite(args.friction) and args.friction >= 0):
        raise InputError("--friction must be a number >= 0")
    if not (math.isfinite(args.speed) and 0 < args.speed <= 1000):
        raise InputError("--speed must be in (0, 1000] mm/s")
    if args.output:  # before simulating: an unwritable -o must not cost the trials
        from certgrasp_ros.file_io import check_output_file

        check_output_file(args.output, "-o", suffixes=(".png", ".pdf", ".svg"))


def trial_options(args: argparse.Namespace):
    from certgrasp_ros.simulation import TrialOptions

    return TrialOptions(speed=args.speed * 1e-3)


def format_summary(s: dict) -> str:
    """One line per strategy for the text output."""
    return (
        f"{s['strategy']}: {s['success_rate'] * 100:.0f}% of {s['trials']} trials within "
        f"2 mm / 1 deg; L1 error (mm + deg) median {s['median_error_l1']:.3g}, "
        f"p90 {s['p90_error_l1']:.3g}, max {s['max_error_l1']:.3g}; immobilised "
        f"{s['immobilised']}, jammed {s['jammed']}; friction {s['friction']:g}"
    )


def write_figure(path: str, draw, *args, **kwargs) -> None:
    """Run a figure writer through `file_io.write_with` (temporary file, then rename)."""
    from certgrasp_ros.file_io import write_with

    write_with(path, draw, *args, what="-o", **kwargs)


def main(args: argparse.Namespace) -> int:
    from certgrasp_ros.simulation import load_plan, simulate_plan

    check_simulation_arguments(args)
    plan = load_plan(args.plan)
    poses, outcome = simulate_plan(
        plan,
        args.trials,
        args.seed,
        friction=args.friction,
        q0=args.q0,
        trial_options=trial_options(args),
    )
    summary = outcome.summary()
    if args.output:
        from certgrasp_ros.simulation.figure import write_convergence_figure

        write_figure(
            args.output,
            write_convergence_figure,
            plan.pieces,
            plan.finger_radius,
            poses,
            outcome,
            title=f"{plan.name}: {args.trials} initial poses in Q0",
        )
    if args.json:
        json.dump(
            {
                **summary,
                "plan": args.plan,
                "object": plan.name,
                "seed": args.seed,
                "q0_sampler": args.q0,
            },
            sys.stdout,
            indent=2,
        )
        print()
    else:
        where = "the verifier's Q0" if args.q0 == "verifier" else "the certificate's Q0 box"
        print(
            f"{plan.name}: {args.trials} initial poses from {where} (seed {args.seed}), "
            f"fingers at {args.speed:g} mm/s"
        )
        print(format_summary(summary))
        if args.output:
            print(f"figure: {args.output}")
    return 0
