"""Joint position and velocity limits, read from the robot's URDF (the single source of truth).

The executor checks every streamed reference against these before it is sent; a real
controller would otherwise clip or fault, and an open-loop stream must never rely on that.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from certgrasp_ros.errors import InputError


@dataclass(frozen=True)
class JointLimit:
    lower: float  # rad or m
    upper: float  # rad or m
    velocity: float  # rad/s or m/s (inf: unlimited)


@dataclass(frozen=True)
class JointLimits:
    """Limits per joint name (only actuated joints: revolute, prismatic, continuous)."""

    by_name: Mapping[str, JointLimit]

    def names(self) -> list[str]:
        return list(self.by_name)

    def arrays(self, joint_names: Sequence[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lower, upper, velocity) arrays in the order of `joint_names`."""
        missing = [n for n in joint_names if n not in self.by_name]
        if missing:
            raise InputError(f"joint '{missing[0]}' has no limits in the robot description")
        lim = [self.by_name[n] for n in joint_names]
        return (
            np.array([x.lower for x in lim]),
            np.array([x.upper for x in lim]),
            np.array([x.velocity for x in lim]),
        )


def limits_from_urdf(path: str | Path) -> JointLimits:
    """Parse `<joint><limit lower upper velocity/>` of every actuated joint of a URDF file."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"robot description {path} does not exist")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputError(f"robot description {path} is not valid XML: {exc}") from None
    limits: dict[str, JointLimit] = {}
    for joint in root.iter("joint"):
        kind = joint.get("type")
        if kind not in ("revolute", "prismatic", "continuous"):
            continue
        name = joint.get("name", "")
        lim = joint.find("limit")
        if kind == "continuous":
            lower, upper = -math.inf, math.inf
        else:
            if lim is None:
                raise InputError(f"joint '{name}' in {path} has no <limit>")
            lower, upper = float(lim.get("lower", "0")), float(lim.get("upper", "0"))
        velocity = float(lim.get("velocity", "inf")) if lim is not None else math.inf
        limits[name] = JointLimit(lower, upper, velocity if velocity > 0 else math.inf)
    if not limits:
        raise InputError(f"robot description {path} has no actuated joints")
    return JointLimits(limits)
