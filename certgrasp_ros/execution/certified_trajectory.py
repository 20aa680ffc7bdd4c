"""Which trajectory a certificate certified, and whether the one about to run is that one.

The certificate travels on its own latched topic, next to the trajectory; a matching stamp
says only that the planner sent them together. So the verifier names the trajectory it
checked by a digest (sha256 of a canonical serialisation), and the executor recomputes the
digest of the trajectory it received and refuses to stream any other. Times enter the
digest as integer nanoseconds, the resolution of `builtin_interfaces/Duration`, so that a
trajectory digests the same from the plan file (float seconds) and from the message.

The verifier also records the stream rate its forward-kinematics check sampled at; a stream
at a rate whose samples are not among those (the certified rate must be an integer multiple
of the stream rate) would send references nobody checked, and is refused too.
"""

from __future__ import annotations

import hashlib
import math
import struct
from collections.abc import Mapping

import numpy as np

from certgrasp_ros.execution.trajectory import JointTrajectory

DIGEST_FORMAT = "certgrasp-joint-trajectory/1"  # what `trajectory_digest` serialises
# Keys of the certificate as the planner publishes it (ros_messages.certificate_msg flattens
# the plan's certificate dict into dotted key/values).
DIGEST_KEY = "certificate.trajectory.sha256"
RATE_KEY = "certificate.trajectory.rate_hz"


def time_ns(seconds: float) -> int:
    """`seconds` as the integer nanoseconds a Duration message carries."""
    return int(round(float(seconds) * 1e9))


def trajectory_digest(traj: JointTrajectory) -> str:
    """sha256 (hex) of joint names, times (ns) and positions (IEEE doubles), in order."""
    h = hashlib.sha256()
    h.update(DIGEST_FORMAT.encode() + b"\n")
    h.update(struct.pack("<q", len(traj.joint_names)))
    for name in traj.joint_names:
        encoded = name.encode("utf-8")
        h.update(struct.pack("<q", len(encoded)) + encoded)
    h.update(struct.pack("<q", len(traj.times)))
    times = np.array([time_ns(t) for t in traj.times], dtype="<i8")
    h.update(times.tobytes())
    h.update(np.ascontiguousarray(traj.positions, dtype="<f8").tobytes())
    return h.hexdigest()


def rate_divides(certified_rate_hz: float, stream_rate_hz: float) -> bool:
    """True when every stream sample time k / stream_rate is a certified sample time."""
    if not (math.isfinite(certified_rate_hz) and math.isfinite(stream_rate_hz)):
        return False
    if certified_rate_hz <= 0 or stream_rate_hz <= 0:
        return False
    ratio = certified_rate_hz / stream_rate_hz
    return ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) < 1e-9


def certification_problem(
    traj: JointTrajectory, certificate: Mapping[str, str], stream_rate_hz: float
) -> str | None:
    """Why `traj` is not the trajectory `certificate` certified (None when it is).

    `certificate` holds the certificate's key/values as published (`DIGEST_KEY`, `RATE_KEY`).
    """
    certified = certificate.get(DIGEST_KEY)
    if not certified:
        return (
            "the certificate names no trajectory (no trajectory digest): it was not checked "
            "against the joint trajectory; re-verify the plan"
        )
    digest = trajectory_digest(traj)
    if digest != certified:
        return (
            f"the trajectory is not the one certified: its sha256 {digest[:12]}… differs "
            f"from the certificate's {certified[:12]}…"
        )
    try:
        rate = float(certificate.get(RATE_KEY, "nan"))
    except ValueError:
        rate = math.nan
    if not rate_divides(rate, stream_rate_hz):
        return (
            f"the certificate checked the trajectory at {rate:g} Hz samples; streaming at "
            f"{stream_rate_hz:g} Hz would send references it did not check (use a rate that "
            f"divides {rate:g} Hz)"
        )
    return None
