"""Where to put the object in a robot experiment, and whether the grasp then succeeded.

The paper's robot experiments place each object "at random initial configurations within
the invariant set Q0" and run the plan open loop. Here the poses come from the verifier's
own Q0 (the plan is re-verified, its stored certificate is not trusted), restricted to the
box the camera node judges against (`plan_file.certified_box`: the box the plan was asked to
hold, else the verifier's inner box), minus a margin for the camera's measurement error, so
that an inside placement is one the camera must accept. "Outside" poses lie just outside the
verifier's Q0 (checked against its slices), beyond the box's orientation range or beside it,
so that a correct camera node must reject them.

Poses are (x, y, θ) of the object frame: `goal_frame` ones are what Q0 is about, `grasp`
ones are where the twin puts the object (the grasp frame; they differ by the plan's goal).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from certgrasp_ros.errors import InputError, NotCertifiedError
from certgrasp_ros.simulation.experiment import (
    SUCCESS_ROTATION_DEG,
    SUCCESS_TRANSLATION_MM,
    pose_errors,
)

CAMERA_MARGIN_M = 0.0005  # an inside pose keeps this far from the camera's box edge ...
CAMERA_MARGIN_RAD = math.radians(0.5)  # ... and this far in orientation
OUTSIDE_STEP_M = 0.002  # an outside pose lies this far beyond the edge of Q0 ...
OUTSIDE_STEP_RAD = math.radians(2.0)  # ... or this far beyond its orientations


def compose(a, b) -> np.ndarray:
    """Planar pose a ∘ b: b given in a's frame, expressed in a's parent frame."""
    x, y, th = (float(v) for v in a)
    c, s = math.cos(th), math.sin(th)
    return np.array([x + c * b[0] - s * b[1], y + s * b[0] + c * b[1], th + b[2]])


def relative(a, b) -> np.ndarray:
    """Pose b in a's frame (the inverse of compose: compose(a, relative(a, b)) == b)."""
    x, y, th = (float(v) for v in a)
    c, s = math.cos(th), math.sin(th)
    dx, dy = b[0] - x, b[1] - y
    return np.array([c * dx + s * dy, -s * dx + c * dy, b[2] - th])


@dataclass
class PlacementPlan:
    """The verifier's view of a plan, for choosing where to put the object."""

    goal: np.ndarray  # (x, y, θ) of the goal frame in the grasp frame
    box: np.ndarray  # (3, 2) camera box in the goal frame: [[x1, x2], [y1, y2], [t1, t2]]
    initial_set: object  # verifier.initial_set.InitialSet

    @classmethod
    def from_plan(cls, plan: dict, camera_box=None) -> PlacementPlan:
        """Re-verify the plan; NotCertifiedError if the verifier does not certify it.

        camera_box: the `perception.q0_guidance.Q0Box` the camera node judges against (from
        the published certificate); default: the plan certificate's own box."""
        from certgrasp_ros.plan_file import certified_box, requested_box
        from certgrasp_ros.robot.joint_trajectory import plan_goal
        from certgrasp_ros.verifier.certificate import verify_plan_dict

        cert = verify_plan_dict(plan, q0_box=requested_box(plan.get("certificate")))
        if not cert.certified or cert.initial_set is None or cert.initial_set.empty:
            reasons = "; ".join(cert.reasons) or "empty Q0"
            raise NotCertifiedError(f"the verifier does not certify this plan: {reasons}")
        if camera_box is not None:
            arr = np.array([camera_box.x, camera_box.y, camera_box.theta], dtype=float)
        else:
            box = certified_box(cert.to_dict())
            if not box:
                raise NotCertifiedError("the certificate has no box of initial poses")
            arr = np.array([box["x"], box["y"], np.radians(box["theta_deg"])], dtype=float)
        if not cert.initial_set.holds_box((*arr[0], *arr[1], *arr[2])):
            raise NotCertifiedError(
                "the camera's box of initial poses is not inside the verifier's Q0"
            )
        return cls(plan_goal(plan), arr, cert.initial_set)

    def in_q0(self, q) -> bool:
        """Whether pose q (goal frame) lies in the verifier's certified Q0."""
        s = self.initial_set
        k = math.floor(float(q[2]) / s.dtheta)
        point = shapely.Point(float(q[0]), float(q[1]))
        return any(r.covers(point) for r in s.regions.get(k, []))

    def inside(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """n poses (goal frame) from the verifier's Q0 within the camera's shrunk box."""
        margin = np.array([CAMERA_MARGIN_M, CAMERA_MARGIN_M, CAMERA_MARGIN_RAD])
        lo, hi = self.box[:, 0] + margin, self.box[:, 1] - margin
        centre = self.box.mean(axis=1)
        lo, hi = np.where(lo <= hi, lo, centre), np.where(lo <= hi, hi, centre)
        out: list[np.ndarray] = []
        for _ in range(200):
            for q in self.initial_set.sample(max(4 * n, 16), rng):
                if np.all(q >= lo) and np.all(q <= hi):
                    out.append(q)
                    if len(out) == n:
                        return np.array(out)
        if not out:  # the shrunk box is a point or a sliver Q0 sampling does not hit
            if not self.in_q0(centre):
                raise NotCertifiedError("the camera's box is not inside the verifier's Q0")
            return np.tile(centre, (n, 1))
        raise NotCertifiedError(f"only {len(out)} of {n} Q0 samples fall in the camera's box")

    def outside(self, n: int) -> np.ndarray:
        """n poses (goal frame) just outside Q0: past the orientation range above, below,
        then beside the box along +x, -x, +y, -y, in turn."""
        centre = self.box.mean(axis=1)
        ks = sorted(self.initial_set.regions)
        t_lo, t_hi = ks[0] * self.initial_set.dtheta, (ks[-1] + 1) * self.initial_set.dtheta
        candidates = [
            np.array([centre[0], centre[1], t_hi + OUTSIDE_STEP_RAD]),
            np.array([centre[0], centre[1], t_lo - OUTSIDE_STEP_RAD]),
        ]
        for axis, sign in ((0, 1), (0, -1), (1, 1), (1, -1)):
            candidates.append(self._beside(centre, axis, sign))
        out = [q for q in candidates if q is not None]
        return np.array([out[i % len(out)] for i in range(n)]).reshape(-1, 3)

    def _beside(self, centre: np.ndarray, axis: int, sign: int) -> np.ndarray | None:
        q = centre.copy()
        for _ in range(400):  # up to 20 cm in 0.5 mm steps
            q[axis] += sign * 0.0005
            if not self.in_q0(q):
                q[axis] += sign * OUTSIDE_STEP_M
                return q if not self.in_q0(q) else None
        return None


def score(final_grasp: np.ndarray, goal: np.ndarray) -> dict:
    """Error of a final pose (grasp frame) against the goal, as `certgrasp simulate` scores:
    L1 = |dx| mm + |dy| mm + |dθ| deg; success within 2 mm and 1 degree."""
    err = pose_errors(relative(goal, final_grasp)[None, :])
    translation, rotation = float(err["translation_mm"][0]), float(err["dtheta_deg"][0])
    return {
        "error_l1": float(err["l1"][0]),
        "translation_mm": translation,
        "rotation_deg": rotation,
        "success": translation <= SUCCESS_TRANSLATION_MM and rotation <= SUCCESS_ROTATION_DEG,
    }


def summary(object_name: str, theta_deg: float | None, friction: float, runs: list[dict]) -> dict:
    """The experiment's JSON: inside placements count towards the success rate; an inside
    placement that was not executed (refused) is a failure."""
    inside = [r for r in runs if r["kind"] == "inside"]
    errors = [r["error_l1"] for r in inside if r.get("error_l1") is not None]
    if not runs:
        raise InputError("no placements to summarise")
    return {
        "object": object_name,
        "theta_deg": theta_deg,
        "friction": friction,
        "placements": runs,
        "success_rate": (sum(bool(r["success"]) for r in inside) / len(inside)) if inside else None,
        "median_error_l1": float(np.median(errors)) if errors else None,
        "outside_refused": sum(1 for r in runs if r["kind"] == "outside" and not r["executed"]),
        "outside": sum(1 for r in runs if r["kind"] == "outside"),
        "error_units": "L1 = |dx| mm + |dy| mm + |dtheta| deg (goal frame)",
    }
