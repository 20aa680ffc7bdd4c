"""Area, centroid and radius of gyration of an object given as convex pieces.

The simulator needs them for the table: a uniform support pressure puts the centre of
friction at the area centroid, and the radius of gyration is the length that weighs
rotation against translation in the table's dissipation (docs/simulation.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certgrasp_ros.errors import InputError


@dataclass(frozen=True)
class MassProperties:
    """Area, centroid (object frame) and radius of gyration of the union of the pieces."""

    area: float
    centroid: np.ndarray
    radius_of_gyration: float


def mass_properties(pieces: list) -> MassProperties:
    """Uniform-density area moments of non-overlapping convex pieces (a decomposition)."""
    area, first, second = 0.0, np.zeros(2), 0.0
    for piece in pieces:
        v = np.asarray(piece, dtype=float)
        w = np.roll(v, -1, axis=0)
        cross = v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]
        a = cross.sum() / 2.0
        sign = 1.0 if a >= 0 else -1.0
        area += abs(a)
        first += (
            sign
            * np.array([((v[:, 0] + w[:, 0]) * cross).sum(), ((v[:, 1] + w[:, 1]) * cross).sum()])
            / 6.0
        )
        second += (
            sign
            * (
                (cross * (v[:, 0] ** 2 + v[:, 0] * w[:, 0] + w[:, 0] ** 2)).sum()
                + (cross * (v[:, 1] ** 2 + v[:, 1] * w[:, 1] + w[:, 1] ** 2)).sum()
            )
            / 12.0
        )
    if area <= 0:
        raise InputError("object has zero area")
    centroid = first / area
    polar = second - area * float(centroid @ centroid)  # about the centroid
    return MassProperties(area, centroid, float(np.sqrt(max(polar, 0.0) / area)))
