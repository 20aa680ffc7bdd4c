"""Writes the hand-made plan files in this folder (run once; the JSONs are committed).

Each plan is drawn by hand from elementary geometry, not by the planner, so the verifier's
tests do not depend on the planner. The expected verdicts are in test_verifier_cases.py.
    .venv/bin/python test/data/plans/make_plans.py
"""

from pathlib import Path

import numpy as np

from certgrasp_ros.plan_file import PLAN_FORMAT, save_plan

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parents[2] / "config"
SQUARE = [[-0.05, -0.05], [0.05, -0.05], [0.05, 0.05], [-0.05, 0.05]]  # 10 cm square
T_STEM = [[-0.0165, -0.0750693], [0.0165, -0.0750693], [0.0165, 0.0074307], [-0.0165, 0.0074307]]
T_BAR = [[-0.0515, 0.0074307], [0.0515, 0.0074307], [0.0515, 0.0429307], [-0.0515, 0.0429307]]
N_T = 5


def approach(contacts, normals, gap, n_t=N_T):
    """Fingers move straight in along the contact normals from `gap` away to contact."""
    c, n = np.asarray(contacts, float), np.asarray(normals, float)
    return [(c + n * gap * (1.0 - s)).tolist() for s in np.linspace(0.0, 1.0, n_t)]


def square_pinwheel(gap, r=0.0, d=0.015):
    """One finger per edge, offset by d so that the normals are not concurrent; the pattern
    is symmetric under a half turn and the diagonal mirror (first-order form closure)."""
    h = 0.05 + r
    contacts = [[h, d], [d, h], [-h, -d], [-d, -h]]
    normals = [[1, 0], [0, 1], [-1, 0], [0, -1]]
    return approach(contacts, normals, gap)


def square_midpoints(gap, r=0.0):
    h = 0.05 + r
    return approach([[h, 0], [0, h], [-h, 0], [0, -h]], [[1, 0], [0, 1], [-1, 0], [0, -1]], gap)


def t_grasp(gap, r=0.004):
    """Stem right/left faces, bar top, underside of the right wing (form closure)."""
    contacts = [
        [0.0165 + r, -0.03],
        [-0.0165 - r, -0.01],
        [0.0, 0.0429307 + r],
        [0.035, 0.0074307 - r],
    ]
    normals = [[1, 0], [-1, 0], [0, 1], [0, -1]]
    return approach(contacts, normals, gap)


def plan(name, pieces, radius, waypoints, description):
    return {
        "format": PLAN_FORMAT,
        "description": description,
        "object": {"name": name, "pieces": pieces},
        "finger_radius": radius,
        "goal": [0.0, 0.0, 0.0],
        "waypoints": waypoints,
    }


def main():
    sq = [SQUARE]
    cases = {
        "square_pinwheel.json": plan(
            "square",
            sq,
            0.0,
            square_pinwheel(0.01),
            "pinwheel form-closure grasp approached from 1 cm",
        ),
        "square_pinwheel_far.json": plan(
            "square",
            sq,
            0.0,
            square_pinwheel(0.03),
            "same fingers 2 cm further out: the square escapes",
        ),
        "square_midpoints.json": plan(
            "square",
            sq,
            0.0,
            square_midpoints(0.01),
            "edge midpoints: immobilised, not first-order closed",
        ),
        "square_pinwheel_radius.json": plan(
            "square", sq, 0.004, square_pinwheel(0.01, r=0.004), "pinwheel with 4 mm finger radius"
        ),
        "t_grasp.json": plan(
            "T", [T_STEM, T_BAR], 0.004, t_grasp(0.01), "T object, 4 fingers, form closure"
        ),
    }
    pen = square_pinwheel(0.01)
    pen[-1][0] = [0.049, 0.015]  # finger 1 ends 1 mm inside the right edge
    cases["square_penetrating.json"] = plan(
        "square", sq, 0.0, pen, "finger 1 ends inside the object"
    )
    opens = square_pinwheel(0.01)
    opens[2][1] = [0.015, 0.12]  # finger 2 leaves at t = 3 and comes back
    cases["square_cage_opens.json"] = plan(
        "square", sq, 0.0, opens, "finger 2 backs off mid-way: the cage opens"
    )
    two = approach([[0.05, 0.0], [-0.05, 0.0]], [[1, 0], [-1, 0]], 0.01)
    cases["square_two_fingers.json"] = plan(
        "square", sq, 0.0, two, "two fingers squeeze opposite edges"
    )
    for fname, p in cases.items():
        save_plan(p, HERE / fname)
    example = dict(
        cases["t_grasp.json"],
        description=(
            "Shipped example: a hand-made certified grasp of the paper's T with 4 disc fingers"
        ),
    )
    save_plan(example, CONFIG / "example_plan.json")


if __name__ == "__main__":
    main()
