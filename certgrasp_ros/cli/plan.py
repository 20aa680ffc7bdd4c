"""Plan a certified grasp (MIQP1 with CasADi + HiGHS) and verify it independently.

Exit 0 only when the independent verifier certifies the plan; 1 with a plain reason when no
certified plan was found (infeasible, time limit, or the verifier rejected every MIP
answer); 2 for bad input. OBJECT is a name from config/objects.yaml or an object file.

Without --theta the widest range that certifies is planned (the ranges are listed under
--theta), each range with the whole --time-limit; --theta asks for one range only.

--out is checked before planning (a regular file or a new name in a writable directory;
a symlink is followed). If writing still fails after planning, the plan goes to a file in
the temporary directory, named on stderr, and the exit code is 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import TYPE_CHECKING

from certgrasp_ros import api
from certgrasp_ros.api import WIDEST_FIRST

if TYPE_CHECKING:  # the help must not import CasADi
    from certgrasp_ros.planner import PlanOptions

# Seconds the planner lets running MIPs overrun --time-limit (planner/solve.py's
# OVERRUN_GRACE; a copy, as the help must not import CasADi; a test keeps them equal).
OVERRUN_GRACE = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("object", metavar="OBJECT", help="benchmark name (T, rpg01, ...) or file")
    parser.add_argument("--fingers", type=int, default=4, help="point fingers, 4 to 8 (default 4)")
    parser.add_argument("--steps", type=int, default=5, help="time steps N_T (default 5)")
    parser.add_argument(
        "--theta",
        type=float,
        default=None,
        metavar="DEG",
        help="certified rotation range +-DEG (default: the widest of "
        + ", ".join(f"{t:g}" for t in WIDEST_FIRST)
        + " that certifies)",
    )
    parser.add_argument(
        "--finger-radius",
        type=float,
        default=None,
        metavar="M",
        help="finger radius in metres (default: the object's, else 0.004)",
    )
    parser.add_argument(
        "--q0",
        default=None,
        metavar="x1,x2,y1,y2,th1,th2",
        help="initial poses to certify, a box (m, m, m, m, deg, deg): "
        "modelled in the MIP, and the verifier's Q0 must contain it",
    )
    parser.add_argument("--solver", default="highs", choices=("highs", "gurobi", "bonmin"))
    parser.add_argument(
        "--time-limit",
        type=float,
        default=60.0,
        metavar="S",
        help="MIP search time per rotation range (default 60): no new MIP "
        "starts after S seconds, and MIPs still running then get up to "
        f"{OVERRUN_GRACE:g} s more to finish their solve and verification; "
        "without --theta each range tried has its own S; the robot's "
        "joint trajectory (--robot) comes after",
    )
    parser.add_argument(
        "--robot",
        default=None,
        metavar="NAME",
        help="add the robot's gripper constraints (config/NAME.yaml) and "
        "compute its joint trajectory",
    )
    add_workers_argument(parser)
    parser.add_argument("--out", default=None, metavar="PLAN.json", help="plan file to write")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def add_workers_argument(parser: argparse.ArgumentParser) -> None:
    """--workers, shared with `bench`: how many MIP attempts run at once."""
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="MIP attempts at once, each in its own process (default: one per core "
        "this process may use)",
    )


def main(args: argparse.Namespace) -> int:
    from certgrasp_ros.geometry.objects import load_object

    t0 = time.perf_counter()
    if args.out:  # before planning: a bad --out must not cost a plan
        from certgrasp_ros.file_io import check_output_file

        check_output_file(args.out, "--out")
    obj = load_object(args.object)
    outcome = api.plan(obj, _options(args), theta_deg=args.theta, robot=args.robot)
    elapsed = time.perf_counter() - t0  # every range tried
    out, write_error = args.out, None
    if args.out and outcome.result.waypoints is not None:
        out, write_error = _save(outcome.plan, args.out, obj.name)
    if args.json:
        print(json.dumps(_json_report(outcome, elapsed, out), indent=2))
    elif outcome.certified:
        _print_certified(obj.name, outcome, elapsed, out)
    else:
        _print_not_certified(outcome)
    if write_error:
        print(f"certgrasp plan: error: {write_error}", file=sys.stderr)
        return 2
    return 1 if not outcome.certified else 0


def _options(args: argparse.Namespace) -> PlanOptions:
    """The planner's options from the command line; --q0 is parsed against the range
    planned first (the widest without --theta), as the box's rotation must lie within it."""
    from certgrasp_ros.planner import PlanOptions
    from certgrasp_ros.verifier.certificate import parse_q0_box

    q0 = parse_q0_box(args.q0, WIDEST_FIRST[0] if args.theta is None else args.theta)
    return PlanOptions(
        fingers=args.fingers,
        steps=args.steps,
        finger_radius=args.finger_radius,
        solver=args.solver,
        time_limit=args.time_limit,
        q0_box=q0,
        **({} if args.workers is None else {"workers": args.workers}),
    )


def _json_report(outcome: api.PlanOutcome, elapsed: float, out: str | None) -> dict:
    """The --json document: the verdict, the certificate and every MIP attempt, so a
    script sees why a plan was or was not certified without parsing text."""
    result, certified = outcome.result, outcome.certified
    return {
        "certified": certified,
        "reason": outcome.reason,
        "theta_deg": outcome.theta_deg,
        "wider_ranges_not_certified": outcome.wider_failures,
        "solver": result.solver,
        "certificate": result.certificate,
        "time_to_certified_s": elapsed if certified else None,
        "total_time_s": elapsed,
        "out": out,
        "attempts": [
            {
                "final_facets": list(a.candidate),
                "loop": list(a.loop),
                "status": a.status,
                "reason": a.reason,
                "time_s": round(a.solve_time_s, 3),
            }
            for a in result.attempts
        ],
    }


def _print_certified(name: str, outcome: api.PlanOutcome, elapsed: float, out: str | None) -> None:
    """One summary line on stdout, then the wider ranges that did not certify, so the
    user sees what the answer cost and why it is not wider."""
    from certgrasp_ros.plan_file import q0_theta_text

    solver = outcome.result.solver
    print(
        f"{name}: CERTIFIED at ±{outcome.theta_deg:g}° in {elapsed:.2f} s "
        f"(MIP {solver['solve_time_s']:.2f} s, {solver['binaries']} "
        f"binaries, {solver['constraints']} constraints; cost "
        f"{solver['cost']:.3e} m^2); {q0_theta_text(outcome.result.certificate['q0'])}"
        + (f"; wrote {out}" if out else "")
    )
    for failed in outcome.wider_failures:
        print(f"  not certified at ±{failed['theta_deg']:g}°: {failed['reason']}")


def _print_not_certified(outcome: api.PlanOutcome) -> None:
    """The reason of every range tried, on stderr: no certified plan is a failure."""
    for failed in outcome.wider_failures:
        print(
            f"certgrasp plan: not certified at ±{failed['theta_deg']:g}°: {failed['reason']}",
            file=sys.stderr,
        )
    at = f" at ±{outcome.theta_deg:g}°" if outcome.posed_a_mip else ""  # else no range was tried
    print(f"certgrasp plan: not certified{at}: {outcome.reason}", file=sys.stderr)


def _save(plan: dict, path: str, name: str) -> tuple[str | None, str | None]:
    """Write the plan to `path`; if that fails after all, to a new file in the temporary
    directory, so a finished plan is not lost. (file written or None, error or None)."""
    import tempfile

    from certgrasp_ros.file_io import OutputWriteError
    from certgrasp_ros.plan_file import save_plan

    try:
        save_plan(plan, path)
        return path, None
    except OutputWriteError as exc:
        error = str(exc)
    try:
        fd, fallback = tempfile.mkstemp(prefix=f"certgrasp_plan_{name}_", suffix=".json")
        os.close(fd)
        save_plan(plan, fallback)
    except (OSError, OutputWriteError):  # the temporary directory too: the plan to stdout
        print(json.dumps(plan, indent=2, default=_plain))
        return (
            None,
            f"{error}; the temporary directory is not writable either: the plan is on stdout",
        )
    return fallback, f"{error}; the plan is saved in {fallback} instead"


def _plain(value):
    return value.tolist() if hasattr(value, "tolist") else str(value)
