"""Hand-made gripper-compatible finger plans, for tests, demos and benchmarks of the robot
layer (they are not certified grasps: the planner makes those)."""

from __future__ import annotations

import numpy as np


def squeeze_plan(
    *,
    finger_radius: float,
    steps: int = 5,
    gap: tuple[float, float] = (0.07, 0.045),
    half_opening: tuple[float, float] = (0.022, 0.018),
    rotation: float = 0.0,
    offset: tuple[float, float] = (0.0, 0.0),
) -> dict:
    """Two grippers facing each other across the goal origin and closing in.

    Fingers in cyclic (counter-clockwise) order: 0 = (-w, -g), 1 = (w, -g), 2 = (w, g),
    3 = (-w, g), with g going from gap[0] to gap[1] and w from half_opening[0] to [1] over
    `steps` waypoints; the whole pattern rotated by `rotation` and shifted by `offset`. Fingers
    (0, 1) share one closing axis (yaw = rotation), (2, 3) the other (yaw = rotation + pi).
    """
    c, s = np.cos(rotation), np.sin(rotation)
    rot = np.array([[c, -s], [s, c]])
    waypoints = []
    for t in np.linspace(0.0, 1.0, steps):
        g = (1 - t) * gap[0] + t * gap[1]
        w = (1 - t) * half_opening[0] + t * half_opening[1]
        pts = np.array([[-w, -g], [w, -g], [w, g], [-w, g]]) @ rot.T + np.asarray(offset)
        waypoints.append(pts.tolist())
    return {
        "format": "certgrasp-plan/1",
        "finger_radius": finger_radius,
        "goal": [0.0, 0.0, 0.0],
        "waypoints": waypoints,
    }


def pinwheel_plan(
    *,
    half_size: float,
    finger_radius: float,
    along: float,
    gaps: tuple[float, ...] = (0.004, 0.003, 0.002, 0.001, 0.0),
) -> dict:
    """A square of side 2 * half_size squeezed by a pinwheel of four fingers.

    Finger k touches facet k (bottom, right, top, left: counter-clockwise) `along` from the
    facet's centre, all offset the same way round, at distance gaps[t] (+ radius) from it at
    waypoint t. Consecutive fingers (0, 1) and (2, 3) sit on the two facets at one corner, on
    a 45 deg line whose direction never changes: each pair fits one parallel-jaw gripper. The
    last waypoint is a first-order form-closure grasp.
    """
    waypoints = []
    for gap in gaps:
        d = half_size + finger_radius + gap
        waypoints.append([[along, -d], [d, -along], [-along, d], [-d, along]])
    h = half_size
    square = [[-h, -h], [h, -h], [h, h], [-h, h]]
    return {
        "format": "certgrasp-plan/1",
        "object": {"name": "square", "pieces": [square]},
        "finger_radius": finger_radius,
        "goal": [0.0, 0.0, 0.0],
        "waypoints": waypoints,
    }
