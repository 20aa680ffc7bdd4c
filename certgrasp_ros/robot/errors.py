"""The one error the robot layer raises when kinematics say no."""

from __future__ import annotations


class KinematicsError(RuntimeError):
    """A plan cannot be turned into an executable joint trajectory; the message says why
    (which waypoint, which finger, by how much). IK non-convergence is reported this way,
    never hidden."""
