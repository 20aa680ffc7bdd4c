"""Read and write plan files (JSON, PLAN_FORMAT), rejecting bad ones with one-line messages.

A plan file is the hand-off between the planner, the verifier, the robot layer and the
pictures, so the loader checks everything the verifier relies on (object pieces, finger
radius, waypoints) and leaves the other keys as they are. Units are SI (metres, radians).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.file_io import read_text, write_text
from certgrasp_ros.q0_box import box_text, check_q0_box

PLAN_FORMAT = "certgrasp-plan/1"
MAX_COORD = 10.0  # m: anything farther from the goal frame is not a table-top grasp
MIN_PIECE_AREA = 1e-10  # m^2 (0.01 mm x 0.01 mm): smaller is degenerate
MAX_FINGER_RADIUS = 0.5  # m
MAX_PLAN_BYTES = 8_000_000  # a YuMi plan with its joint trajectory is ~50 kB
# The verifier's time grows with the time steps (tens of ms each; the planner writes 5 by
# default): a bound keeps `verify` of a hostile file to seconds, not hours.
MAX_STEPS = 500
MAX_FINGERS = 32


def load_plan(path: str | os.PathLike) -> dict:
    """Load and validate a plan file; raise InputError naming the first problem found."""
    text = read_text(path, "plan file", MAX_PLAN_BYTES)
    try:
        plan = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(
            f"plan file {path} is not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from None
    except RecursionError:
        raise InputError(f"plan file {path} nests JSON too deeply") from None
    return validate_plan(plan, source=str(path))


def save_plan(plan: dict, path: str | os.PathLike) -> Path:
    """Validate `plan` and write it atomically (`file_io.write_text`), indented by 2;
    returns the file written (a symlink's target).

    NumPy arrays and scalars are converted to lists and floats; NaN/inf are refused,
    because they would make the file unreadable by strict JSON parsers.
    """
    try:
        text = json.dumps(plan, indent=2, default=_to_json, allow_nan=False)
    except ValueError as exc:
        raise InputError(f"plan to save: {exc}") from None
    validate_plan(json.loads(text), source="plan to save")  # check what readers will see
    return write_text(path, text + "\n", "plan file")


def validate_plan(plan: Any, source: str = "plan") -> dict:
    """Check the keys the verifier needs; return the plan unchanged when it is valid."""
    if not isinstance(plan, dict):
        raise InputError(f"{source}: top level must be a JSON object")
    obj = plan.get("object")
    if not isinstance(obj, dict):
        raise InputError(f"{source}: missing key 'object' (an object with 'pieces')")
    if "pieces" not in obj:
        raise InputError(f"{source}: missing key 'object.pieces'")
    plan_pieces(plan, source)
    plan_finger_radius(plan, source)
    plan_waypoints(plan, source)
    plan_goal(plan, source)
    if plan.get("certificate") is not None and not isinstance(plan["certificate"], dict):
        raise InputError(f"{source}: 'certificate' must be a JSON object (or absent)")
    return plan


def plan_goal(plan: dict, source: str = "plan") -> tuple[float, float, float]:
    """The goal pose (x, y in m, theta in rad, grasp frame); (0, 0, 0) when absent."""
    goal = plan.get("goal", [0.0, 0.0, 0.0])
    if not (
        isinstance(goal, list)
        and len(goal) == 3
        and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in goal
        )
    ):
        raise InputError(f"{source}: 'goal' must be [x, y, theta], three finite numbers")
    if max(abs(goal[0]), abs(goal[1])) > MAX_COORD:
        raise InputError(f"{source}: 'goal' is more than {MAX_COORD} m from the grasp frame")
    return float(goal[0]), float(goal[1]), float(goal[2])


def plan_pieces(plan: dict, source: str = "plan") -> list[np.ndarray]:
    """The object's convex pieces as CCW (k,2) float arrays, validated."""
    return check_pieces(plan["object"]["pieces"], source)


def check_pieces(raw: Any, source: str = "plan") -> list[np.ndarray]:
    """`raw` (a JSON list of polygons) as convex CCW (k,2) float arrays, or InputError; the
    verifier's own input check, since its half-plane geometry relies on convex CCW pieces."""
    if not isinstance(raw, list) or not raw:
        raise InputError(f"{source}: 'object.pieces' must be a non-empty list of polygons")
    pieces = [_convex_piece(p, f"{source}: object.pieces[{i}]") for i, p in enumerate(raw)]
    lo = np.min([p.min(axis=0) for p in pieces], axis=0)
    hi = np.max([p.max(axis=0) for p in pieces], axis=0)
    extent = float(np.max(hi - lo))
    if extent > 2.0:
        raise InputError(f"{source}: object is {extent:.3g} m across; expected a table-top object")
    if extent < 1e-3:
        raise InputError(f"{source}: object is {extent * 1e3:.3g} mm across; too small")
    return pieces


def plan_finger_radius(plan: dict, source: str = "plan") -> float:
    """The finger radius in metres (>= 0), validated."""
    if "finger_radius" not in plan:
        raise InputError(f"{source}: missing key 'finger_radius' (metres, 0 for point fingers)")
    return check_finger_radius(plan["finger_radius"], source)


def check_finger_radius(r: Any, source: str = "plan") -> float:
    """`r` as a finger radius in metres (finite, 0 to MAX_FINGER_RADIUS), or InputError."""
    if isinstance(r, bool) or not isinstance(r, int | float) or not math.isfinite(r):
        raise InputError(f"{source}: 'finger_radius' must be a finite number, got {r!r}")
    if r < 0:
        raise InputError(f"{source}: 'finger_radius' is negative ({r})")
    if r > MAX_FINGER_RADIUS:
        raise InputError(f"{source}: 'finger_radius' {r} m is absurdly large")
    return float(r)


def plan_waypoints(plan: dict, source: str = "plan") -> np.ndarray:
    """Waypoints as an (N_T, N, 2) float array, validated (same finger count every step)."""
    if "waypoints" not in plan:
        raise InputError(f"{source}: missing key 'waypoints'")
    return check_waypoints(plan["waypoints"], source)


def check_waypoints(raw: Any, source: str = "plan") -> np.ndarray:
    """`raw` (a JSON list of time steps of [x, y] points) as an (N_T, N, 2) float array with
    the same finger count at every step, or InputError."""
    if not isinstance(raw, list) or not raw:
        raise InputError(f"{source}: 'waypoints' must be a non-empty list of time steps")
    if len(raw) > MAX_STEPS:
        raise InputError(
            f"{source}: {len(raw)} time steps in 'waypoints', more than the "
            f"{MAX_STEPS} accepted (the verifier's time grows with each)"
        )
    n_fingers = None
    for t, step in enumerate(raw):
        if not isinstance(step, list) or not step:
            raise InputError(f"{source}: waypoints[{t}] must be a non-empty list of [x, y]")
        if n_fingers is None:
            n_fingers = len(step)
            if n_fingers > MAX_FINGERS:
                raise InputError(f"{source}: {n_fingers} fingers, more than {MAX_FINGERS}")
        elif len(step) != n_fingers:
            raise InputError(
                f"{source}: waypoints[{t}] has {len(step)} fingers, waypoints[0] has {n_fingers}"
            )
        for i, p in enumerate(step):
            if not _is_point(p):
                raise InputError(f"{source}: waypoints[{t}][{i}] must be [x, y] finite numbers")
    arr = np.asarray(raw, dtype=float)
    if np.max(np.abs(arr)) > MAX_COORD:
        raise InputError(f"{source}: a waypoint is more than {MAX_COORD} m from the goal frame")
    return arr


def certified_box(certificate: dict | None) -> dict | None:
    """The box of initial poses to show and to place objects in: the box the plan was asked
    to certify (`plan --q0`) when the verifier holds it, since its user sized it to their
    placement; else the verifier's own inner box ({x, y, theta_deg}, or None)."""
    certificate = certificate or {}
    q0 = certificate.get("q0") or {}
    if certificate.get("q0_holds_box") and q0.get("required_box"):
        return q0["required_box"]
    return q0.get("inner_box")


def requested_box(certificate: Any) -> tuple[float, ...] | None:
    """The `plan --q0` box a stored certificate names, (x1, x2, y1, y2 in m, th1, th2 in deg),
    or None when it names none or a malformed one. Re-verifying a plan with it checks again
    that Q0 holds the box the plan was made for; the stored verdict itself is not used."""
    q0 = certificate.get("q0") if isinstance(certificate, dict) else None
    box = q0.get("required_box") if isinstance(q0, dict) else None
    if not isinstance(box, dict):
        return None
    try:
        values = tuple(float(v) for key in ("x", "y", "theta_deg") for v in box[key])
        return check_q0_box(values) if len(values) == 6 else None
    except (KeyError, TypeError, ValueError):
        return None


def q0_theta_text(q0: dict) -> str:
    """The text "Q0 theta in [a, b] deg", plus the range at the goal position when it is narrower:
    the two differ when Q0's outer slices hold only poses shifted off the goal, and a user
    placing the object at the goal with an orientation error needs the second."""
    lo, hi = (q0.get("theta_range_deg") or [float("nan"), float("nan")])[:2]
    text = f"Q0 theta in [{lo:.1f}, {hi:.1f}] deg"
    goal = q0.get("goal_theta_range_deg")
    if goal and (goal[0] > lo + 1e-9 or goal[1] < hi - 1e-9):
        text += f" ([{goal[0]:.1f}, {goal[1]:.1f}] at the goal position)"
    box = q0.get("required_box")
    if box:  # only certified plans are described here, and their Q0 holds the box
        text += f", holding the requested box {box_text((*box['x'], *box['y'], *box['theta_deg']))}"
    return text


def _convex_piece(raw: Any, where: str) -> np.ndarray:
    if not isinstance(raw, list) or len(raw) < 3:
        raise InputError(f"{where} must be a list of at least 3 [x, y] vertices")
    for j, p in enumerate(raw):
        if not _is_point(p):
            raise InputError(f"{where}[{j}] must be [x, y] finite numbers")
    v = np.asarray(raw, dtype=float)
    if np.max(np.abs(v)) > MAX_COORD:
        raise InputError(f"{where} has a vertex more than {MAX_COORD} m from the origin")
    if np.allclose(v[0], v[-1]) and len(v) > 3:
        v = v[:-1]  # a closed ring repeats its first vertex
    # Drop repeated consecutive vertices; they carry no edge.
    keep = np.linalg.norm(v - np.roll(v, 1, axis=0), axis=1) > 1e-12
    v = v[keep]
    if len(v) < 3:
        raise InputError(f"{where} is degenerate (fewer than 3 distinct vertices)")
    e = np.roll(v, -1, axis=0) - v
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    scale = float(np.max(np.linalg.norm(e, axis=1))) ** 2
    if np.any(cross > 1e-9 * scale) and np.any(cross < -1e-9 * scale):
        raise InputError(f"{where} is not convex")
    x, y = v[:, 0], v[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    if abs(area) < MIN_PIECE_AREA:
        raise InputError(f"{where} is degenerate (area {abs(area):.3g} m^2)")
    if area < 0:
        v = v[::-1].copy()
        e = np.roll(v, -1, axis=0) - v
        cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    # A ring that always turns left but winds more than once self-intersects.
    turn = np.arctan2(cross, np.sum(e * np.roll(e, -1, axis=0), axis=1))
    if abs(float(np.sum(turn)) - 2 * math.pi) > 1e-6:
        raise InputError(f"{where} is not convex (self-intersecting)")
    # Collinear vertices are harmless but add edges; keep only true corners.
    # cross[k] is the turn at vertex k+1 (between edges k and k+1).
    v = v[np.roll(cross > 1e-12 * scale, 1)]
    return np.ascontiguousarray(v)


def _is_point(p: Any) -> bool:
    return (
        isinstance(p, list | tuple)
        and len(p) == 2
        and all(
            isinstance(c, int | float) and not isinstance(c, bool) and math.isfinite(c) for c in p
        )
    )


def _to_json(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} to a plan file")
