"""Robot constraint groups inside MIQP1, checked with hand-made finger positions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from certgrasp_ros.planner import model as M
from certgrasp_ros.planner.gripper_constraints import (
    Gripper,
    GripperConstraints,
    add_gripper_constraints,
    rectangle,
    sector_of,
)
from certgrasp_ros.planner.object_model import ObjectModel
from certgrasp_ros.planner.program import LinearProgram
from certgrasp_ros.planner.schedule import make_schedule

CENTRES = tuple(math.pi / 4 * k for k in range(8))  # sector k: 45 k deg +- 22.5 deg


def _model(steps: int = 3):
    prog = LinearProgram()
    p = [prog.variable(f"p[{t}]", (2, 4)) for t in range(steps)]
    om = ObjectModel("box", 0.004, [], [], [], (-10.0, -10.0, 10.0, 10.0), np.zeros((0, 0)))
    return M.Miqp1(prog, p, make_schedule(0.2, steps), om, None)


def _constraints(half_width: float = math.pi / 8):
    box_a, box_b = np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]]), np.full(4, 0.08)
    # footprints 2 x 1 cm (long side along the closing axis), 0.5 cm apart at least
    right = Gripper(
        (0, 1), CENTRES, (0.02, 0.06), box_a, box_b, "right", rectangle(0.02, 0.01), half_width
    )
    left = Gripper(
        (2, 3), CENTRES, (0.02, 0.06), box_a, box_b, "left", rectangle(0.02, 0.01), half_width
    )
    return GripperConstraints((right, left), hand_clearance=0.005)


def _values(model, fingers, sectors=(0, 2), direction=0):
    """Finger positions (one array for every waypoint, or one per waypoint), the yaw sector
    per hand (the same on every segment) and the separating direction of every segment."""
    fingers = np.asarray(fingers, float)
    per_t = fingers if fingers.ndim == 3 else [fingers] * len(model.p)
    values = {f"p[{t}]": f.T for t, f in enumerate(per_t)}
    for s in range(max(1, len(model.p) - 1)):
        values[f"robot.yaw_sector[0,{s}]"] = np.eye(8)[sectors[0]]
        values[f"robot.yaw_sector[1,{s}]"] = np.eye(8)[sectors[1]]
        values[f"robot.hand_separation[{s}]"] = np.eye(8)[direction]  # 0: left is +x of right
    return values


def _rejected_for_every_choice(model, fingers, group: str, hand_sectors=None) -> bool:
    """`group` is violated whatever the binaries: no sector / direction choice saves it."""
    choices = hand_sectors or [(a, b) for a in range(8) for b in range(8)]
    return all(
        group in model.program.violations(_values(model, fingers, s, d))
        for s in choices
        for d in range(8)
    )


def test_fingers_in_their_sectors_within_reach_satisfy_every_group():
    model = _model()
    add_gripper_constraints(model, _constraints())
    fingers = np.array([[-4.0, 0.0], [0.0, 0.0], [3.0, -2.0], [3.0, 2.0]])  # cm
    assert model.program.violations(_values(model, fingers)) == {}


def test_a_gripper_turning_45_degrees_between_waypoints_is_accepted():
    """The wrist turns: the jaw vector goes from -22.5 to +22.5 deg within one segment."""
    model = _model(steps=2)
    add_gripper_constraints(model, _constraints())
    d = [4.0 * np.array([math.cos(a), math.sin(a)]) for a in (-math.pi / 8, math.pi / 8)]
    left = [[3.0, -2.0], [3.0, 2.0]]
    turn = np.array(
        [
            [[-4.0, 0.0], (np.array([-4.0, 0.0]) + d[0]).tolist()] + left,
            [[-4.0, 0.0], (np.array([-4.0, 0.0]) + d[1]).tolist()] + left,
        ]
    )
    assert model.program.violations(_values(model, turn, sectors=(0, 2))) == {}
    # a fixed closing axis (half-width 0) refuses the same motion in every sector
    fixed = _model(steps=2)
    add_gripper_constraints(fixed, _constraints(half_width=0.0))
    assert _rejected_for_every_choice(fixed, turn, "robot.yaw_sector", [(a, 2) for a in range(8)])


def test_crossing_fingers_too_wide_jaws_and_far_hands_are_rejected():
    model = _model(steps=2)
    add_gripper_constraints(model, _constraints())
    left = [[3.0, -2.0], [3.0, 2.0]]
    # finger 1 passes through finger 0: the jaw vector flips from +x to -x on the segment
    crossing = np.array([[[-4.0, 0.0], [0.0, 0.0]] + left, [[-4.0, 0.0], [-8.0, 0.0]] + left])
    assert _rejected_for_every_choice(
        model, crossing, "robot.yaw_sector", [(a, 2) for a in range(8)]
    )
    too_wide = np.array([[-7.0, 0.0], [0.0, 0.0]] + left)  # 7 cm: above the 6 cm stroke
    assert "robot.stroke" in model.program.violations(_values(model, too_wide))
    too_wide_diagonal = np.array([[-4.0, -4.0], [0.5, 0.5]] + left)  # 6.4 cm at 45 deg
    assert "robot.stroke" in model.program.violations(_values(model, too_wide_diagonal, (1, 2)))
    close_hands = np.array([[-4.0, 0.0], [0.0, 0.0], [-1.0, -2.0], [-1.0, 2.0]])
    assert "robot.hand_distance" in model.program.violations(_values(model, close_hands))
    out_of_reach = np.array([[4.0, 9.0], [8.0, 9.0], [3.0, -2.0], [3.0, 2.0]])
    assert "robot.reach" in model.program.violations(_values(model, out_of_reach))


def test_hands_side_by_side_need_only_their_footprints_apart():
    """Two hands closing along y, centres 1.6 cm apart in x: footprints 1 cm wide with 0.5 cm
    between them fit at exactly that yaw (half-width 0); 1.2 cm does not."""
    model = _model()
    add_gripper_constraints(model, _constraints(half_width=0.0))
    side = np.array([[0.0, -2.0], [0.0, 2.0], [1.6, -2.0], [1.6, 2.0]])
    assert model.program.violations(_values(model, side, sectors=(2, 2))) == {}
    close = side + np.array([[0, 0], [0, 0], [-0.4, 0], [-0.4, 0]])
    assert _rejected_for_every_choice(model, close, "robot.hand_distance", [(2, 2)])


def test_a_wider_yaw_sector_asks_for_the_footprint_at_every_yaw_it_allows():
    """The same side-by-side hands within +-22.5 deg sectors: the 2 x 1 cm footprint turned by
    22.5 deg reaches 0.5 cos 22.5 + 1 sin 22.5 = 0.85 cm along x, so 1.6 cm is too close and
    2.3 cm is enough."""
    model = _model()
    add_gripper_constraints(model, _constraints())
    side = np.array([[0.0, -2.0], [0.0, 2.0], [1.6, -2.0], [1.6, 2.0]])
    assert _rejected_for_every_choice(model, side, "robot.hand_distance", [(2, 2)])
    apart = side + np.array([[0, 0], [0, 0], [0.7, 0], [0.7, 0]])
    assert model.program.violations(_values(model, apart, sectors=(2, 2))) == {}


def test_one_separating_axis_holds_along_each_segment():
    """Hands that swap sides between two waypoints pass through each other on the way:
    apart at both waypoints, but no single axis separates both, so no direction works."""
    model = _model(steps=2)
    add_gripper_constraints(model, _constraints())
    right = [[-1.0, -2.0], [-1.0, 2.0]]
    swap = np.array([right + [[4.0, -2.0], [4.0, 2.0]], right + [[-6.0, -2.0], [-6.0, 2.0]]])
    assert _rejected_for_every_choice(model, swap, "robot.hand_distance", [(2, 2)])
    stay = np.array([right + [[4.0, -2.0], [4.0, 2.0]], right + [[4.0, 1.0], [4.0, 5.0]]])
    assert model.program.violations(_values(model, stay, sectors=(2, 2))) == {}


def test_restricted_directions_keep_each_hand_on_its_side():
    """With only 'left hand to the left (+y)' allowed, hands swapped in y are refused."""
    from dataclasses import replace

    model = _model()
    gc = replace(_constraints(), directions=(math.pi / 4, math.pi / 2, 3 * math.pi / 4))
    add_gripper_constraints(model, gc)
    left_of_right = np.array([[-2.0, -3.0], [2.0, -3.0], [-2.0, 3.0], [2.0, 3.0]])
    good = _values(model, left_of_right, sectors=(0, 0))
    for s in range(2):
        good[f"robot.hand_separation[{s}]"] = np.eye(3)[1]
    assert model.program.violations(good) == {}
    swapped = left_of_right[[2, 3, 0, 1]]
    for d in range(3):
        bad = _values(model, swapped, sectors=(0, 0))
        for s in range(2):
            bad[f"robot.hand_separation[{s}]"] = np.eye(3)[d]
        assert "robot.hand_distance" in model.program.violations(bad)


@pytest.mark.parametrize("half_width", [0.0, math.pi / 8, math.pi / 3])
def test_sector_support_bounds_the_footprint_at_every_yaw(half_width):
    rng = np.random.default_rng(4)
    poly = tuple(map(tuple, rng.uniform(-0.05, 0.05, (7, 2))))
    g = Gripper((0, 1), CENTRES, (0.01, 0.06), np.zeros((0, 2)), np.zeros(0), "g", poly, half_width)
    x, y = np.array(poly).T  # the polygon's vertices, against a column of yaws below
    for k in range(8):
        for direction in rng.uniform(-math.pi, math.pi, 20):
            yaws = np.linspace(CENTRES[k] - half_width, CENTRES[k] + half_width, 721)
            cos, sin = np.cos(yaws)[:, None], np.sin(yaws)[:, None]
            dense = np.max(
                (x * cos - y * sin) * math.cos(direction)
                + (x * sin + y * cos) * math.sin(direction)
            )
            assert g.support(direction, k) >= dense - 1e-12
            assert g.support(direction, k) <= dense + 1e-4


def test_sector_of_finds_the_sector_of_a_jaw_vector():
    g = _constraints().grippers[0]
    assert sector_of(g, np.array([0.04, 0.0])) == 0
    assert sector_of(g, np.array([0.0, 0.04])) == 2
    assert sector_of(g, np.array([0.005, 0.0])) is None  # shorter than the least opening
