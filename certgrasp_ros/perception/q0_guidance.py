"""Is the object inside the certified set Q0, and if not, how should a person move it?

Q0 is the verifier's robust inner box {x: [x1, x2], y: [y1, y2], theta_deg: [t1, t2]} of
object poses in the goal frame (COMMON.md verifier contract): for every pose in it the
plan is certified. The box is axis-aligned in (x, y, θ), so the smallest correction is
per coordinate: clamp into the interval. We aim a margin inside the boundary (a person
who moves exactly the stated amount should land inside, not on the edge), and at the
centre when an interval is too narrow for that.

Directions are said relative to the robot, in its base frame (REP-103): +x is forward,
away from the robot; +y is the robot's left; rotations are seen from above
(counter-clockwise = positive about +z).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from certgrasp_ros.errors import InputError, NotCertifiedError

DEFAULT_MARGIN_M = 0.002  # aim this far inside the box edge (or a quarter of its width)
DEFAULT_MARGIN_RAD = math.radians(1.0)
_SAY_MIN_M = 0.00005  # below 0.05 mm / 0.05° a correction is not worth saying
_SAY_MIN_RAD = math.radians(0.05)


def wrap_angle(a: float) -> float:
    """Angle in (-π, π]."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


def _interval(values, name: str, scale: float = 1.0) -> tuple[float, float]:
    try:
        lo, hi = (float(v) * scale for v in values)
    except (TypeError, ValueError):
        raise InputError(
            f"Q0 inner_box.{name} must be two numbers [lo, hi], got {values!r}"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(f"Q0 inner_box.{name} is not finite: {values!r}")
    if lo > hi:
        raise InputError(f"Q0 inner_box.{name} is empty: lower {values[0]} > upper {values[1]}")
    return lo, hi


@dataclass(frozen=True)
class Q0Box:
    """Certified box of object poses in the goal frame: x, y in metres, theta in radians."""

    x: tuple[float, float]
    y: tuple[float, float]
    theta: tuple[float, float]

    @classmethod
    def from_inner_box(cls, box: Mapping) -> Q0Box:
        """From the verifier's `q0.inner_box` ({x, y, theta_deg})."""
        if not isinstance(box, Mapping) or not {"x", "y", "theta_deg"} <= set(box):
            raise InputError("Q0 inner_box needs x, y and theta_deg intervals")
        return cls(
            x=_interval(box["x"], "x"),
            y=_interval(box["y"], "y"),
            theta=_interval(box["theta_deg"], "theta_deg", math.pi / 180.0),
        )

    @classmethod
    def from_certificate(cls, certificate: Mapping) -> Q0Box:
        """From a certificate dict (plan file `certificate` or `Certificate.to_dict()`), with
        `plan_file.certified_box`'s choice of box."""
        from certgrasp_ros.plan_file import certified_box

        if not certificate.get("certified", False):
            raise NotCertifiedError("the plan is not certified: it has no Q0 for the object")
        box = certified_box(certificate)
        if box is None:
            raise InputError("the certificate has no q0.inner_box")
        return cls.from_inner_box(box)

    @classmethod
    def from_key_values(cls, values: Mapping[str, str], prefix: str = "certificate.") -> Q0Box:
        """From the flattened key/values of the latched certificate DiagnosticArray."""
        if values.get(f"{prefix}certified") != "true":
            raise NotCertifiedError("the published plan is not certified: no Q0")
        name = "required_box" if values.get(f"{prefix}q0_holds_box") == "true" else "inner_box"
        box = {}
        for key in ("x", "y", "theta_deg"):
            raw = values.get(f"{prefix}q0.{name}.{key}")
            if raw is None:
                raise InputError(f"certificate has no {prefix}q0.{name}.{key}")
            try:
                box[key] = json.loads(raw)
            except json.JSONDecodeError:
                raise InputError(
                    f"certificate {prefix}q0.{name}.{key} is not JSON: {raw!r}"
                ) from None
        return cls.from_inner_box(box)

    @property
    def centre(self) -> tuple[float, float, float]:
        return (sum(self.x) / 2, sum(self.y) / 2, sum(self.theta) / 2)

    def contains(self, x: float, y: float, theta: float) -> bool:
        th = self._unwrap(theta)
        return (
            self.x[0] <= x <= self.x[1]
            and self.y[0] <= y <= self.y[1]
            and self.theta[0] <= th <= self.theta[1]
        )

    def _unwrap(self, theta: float) -> float:
        """θ expressed within ±π of the box centre (angles are periodic, the box is not)."""
        c = self.centre[2]
        return c + wrap_angle(theta - c)

    def describe(self) -> str:
        return (
            f"x {self.x[0] * 1e3:+.1f}…{self.x[1] * 1e3:+.1f} mm, "
            f"y {self.y[0] * 1e3:+.1f}…{self.y[1] * 1e3:+.1f} mm, "
            f"θ {math.degrees(self.theta[0]):+.1f}…{math.degrees(self.theta[1]):+.1f}°"
        )


def q0_of_plan_file(
    path: str, object_name: str | None = None
) -> tuple[Q0Box, tuple[float, float, float], str | None]:
    """(Q0 box, goal, object name) of a plan file, from the independent verifier run now.

    The certificate stored in the file is not trusted (it is text anyone can edit): the
    verifier recomputes it from the plan's object, finger radius and waypoints, with the
    `plan --q0` box the stored one names. NotCertifiedError when the verifier rejects the
    plan; InputError for a bad file, or when the plan is for an object other than
    `object_name` (its Q0 says nothing about where this object may lie).
    """
    from certgrasp_ros.plan_file import (
        load_plan,
        plan_finger_radius,
        plan_goal,
        plan_pieces,
        plan_waypoints,
        requested_box,
    )
    from certgrasp_ros.verifier import verify_plan

    plan = load_plan(path)
    name = plan["object"].get("name")
    name = None if name is None else str(name)
    if object_name is not None and name is not None and name != object_name:
        raise InputError(f"plan {path} is for object {name!r}, not {object_name!r}")
    cert = verify_plan(
        plan_pieces(plan),
        plan_finger_radius(plan),
        plan_waypoints(plan),
        q0_box=requested_box(plan.get("certificate")),
    )
    if not cert.certified:
        why = cert.reasons[0] if cert.reasons else "no reason given"
        raise NotCertifiedError(f"plan {path} is not certified by the verifier: {why}")
    return Q0Box.from_certificate(cert.to_dict()), plan_goal(plan, str(path)), name


@dataclass(frozen=True)
class PlacementAdvice:
    """The answer: inside or not, and the correction as numbers and as a sentence."""

    inside: bool
    pose: tuple[float, float, float]  # object pose in the goal frame (x, y, θ)
    target: tuple[float, float, float]  # where we ask the person to put it (goal frame)
    correction: tuple[float, float, float]  # target − pose, goal frame
    correction_base: tuple[float, float, float]  # (dx, dy, dθ) in the robot base frame
    narrow_axes: tuple[str, ...]  # intervals too narrow to aim inside with the margin
    sentence: str

    def to_dict(self) -> dict:
        return {
            "inside": self.inside,
            "pose": list(self.pose),
            "target": list(self.target),
            "correction": list(self.correction),
            "correction_base": list(self.correction_base),
            "move_forward_mm": self.correction_base[0] * 1e3,
            "move_left_mm": self.correction_base[1] * 1e3,
            "rotate_ccw_deg": math.degrees(self.correction_base[2]),
            "narrow_axes": list(self.narrow_axes),
            "sentence": self.sentence,
        }


def _aim(value: float, lo: float, hi: float, margin: float) -> tuple[float, bool]:
    """Nearest point to `value` in [lo + m, hi − m]; the centre if the interval is narrow."""
    if lo <= value <= hi:
        return value, False
    m = min(margin, (hi - lo) / 4.0)
    narrow = (hi - lo) < margin
    if narrow:
        return (lo + hi) / 2.0, True
    return min(max(value, lo + m), hi - m), False


def _mm(d: float) -> str:
    mm = abs(d) * 1e3
    return f"{mm:.0f} mm" if mm >= 10 else f"{mm:.1f} mm"


def _deg(a: float) -> str:
    deg = abs(math.degrees(a))
    return f"{deg:.0f}°" if deg >= 10 else f"{deg:.1f}°"


def placement_sentence(dx_base: float, dy_base: float, dtheta: float) -> str:
    """'Move the object 12 mm towards the robot and 3 mm to the robot's left, then rotate
    it 5° clockwise (seen from above).' — base-frame corrections in words."""
    moves = []
    if abs(dx_base) >= _SAY_MIN_M:
        moves.append(f"{_mm(dx_base)} {'away from' if dx_base > 0 else 'towards'} the robot")
    if abs(dy_base) >= _SAY_MIN_M:
        moves.append(f"{_mm(dy_base)} to the robot's {'left' if dy_base > 0 else 'right'}")
    turn = ""
    if abs(dtheta) >= _SAY_MIN_RAD:
        sense = "counter-clockwise" if dtheta > 0 else "clockwise"
        turn = f"{_deg(dtheta)} {sense} (seen from above) about its origin"
    if moves and turn:
        return f"Move the object {' and '.join(moves)}, then rotate it {turn}."
    if moves:
        return f"Move the object {' and '.join(moves)}."
    if turn:
        return f"Rotate the object {turn}."
    return "No move needed."


def advise_placement(
    planar_in_grasp: tuple[float, float, float],
    box: Q0Box,
    *,
    goal: tuple[float, float, float] = (0.0, 0.0, 0.0),
    base_T_grasp: np.ndarray | None = None,
    margin_m: float = DEFAULT_MARGIN_M,
    margin_rad: float = DEFAULT_MARGIN_RAD,
) -> PlacementAdvice:
    """Check the object's planar pose (grasp frame) against Q0 (goal frame) and advise.

    `goal` is the plan's goal pose q* in the grasp frame (the plan file's `goal`);
    `base_T_grasp` turns the correction into robot-relative directions.
    """
    x, y, th = planar_in_grasp
    gx, gy, gth = goal
    c, s = math.cos(gth), math.sin(gth)
    px, py = c * (x - gx) + s * (y - gy), -s * (x - gx) + c * (y - gy)
    pth = box._unwrap(th - gth)
    pose = (px, py, pth)
    inside = box.contains(*pose)
    tx, nx = _aim(px, *box.x, margin_m)
    ty, ny = _aim(py, *box.y, margin_m)
    tth, nth = _aim(pth, *box.theta, margin_rad)
    narrow = tuple(a for a, n in zip(("x", "y", "theta"), (nx, ny, nth), strict=True) if n)
    dx, dy, dth = tx - px, ty - py, tth - pth
    # goal frame → grasp frame → base frame (a grasp frame facing down flips rotations)
    R = np.eye(3) if base_T_grasp is None else np.asarray(base_T_grasp)[:3, :3]
    d_grasp = np.array([c * dx - s * dy, s * dx + c * dy, 0.0])
    d_base = R @ d_grasp
    dth_base = dth * (1.0 if R[2, 2] >= 0 else -1.0)
    if inside:
        sentence = (
            f"The object is inside Q0 (x {px * 1e3:+.1f} mm, y {py * 1e3:+.1f} mm, "
            f"θ {math.degrees(pth):+.1f}° from the goal; Q0: {box.describe()})."
        )
    else:
        sentence = placement_sentence(float(d_base[0]), float(d_base[1]), dth_base)
        sentence = "Outside Q0. " + sentence
        if narrow:
            sentence += (
                f" Q0 is narrower than the placement margin in {', '.join(narrow)} "
                f"({box.describe()}): aim for its centre, or re-plan for a larger Q0 (plan --q0)."
            )
    return PlacementAdvice(
        inside=inside,
        pose=pose,
        target=(tx, ty, tth),
        correction=(dx, dy, dth),
        correction_base=(float(d_base[0]), float(d_base[1]), float(dth_base)),
        narrow_axes=narrow,
        sentence=sentence,
    )
