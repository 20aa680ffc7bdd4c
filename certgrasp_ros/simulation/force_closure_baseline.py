"""The paper's naive baseline: reach a force-closure grasp by straight perpendicular approaches.

"We design this naive motion by searching for a force closure grasp and approaching each
contact with a trajectory perpendicularly to the goal facet, starting all fingers with the
same separation" (certified-grasping §7). The grasp used here is the certified plan's own
final contact set (so both strategies end at identical finger positions and the comparison
isolates the reaching motion), and each finger starts at the same distance along its contact
normal, moving in with as many waypoints as the certified plan.
"""

from __future__ import annotations

import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.simulation.contact_geometry import object_distance, pack_pieces


def contact_normals(pieces: list, finger_radius: float, fingers: np.ndarray) -> np.ndarray:
    """Outward object normal at the point nearest to each finger centre (object at goal)."""
    packed = pack_pieces(pieces)
    d, normal = object_distance(packed, np.asarray(fingers, dtype=float))
    far = np.abs(d - finger_radius) > max(0.25 * finger_radius, 1e-3)
    if np.any(far):
        i = int(np.argmax(far))
        raise InputError(
            f"final finger {i + 1} is {(d[i] - finger_radius) * 1e3:.2f} mm from contact; "
            "the baseline needs the plan's final waypoint to be a grasp"
        )
    return normal


def force_closure_baseline(
    pieces: list,
    finger_radius: float,
    waypoints: object,
    *,
    separation: float | None = None,
) -> np.ndarray:
    """Naive waypoints (N_T, N, 2): each finger moves straight along its contact normal.

    separation: start distance of every finger from its final contact (metres); default is
    the certified plan's mean finger travel, so both strategies sweep comparable distances.
    """
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 3 or wp.shape[2] != 2 or wp.shape[0] < 2:
        raise InputError("baseline needs waypoints of shape (time steps >= 2, fingers, 2)")
    final = wp[-1]
    normals = contact_normals(pieces, finger_radius, final)
    if separation is None:
        separation = float(np.mean(np.linalg.norm(wp[0] - wp[-1], axis=1)))
    if not separation > 0:
        raise InputError("baseline start separation must be positive")
    fractions = np.linspace(1.0, 0.0, wp.shape[0])
    return final[None] + fractions[:, None, None] * separation * normals[None]
