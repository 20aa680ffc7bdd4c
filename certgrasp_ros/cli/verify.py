"""Verify a plan file independently: caging, convergence, uniqueness, form closure.

Exit code 0 when the plan is certified, 1 when it is not, 2 for bad input. The verdict is
computed from the object pieces, the finger radius and the waypoints and, for a plan with a
joint trajectory, from that trajectory put through forward kinematics at every stream
sample (trajectory_matches_fingers); the certificate then names it by its sha256.
"""

from __future__ import annotations

import argparse
import json
import math

from certgrasp_ros.errors import InputError
from certgrasp_ros.q0_box import box_text, parse_q0_box
from certgrasp_ros.verifier import DEFAULTS, Certificate, verify_plan_file


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("plan", help="plan JSON file (as `certgrasp plan --out` writes)")
    parser.add_argument("--json", action="store_true", help="print the certificate as JSON")
    parser.add_argument(
        "--dtheta",
        type=float,
        default=DEFAULTS["dtheta_deg"],
        metavar="DEG",
        help="orientation cell width in degrees (default %(default)s)",
    )
    parser.add_argument(
        "--max-finger-step",
        type=float,
        default=DEFAULTS["max_finger_step"],
        metavar="M",
        help="largest finger motion per time cell in metres (default %(default)s)",
    )
    parser.add_argument(
        "--q0",
        default=None,
        metavar="x1,x2,y1,y2,th1,th2",
        help="also require Q0 to contain this box of initial poses (m, m, m, m, deg, deg)",
    )


# The verifier's time grows as 1/dtheta and 1/max_finger_step; finer than a tenth of the
# defaults runs for minutes on a plain plan, and nothing is gained.
DTHETA_RANGE = (0.05, 10.0)  # deg
FINGER_STEP_RANGE = (0.0002, 0.05)  # m


def main(args: argparse.Namespace) -> int:
    for flag, value, (lo, hi) in (
        ("--dtheta", args.dtheta, DTHETA_RANGE),
        ("--max-finger-step", args.max_finger_step, FINGER_STEP_RANGE),
    ):
        if not (math.isfinite(value) and lo <= value <= hi):
            raise InputError(f"{flag} must be in [{lo:g}, {hi:g}], got {value:g}")
    cert = verify_plan_file(
        args.plan,
        dtheta_deg=args.dtheta,
        max_finger_step=args.max_finger_step,
        q0_box=parse_q0_box(args.q0),
    )
    if args.json:
        print(json.dumps(cert.to_dict(), indent=2))
    else:
        print(summary(cert, args.plan))
    return 0 if cert.certified else 1


def summary(cert: Certificate, name: str = "plan") -> str:
    """A few human lines: verdict, each check, Q0, limit orientations, reasons."""
    d = cert.to_dict()
    verdict = "CERTIFIED" if cert.certified else "NOT CERTIFIED"
    lines = [
        f"{name}: {verdict} (verified in {d['verify_time_s']:.2f} s at "
        f"Δθ = {d['resolution']['dtheta_deg']}°, finger step "
        f"{1e3 * d['resolution']['max_finger_step_m']:.1f} mm)"
    ]
    for key, value in cert.checks.items():
        lines.append(f"  {'yes' if value else 'NO '}  {key.replace('_', ' ')}")
    lines.append(f"  form-closure margin {d['form_closure_margin']:.3f}")
    traj = d.get("trajectory")
    if traj:
        worst = traj.get("max_finger_error_m")
        lines.append(
            f"  joint trajectory: {traj['points']} points, {traj['samples_checked']} "
            f"configurations checked by forward kinematics at {traj['rate_hz']:g} Hz stream "
            "samples"
            + (
                f" (fingers within {1e3 * worst:.2f} mm of the certified paths)"
                if worst is not None
                else ""
            )
            + f", sha256 {traj['sha256']}"
        )
    q0 = d["q0"]
    lo, hi = q0["theta_range_deg"]
    lines.append(
        f"  Q0: θ in [{lo:.1f}°, {hi:.1f}°], area at θ = 0: {1e4 * q0['area_at_theta0_m2']:.2f} cm²"
    )
    g_lo, g_hi = q0["goal_theta_range_deg"]
    lines.append(f"  goal position in Q0 for θ in [{g_lo:.1f}°, {g_hi:.1f}°]")
    if q0["inner_box"]:
        b = q0["inner_box"]
        lines.append(
            f"  Q0 inner box: x [{1e3 * b['x'][0]:.1f}, {1e3 * b['x'][1]:.1f}] mm, "
            f"y [{1e3 * b['y'][0]:.1f}, {1e3 * b['y'][1]:.1f}] mm, "
            f"θ [{b['theta_deg'][0]:.1f}°, {b['theta_deg'][1]:.1f}°]"
        )
    if "required_box" in q0:
        b = q0["required_box"]
        held = "holds" if cert.checks.get("q0_holds_box") else "does NOT hold"
        lines.append(
            f"  Q0 {held} the requested box {box_text((*b['x'], *b['y'], *b['theta_deg']))}"
        )
    lims = ", ".join(
        "-" if x is None else f"[{x[0]:.1f}, {x[1]:.1f}]" for x in d["limit_orientations_deg"]
    )
    lines.append(f"  limit orientations per waypoint (deg): {lims}")
    if d["final_extent_mm"] is not None and not math.isnan(d["final_extent_mm"]):
        lines.append(
            f"  final reachable set: within {d['final_extent_mm']:.3f} mm and "
            f"±{d['final_extent_deg']:.2f}° of the goal"
        )
    for reason in d["reasons"]:
        lines.append(f"  reason: {reason}")
    return "\n".join(lines)
