"""Plan a certified grasp (MIQP1 with CasADi + HiGHS) and verify it independently.

Exit 0 only when the independent verifier certifies the plan; 1 with a plain reason when no
certified plan was found (infeasible, time limit, or the verifier rejected every MIP
answer); 2 for bad input. OBJECT is a name from config/objects.yaml or an object file.

Without --theta the widest range of WIDEST_FIRST that certifies is planned, each range with
the whole --time-limit: the paper's ±22.5° is more than some object and gripper pairs allow
(the T with YuMi's 50 mm stroke), and a user who did not ask for a range wants a plan, told
which range it certifies and why the wider ones failed. --theta asks for one range only.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from certgrasp_ros.errors import InputError, NotCertifiedError

# Ranges tried in turn without --theta (deg): the paper's robot range first, then 5° less
# each time; the T on YuMi fails at 22.5 and 17.5 in about 30 s each and certifies at 12.5.
WIDEST_FIRST = (22.5, 17.5, 12.5, 7.5)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("object", metavar="OBJECT", help="benchmark name (T, rpg01, ...) or file")
    parser.add_argument("--fingers", type=int, default=4, help="point fingers, 4 to 8 (default 4)")
    parser.add_argument("--steps", type=int, default=5, help="time steps N_T (default 5)")
    parser.add_argument("--theta", type=float, default=None, metavar="DEG",
                        help="certified rotation range +-DEG (default: the widest of "
                             + ", ".join(f"{t:g}" for t in WIDEST_FIRST) + " that certifies)")
    parser.add_argument("--finger-radius", type=float, default=None, metavar="M",
                        help="finger radius in metres (default: the object's, else 0.004)")
    parser.add_argument("--q0", default=None, metavar="x1,x2,y1,y2,th1,th2",
                        help="initial poses to certify, a box (m, m, m, m, deg, deg): "
                             "modelled in the MIP, and the verifier's Q0 must contain it")
    parser.add_argument("--solver", default="highs", choices=("highs", "gurobi", "bonmin"))
    parser.add_argument("--time-limit", type=float, default=60.0, metavar="S",
                        help="wall-clock limit for the whole planning call (default 60)")
    parser.add_argument("--robot", default=None, metavar="NAME",
                        help="add the robot's gripper constraints (config/NAME.yaml) and "
                             "compute its joint trajectory")
    parser.add_argument("--out", default=None, metavar="PLAN.json", help="plan file to write")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def robot_gripper_constraints(name: str):
    """The robot's planar gripper constraints (robot package), or InputError."""
    try:
        from certgrasp_ros.robot.planning_constraints import gripper_constraints
    except ImportError as exc:  # the robot package is optional for free-finger plans
        raise InputError(f"--robot {name}: robot support is not installed ({exc})") from None
    return gripper_constraints(name)


def add_joint_trajectory(plan: dict, name: str) -> str | None:
    """Add the joint trajectory to a certified plan; returns a reason when it fails."""
    from certgrasp_ros.robot.joint_trajectory import plan_joint_trajectory

    try:
        extra = plan_joint_trajectory(plan, name)
    except (InputError, NotCertifiedError, RuntimeError, ValueError) as exc:
        return str(exc)
    plan.update(extra)
    plan["robot"] = name
    return None


def main(args: argparse.Namespace) -> int:
    from certgrasp_ros.geometry.objects import load_object
    from certgrasp_ros.verifier.certificate import parse_q0_box

    t0 = time.perf_counter()
    obj = load_object(args.object)
    if args.fingers < 1:
        raise InputError(f"--fingers must be a positive integer (got {args.fingers})")
    if args.theta is not None:
        ranges = [args.theta]
        q0 = parse_q0_box(args.q0, args.theta)
    else:
        q0 = parse_q0_box(args.q0, WIDEST_FIRST[0])
        # a box is asked for as it is: ranges narrower than its θ extent cannot hold it
        ranges = [t for t in WIDEST_FIRST if q0 is None or -t <= q0[4] and q0[5] <= t]
    gc = robot_gripper_constraints(args.robot) if args.robot else None
    narrower: list[dict] = []  # ranges that gave no plan, and why
    for theta in ranges:
        result, plan, certified, reason = _plan_range(obj, args, theta, q0, gc)
        if certified:
            break
        narrower.append({"theta_deg": theta, "reason": reason})
        if not result.attempts:  # no MIP was posed (too few fingers, no contacts fit):
            break                # a narrower range asks the same of the object
    if args.out and result.waypoints is not None:
        from certgrasp_ros.plan_file import save_plan

        save_plan(plan, args.out)
    wider = narrower if certified else narrower[:-1]
    elapsed = time.perf_counter() - t0  # every range tried
    if args.json:
        print(json.dumps({"certified": certified, "reason": reason, "theta_deg": theta,
                          "wider_ranges_not_certified": wider,
                          "solver": result.solver, "certificate": result.certificate,
                          "time_to_certified_s": elapsed if certified else None,
                          "total_time_s": elapsed, "out": args.out,
                          "attempts": [{"final_facets": list(a.candidate), "loop": list(a.loop),
                                        "status": a.status, "reason": a.reason,
                                        "time_s": round(a.solve_time_s, 3)}
                                       for a in result.attempts]}, indent=2))
    elif certified:
        from certgrasp_ros.plan_file import q0_theta_text

        print(f"{obj.name}: CERTIFIED at ±{theta:g}° in {elapsed:.2f} s "
              f"(MIP {result.solver['solve_time_s']:.2f} s, {result.solver['binaries']} "
              f"binaries, {result.solver['constraints']} constraints; cost "
              f"{result.solver['cost']:.3e} m^2); {q0_theta_text(result.certificate['q0'])}"
              + (f"; wrote {args.out}" if args.out else ""))
        for failed in wider:
            print(f"  not certified at ±{failed['theta_deg']:g}°: {failed['reason']}")
    if not certified:
        if not args.json:
            for failed in narrower:
                print(f"certgrasp plan: not certified at ±{failed['theta_deg']:g}°: "
                      f"{failed['reason']}", file=sys.stderr)
        return 1
    return 0


def _plan_range(obj, args: argparse.Namespace, theta: float, q0, gc):
    """(planner result, plan dict, certified and executable, reason) for one range."""
    from certgrasp_ros.planner import PlanOptions, plan_grasp

    options = PlanOptions(fingers=args.fingers, steps=args.steps,
                          theta=math.radians(theta), finger_radius=args.finger_radius,
                          solver=args.solver, time_limit=args.time_limit,
                          q0_box=q0, gripper_constraints=gc)
    result = plan_grasp(obj, options)
    certified, reason = result.certified, result.reason
    plan = result.plan_dict(obj)
    if certified and args.robot:
        failure = add_joint_trajectory(plan, args.robot)
        if failure:
            certified = False
            reason = f"certified plan, but no executable joint trajectory: {failure}"
    return result, plan, certified, reason
