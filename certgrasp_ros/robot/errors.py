"""The errors the robot layer raises when kinematics say no."""

from __future__ import annotations


class KinematicsError(RuntimeError):
    """A plan cannot be turned into an executable joint trajectory; the message says why
    (which waypoint, which finger, by how much). IK non-convergence is reported this way,
    never hidden."""


class CollisionError(KinematicsError):
    """Two links of the robot (or a link and the table) touch at some stream point: the
    finger plan holds, the arms do not."""
