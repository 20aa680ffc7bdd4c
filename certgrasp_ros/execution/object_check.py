"""May the grasp start with the object where the camera last saw it?

The certificate holds only for object poses in Q0, and the plan runs open-loop: once the
stream starts nothing looks at the object again. So when a camera node judges the object
against Q0 (`apriltag_pose` publishes `/object_in_q0` for every frame it processes), the
executor starts only on a verdict that is "inside", about the current plan, and recent.
Without such a publisher there is nobody to ask, and the rule stays out of the way (a user
who places the object by hand, or a bench test of the stream alone).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ObjectVerdict:
    """The latest `/object_in_q0` message: its value and when it arrived (monotonic s)."""

    inside: bool
    received: float


def object_problem(
    required: bool,
    publishers: int,
    verdict: ObjectVerdict | None,
    certificate_received: float | None,
    now: float,
    max_age_s: float,
) -> str:
    """Why the object's placement forbids starting now ('' when it does not)."""
    if not required or publishers == 0:
        return ""
    if verdict is None or (
        certificate_received is not None and verdict.received < certificate_received
    ):
        return (
            "no /object_in_q0 verdict on the current plan's Q0 yet (the camera node judges "
            "every frame it sees against the latest certificate)"
        )
    age = now - verdict.received
    if max_age_s > 0 and age > max_age_s:
        return (
            f"the latest /object_in_q0 verdict is {age:.1f} s old (object_verdict_max_age_s "
            f"{max_age_s:g}): the object may have moved since"
        )
    if not verdict.inside:
        return (
            "the object is not in the certified Q0 (/object_in_q0 is false): move it as "
            "/object_placement says"
        )
    return ""
