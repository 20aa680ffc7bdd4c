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
- hand distance: the two centres at least `min_hand_distance` apart, linearised with a few
  separating directions (one binary per direction per waypoint): u_k . (c_2 - c_1) >= d
  implies |c_2 - c_1| >= d, so this is sufficient, never optimistic.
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


@dataclass(frozen=True, eq=False)
class GripperConstraints:
    grippers: tuple[Gripper, ...]
    min_hand_distance: float  # m, between gripper centres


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


def add_gripper_constraints(model, gc: GripperConstraints) -> None:
    """Add the robot's constraint groups to a built MIQP1 (`model.Miqp1`)."""
    prog = model.program
    n = model.p[0].cols
    check_gripper_constraints(gc, n)
    big = 2.0 * model.om.box_radius * 2.0
    centres = []
    for gi, g in enumerate(gc.grippers):
        a, b = g.fingers
        yaw = prog.binary(f"robot.yaw[{gi}]", len(g.yaw_candidates))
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
    if len(centres) == 2 and gc.min_hand_distance > 0:
        dmin = gc.min_hand_distance * CM
        for t in range(len(model.p)):
            s = prog.binary(f"robot.hand_separation[{t}]", SEPARATING_DIRECTIONS)
            prog.add_eq("robot.one_direction",
                        total([s[k, 0] for k in range(SEPARATING_DIRECTIONS)]), 1.0)
            diff = centres[1][t] - centres[0][t]
            for k in range(SEPARATING_DIRECTIONS):
                ang = 2 * math.pi * k / SEPARATING_DIRECTIONS
                u = np.array([[math.cos(ang), math.sin(ang)]])
                prog.add("robot.hand_distance", u @ diff + big * (1 - s[k, 0]), lb=dmin)
