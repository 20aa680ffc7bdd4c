"""Robot kinematics inside MIQP1: parallel-jaw grippers holding pairs of point fingers.

The robot package turns a robot configuration into this planar data
(`certgrasp_ros.robot.planning_constraints.gripper_constraints(cfg)`). A gripper holds
fingers (a, b); its jaw vector d = p_b - p_a sets its yaw (the direction of d: the wrist
turns) and its opening (|d|: the jaws open and close). Between waypoints both fingers move
on straight lines, so d does too, and every constraint below is linear in d and imposed at
both ends of each segment, which makes it hold all along the segment:
- yaw sector: per segment, d lies in one sector of yaws [phi_k - w, phi_k + w] (a binary
  choice among `yaw_candidates` = the sector centres phi_k, half-width `yaw_half_width`),
  with u(phi_k) . d >= the least opening: the fingers never pass through each other, and
  the yaw may turn within the sector (and from sector to sector at the waypoints). With
  w = 0 the sector is a fixed closing axis;
- stroke: |d| <= the largest opening, by a polygon inscribed in that circle (convex, no
  binaries);
- reach: the gripper centre c = (p_a + p_b) / 2 satisfies reach_A c <= reach_b (goal frame,
  m; a convex inner approximation of the arm's reach with vertical fingers);
- hands apart: each gripper's footprint (a convex polygon around its centre in the tool
  frame, x along d) keeps `hand_clearance` from the other's, by a separating axis: one of
  `separating_directions` u_j per segment (a binary each) with
  u_j . (c_2 - c_1) >= h_1(u_j) + h_2(u_j) + clearance at both ends of the segment, where
  h(u) is the footprint's support along u maximised over the yaws of the segment's sector
  (a constant per sector: linear in the sector binaries). The centres move on straight
  lines, so one axis at both ends separates every point in between. Restricting the
  directions (e.g. the second arm's hand always on its own side of the first's) keeps the
  arms from crossing over the object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from certgrasp_ros.planner.object_model import CM
from certgrasp_ros.planner.program import total

SEPARATING_DIRECTIONS = 8
STROKE_EDGES = 48  # edges of the polygon inscribed in the stroke circle: cos(pi/48) = 0.998


def rectangle(length: float, width: float) -> tuple[tuple[float, float], ...]:
    """Footprint vertices of a rectangle, `length` along the closing axis, `width` across."""
    hl, hw = 0.5 * length, 0.5 * width
    return ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))


def _unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


def _normal(angle: float) -> np.ndarray:
    return np.array([-math.sin(angle), math.cos(angle)])


@dataclass(frozen=True, eq=False)
class Gripper:
    fingers: tuple[int, int]  # planner finger indices (a, b): direction a -> b is the yaw
    yaw_candidates: tuple[float, ...]  # rad, goal frame: the centres of the yaw sectors
    opening: tuple[float, float]  # m, range of |p_b - p_a|
    reach_A: np.ndarray  # (m, 2), goal frame, metres
    reach_b: np.ndarray  # (m,)
    name: str = "gripper"
    footprint: tuple[tuple[float, float], ...] = ()  # m, polygon in the tool frame
    yaw_half_width: float = 0.0  # rad: how far the yaw may turn from its sector centre

    def sector_rows(self, k: int) -> list[tuple[np.ndarray, float]]:
        """Rows (r, lb) with r . d >= lb (m) that put d in yaw sector k, at least the least
        opening long along the sector's centre."""
        phi, w = self.yaw_candidates[k], self.yaw_half_width
        return [(_unit(phi), self.opening[0]), (_normal(phi - w), 0.0), (-_normal(phi + w), 0.0)]

    def stroke_rows(self) -> list[tuple[np.ndarray, float]]:
        """Rows (r, ub) with r . d <= ub (m) keeping |d| within the stroke."""
        ub = self.opening[1] * math.cos(math.pi / STROKE_EDGES)
        return [(_unit(2 * math.pi * j / STROKE_EDGES), ub) for j in range(STROKE_EDGES)]

    def support(self, direction: float, k: int) -> float:
        """Largest extent (m) of the footprint along the unit vector at `direction`, over
        every yaw of sector k."""
        lo = self.yaw_candidates[k] - self.yaw_half_width
        hi = self.yaw_candidates[k] + self.yaw_half_width
        best = 0.0 if not self.footprint else -math.inf
        for x, y in self.footprint:
            r = math.hypot(x, y)
            # cos(alpha + psi - direction) over psi in [lo, hi]: its peak if inside, else an end
            a = math.atan2(y, x) - direction
            peak = math.remainder(-a - lo, 2 * math.pi) % (2 * math.pi) <= hi - lo
            best = max(best, r if peak else r * max(math.cos(a + lo), math.cos(a + hi)))
        return best


def sector_of(g: Gripper, d: np.ndarray, tol: float = 1e-9) -> int | None:
    """Index of a yaw sector that holds jaw vector d (m), or None."""
    for k in range(len(g.yaw_candidates)):
        if all(float(r @ d) >= lb - tol for r, lb in g.sector_rows(k)):
            return k
    return None


@dataclass(frozen=True, eq=False)
class GripperConstraints:
    grippers: tuple[Gripper, ...]
    hand_clearance: float = 0.0  # m, between the two grippers' footprints
    # rad, goal frame: axes u along which c_2 - c_1 may separate the hands
    directions: tuple[float, ...] = field(
        default_factory=lambda: tuple(
            2 * math.pi * k / SEPARATING_DIRECTIONS for k in range(SEPARATING_DIRECTIONS)
        )
    )


def separating_directions(gc: GripperConstraints) -> list[float]:
    """The candidate separating axes (rad, goal frame)."""
    return list(gc.directions)


def hands_apart(gc: GripperConstraints) -> bool:
    """Whether the two-hand separation applies (two grippers with a footprint)."""
    return len(gc.grippers) == 2 and (
        gc.hand_clearance > 0 or any(len(g.footprint) > 0 for g in gc.grippers)
    )


def required_separation(
    gc: GripperConstraints, direction: float, sectors: tuple[int, int]
) -> float:
    """Least u . (c_2 - c_1) (m) along `direction` that keeps the footprints, at any yaws of
    these sectors, `hand_clearance` apart."""
    g1, g2 = gc.grippers
    return g1.support(direction, sectors[0]) + g2.support(direction, sectors[1]) + gc.hand_clearance


def check_gripper_constraints(gc: GripperConstraints, fingers: int) -> None:
    """Plain-language checks of the data against the number of planner fingers."""
    from certgrasp_ros.errors import InputError

    used: set[int] = set()
    for g in gc.grippers:
        if len(g.fingers) != 2 or any(not 0 <= f < fingers for f in g.fingers):
            raise InputError(
                f"gripper '{g.name}': fingers {g.fingers} are not two of the "
                f"{fingers} planner fingers"
            )
        if used & set(g.fingers):
            raise InputError(f"gripper '{g.name}': finger used by two grippers")
        used |= set(g.fingers)
        if not g.yaw_candidates:
            raise InputError(f"gripper '{g.name}': no yaw candidates")
        if not 0.0 <= g.yaw_half_width < math.pi / 2:
            raise InputError(f"gripper '{g.name}': yaw half-width must be in [0, 90) deg")
        if not (0.0 <= g.opening[0] < g.opening[1]):
            raise InputError(f"gripper '{g.name}': opening {g.opening} must be 0 <= lo < hi (m)")
        if np.asarray(g.reach_A).shape != (len(g.reach_b), 2):
            raise InputError(f"gripper '{g.name}': reach_A must be (m, 2) with m = len(reach_b)")
        if any(len(v) != 2 or not all(math.isfinite(c) for c in v) for v in g.footprint):
            raise InputError(f"gripper '{g.name}': footprint must be finite (x, y) vertices (m)")
    if gc.hand_clearance < 0:
        raise InputError(f"hand clearance {gc.hand_clearance} must be >= 0 (m)")
    if hands_apart(gc) and not gc.directions:
        raise InputError("no separating directions for the two hands")


def near_sectors(
    gc: GripperConstraints, final: tuple[int, ...], reach: int = 1
) -> GripperConstraints:
    """`gc` with each gripper's sectors cut to those within `reach` sectors of its sector at
    the final grasp: the yaw then stays within (reach + 1/2) sector widths of the final one
    over the whole plan, and the MIP has a third of the sector binaries."""
    from dataclasses import replace

    grippers = []
    for g, k in zip(gc.grippers, final, strict=True):
        m = len(g.yaw_candidates)
        keep = sorted({(k + j) % m for j in range(-reach, reach + 1)})
        grippers.append(replace(g, yaw_candidates=tuple(g.yaw_candidates[j] for j in keep)))
    return replace(gc, grippers=tuple(grippers))


def _segments(steps: int) -> list[tuple[int, int]]:
    """Waypoint pairs that share one yaw sector and one separating axis."""
    return [(t, t + 1) for t in range(steps - 1)] or [(0, 0)]


def add_gripper_constraints(model, gc: GripperConstraints) -> None:
    """Add the robot's constraint groups to a built MIQP1 (`model.Miqp1`)."""
    prog = model.program
    n = model.p[0].cols
    check_gripper_constraints(gc, n)
    big = 2.0 * model.om.box_radius * 2.0
    segments = _segments(len(model.p))
    centres, sectors = [], []
    for gi, g in enumerate(gc.grippers):
        a, b = g.fingers
        jaws = [pt.col(b) - pt.col(a) for pt in model.p]
        chosen = []
        for s, ends in enumerate(segments):
            sector = prog.binary(f"robot.yaw_sector[{gi},{s}]", len(g.yaw_candidates))
            prog.add_eq(
                "robot.one_sector", total([sector[k, 0] for k in range(len(g.yaw_candidates))]), 1.0
            )
            for k in range(len(g.yaw_candidates)):
                off = big * (1 - sector[k, 0])
                for r, lb in g.sector_rows(k):
                    for t in sorted(set(ends)):
                        prog.add_le("robot.yaw_sector", -(r[None, :] @ jaws[t]) - off, -lb * CM)
            chosen.append(sector)
        sectors.append(chosen)
        reach_a = np.asarray(g.reach_A, float)
        reach_b = np.asarray(g.reach_b, float) * CM
        centre_t = []
        for pt, d in zip(model.p, jaws, strict=True):
            for r, ub in g.stroke_rows():
                prog.add_le("robot.stroke", r[None, :] @ d, ub * CM)
            centre = 0.5 * (pt.col(a) + pt.col(b))
            prog.add_le("robot.reach", reach_a @ centre, reach_b)
            centre_t.append(centre)
        centres.append(centre_t)
    if hands_apart(gc):
        _add_hands_apart(prog, gc, centres, sectors, segments, big)


def _add_hands_apart(prog, gc: GripperConstraints, centres, sectors, segments, big: float) -> None:
    """Per segment one separating axis u_j, at both of its ends (see the module notes)."""
    g1, g2 = gc.grippers
    dirs = separating_directions(gc)
    # big-M: the required separation is at most the footprints' radii + clearance
    most = (
        sum(max((math.hypot(*v) for v in g.footprint), default=0.0) for g in gc.grippers)
        + gc.hand_clearance
    ) * CM
    for s, ends in enumerate(segments):
        axis = prog.binary(f"robot.hand_separation[{s}]", len(dirs))
        prog.add_eq("robot.one_direction", total([axis[j, 0] for j in range(len(dirs))]), 1.0)
        for j, ang in enumerate(dirs):
            u = _unit(ang)[None, :]
            need = total(
                [
                    sectors[0][s][k, 0] * (g1.support(ang, k) * CM)
                    for k in range(len(g1.yaw_candidates))
                ]
                + [
                    sectors[1][s][k, 0] * (g2.support(ang, k) * CM)
                    for k in range(len(g2.yaw_candidates))
                ]
            )
            for t in sorted(set(ends)):
                diff = centres[1][t] - centres[0][t]
                prog.add(
                    "robot.hand_distance",
                    u @ diff - need + (big + most) * (1 - axis[j, 0]),
                    lb=gc.hand_clearance * CM,
                )
