"""Robot kinematics inside MIQP1: parallel-jaw grippers holding pairs of point fingers.

The robot package turns a robot configuration into this planar data
(`certgrasp_ros.robot.planning_constraints.gripper_constraints(cfg)`); the planner adds, at
every waypoint:
- closing axis: a gripper's two fingers lie on a line of direction u(psi) = (cos psi,
  sin psi), psi chosen by binaries from `yaw_candidates` once per plan (the hand does not
  turn while the fingers close): n(psi) . (p_b - p_a) = 0;
- opening: u(psi) . (p_b - p_a) within `opening` (m; also orders the jaws);
- reach: the gripper centre c = (p_a + p_b) / 2 satisfies reach_A c <= reach_b (goal frame,
  m; a convex inner approximation of the arm's reach with vertical fingers);
- hands apart: each gripper's footprint (a rectangle around its centre, `length` along the
  closing axis, `width` across) keeps `hand_clearance` from the other's, by a separating
  axis: one of a few fixed directions u_k per segment (a binary each) with
  u_k . (c_2 - c_1) >= h_1(u_k) + h_2(u_k) + clearance at both ends of the segment, where
  h(u) = length/2 |u . e(psi)| + width/2 |u . n(psi)| is the footprint's support at the
  chosen yaw (linear: the yaw is a binary choice among constants). Sufficient, never
  optimistic; exact for yaws on the directions' grid (rectangles' edge normals are then
  among the u_k). Holding along the whole segment matters: the centres move on straight
  lines, so one axis at both ends separates every point in between. Why not a distance
  between centres: a disc around a 66 x 35 mm gripper asks 80 mm between centres, also
  for two hands side by side that need 40 mm, and on 10 cm objects that was what made most
  robot plans infeasible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from certgrasp_ros.planner.object_model import CM
from certgrasp_ros.planner.program import total

SEPARATING_DIRECTIONS = 8


@dataclass(frozen=True, eq=False)
class Gripper:
    fingers: tuple[int, int]  # planner finger indices (a, b): direction a -> b is the yaw
    yaw_candidates: tuple[float, ...]  # rad, goal frame
    opening: tuple[float, float]  # m, range of u(psi) . (p_b - p_a)
    reach_A: np.ndarray  # (m, 2), goal frame, metres
    reach_b: np.ndarray  # (m,)
    name: str = "gripper"
    footprint: tuple[float, float] = (0.0, 0.0)  # m, (along the closing axis, across)

    def support(self, direction: float, psi: float) -> float:
        """Extent (m) of the footprint at yaw psi along the unit vector at `direction`."""
        length, width = self.footprint
        return (0.5 * length * abs(math.cos(direction - psi))
                + 0.5 * width * abs(math.sin(direction - psi)))


@dataclass(frozen=True, eq=False)
class GripperConstraints:
    grippers: tuple[Gripper, ...]
    hand_clearance: float = 0.0  # m, between the two grippers' footprints


def separating_directions() -> list[float]:
    """The fixed candidate separating axes (rad, goal frame)."""
    return [2 * math.pi * k / SEPARATING_DIRECTIONS for k in range(SEPARATING_DIRECTIONS)]


def hands_apart(gc: GripperConstraints) -> bool:
    """Whether the two-hand separation applies (two grippers with a footprint)."""
    return len(gc.grippers) == 2 and (
        gc.hand_clearance > 0 or any(max(g.footprint) > 0 for g in gc.grippers))


def required_separation(gc: GripperConstraints, direction: float,
                        yaws: tuple[float, float]) -> float:
    """Least u . (c_2 - c_1) (m) along `direction` that keeps the footprints at these yaws
    `hand_clearance` apart."""
    g1, g2 = gc.grippers
    return g1.support(direction, yaws[0]) + g2.support(direction, yaws[1]) + gc.hand_clearance


def check_gripper_constraints(gc: GripperConstraints, fingers: int) -> None:
    """Plain-language checks of the data against the number of planner fingers."""
    from certgrasp_ros.errors import InputError

    used: set[int] = set()
    for g in gc.grippers:
        if len(g.fingers) != 2 or any(not 0 <= f < fingers for f in g.fingers):
            raise InputError(f"gripper '{g.name}': fingers {g.fingers} are not two of the "
                             f"{fingers} planner fingers")
        if used & set(g.fingers):
            raise InputError(f"gripper '{g.name}': finger used by two grippers")
        used |= set(g.fingers)
        if not g.yaw_candidates:
            raise InputError(f"gripper '{g.name}': no yaw candidates")
        if not (0.0 <= g.opening[0] < g.opening[1]):
            raise InputError(f"gripper '{g.name}': opening {g.opening} must be 0 <= lo < hi (m)")
        if np.asarray(g.reach_A).shape != (len(g.reach_b), 2):
            raise InputError(f"gripper '{g.name}': reach_A must be (m, 2) with m = len(reach_b)")
        if len(g.footprint) != 2 or min(g.footprint) < 0:
            raise InputError(f"gripper '{g.name}': footprint {g.footprint} must be two lengths "
                             ">= 0 (m)")
    if gc.hand_clearance < 0:
        raise InputError(f"hand clearance {gc.hand_clearance} must be >= 0 (m)")


def add_gripper_constraints(model, gc: GripperConstraints) -> None:
    """Add the robot's constraint groups to a built MIQP1 (`model.Miqp1`)."""
    prog = model.program
    n = model.p[0].cols
    check_gripper_constraints(gc, n)
    big = 2.0 * model.om.box_radius * 2.0
    centres, yaws = [], []
    for gi, g in enumerate(gc.grippers):
        a, b = g.fingers
        yaw = prog.binary(f"robot.yaw[{gi}]", len(g.yaw_candidates))
        yaws.append(yaw)
        prog.add_eq("robot.one_yaw", total([yaw[k, 0] for k in range(len(g.yaw_candidates))]),
                    1.0)
        lo, hi = g.opening[0] * CM, g.opening[1] * CM
        reach_a = np.asarray(g.reach_A, float)
        reach_b = np.asarray(g.reach_b, float) * CM
        centre_t = []
        for pt in model.p:
            d = pt.col(b) - pt.col(a)
            for k, psi in enumerate(g.yaw_candidates):
                u = np.array([[math.cos(psi), math.sin(psi)]])
                nrm = np.array([[-math.sin(psi), math.cos(psi)]])
                off = big * (1 - yaw[k, 0])
                prog.add_le("robot.closing_axis", nrm @ d - off, 0.0)
                prog.add_le("robot.closing_axis", -(nrm @ d) - off, 0.0)
                prog.add_le("robot.opening", u @ d - off, hi)
                prog.add_le("robot.opening", -(u @ d) - off, -lo)
            centre = 0.5 * (pt.col(a) + pt.col(b))
            prog.add_le("robot.reach", reach_a @ centre, reach_b)
            centre_t.append(centre)
        centres.append(centre_t)
    if hands_apart(gc):
        _add_hands_apart(prog, gc, centres, yaws, big)


def _add_hands_apart(prog, gc: GripperConstraints, centres, yaws, big: float) -> None:
    """Per segment one separating axis u_k, at both of its ends (see the module notes)."""
    g1, g2 = gc.grippers
    dirs = separating_directions()
    # big-M: the required separation is at most the footprints' half-diagonals + clearance
    most = (sum(0.5 * math.hypot(*g.footprint) for g in gc.grippers) + gc.hand_clearance) * CM
    for k in range(len(centres[0]) - 1):
        s = prog.binary(f"robot.hand_separation[{k}]", len(dirs))
        prog.add_eq("robot.one_direction", total([s[d, 0] for d in range(len(dirs))]), 1.0)
        for d, ang in enumerate(dirs):
            u = np.array([[math.cos(ang), math.sin(ang)]])
            need = total([yaws[0][j, 0] * (g1.support(ang, psi) * CM)
                          for j, psi in enumerate(g1.yaw_candidates)]
                         + [yaws[1][j, 0] * (g2.support(ang, psi) * CM)
                            for j, psi in enumerate(g2.yaw_candidates)])
            for t in (k, k + 1):
                diff = centres[1][t] - centres[0][t]
                prog.add("robot.hand_distance",
                         u @ diff - need + (big + most) * (1 - s[d, 0]),
                         lb=gc.hand_clearance * CM)
