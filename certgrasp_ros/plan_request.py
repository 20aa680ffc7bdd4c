"""One /plan_grasp request as plain Python: what it asks for, and the job that answers it.

A job either plans (`api.plan`: object + goal + robot constraints -> MILP/QP -> verifier ->
joint trajectory) or loads a precomputed plan file, whose certificate is recomputed by the
verifier (`api.load_and_verify`): a plan is published only if the verifier certifies it
now, its joint trajectory included. The planner node runs `run_job` in its worker process
(`nodes/planning_job.py`); the answer is a dict the node turns into the service response.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

from certgrasp_ros.errors import InputError


@dataclass(frozen=True)
class PlanRequest:
    object: str = "square"
    goal: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y (m), yaw (rad) in the grasp frame
    steps: int = 5
    theta_range_deg: float = 0.0  # deg; 0: the widest of api.WIDEST_FIRST that certifies
    q0_box: str = ""  # "x1,x2,y1,y2,th1,th2" (m, deg) around the goal, as `plan --q0`
    solver: str = "highs"
    time_limit_s: float = 60.0
    output_dir: str = "out/plans"
    plan_file: str = ""
    robot: str = "yumi"


def planar_pose_in_grasp_frame(
    frame_id: str, position, quaternion_xyzw, base_frame: str, grasp_xyz, grasp_rpy
) -> tuple[float, float, float]:
    """(x, y, yaw) in the grasp frame of a pose given in `base_frame` (or already in the
    grasp frame: frame '' or 'grasp_frame'). Yaw is the rotation about the plane's normal."""
    import numpy as np

    from certgrasp_ros.rotations import rotation_from_rpy

    qx, qy, qz, qw = (float(v) for v in quaternion_xyzw)
    R_obj = np.array(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
            [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
            [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )
    p = np.asarray(position, dtype=float)
    if frame_id in ("", "grasp_frame"):
        R_local, local = R_obj, p
    elif frame_id == base_frame:
        R_grasp = rotation_from_rpy(grasp_rpy)
        R_local, local = R_grasp.T @ R_obj, R_grasp.T @ (p - np.asarray(grasp_xyz, dtype=float))
    else:
        raise InputError(
            f"/object_pose is in frame '{frame_id}'; without tf2 only "
            f"'{base_frame}' (or the grasp frame) can be used"
        )
    return float(local[0]), float(local[1]), math.atan2(R_local[1, 0], R_local[0, 0])


def run_job(request: PlanRequest) -> dict:
    """Plan or load+verify; returns {"certified", "plan", "plan_path", "message"}.

    Raises InputError for bad requests (unknown object, unreadable plan file).
    """
    if request.plan_file:
        return _load_and_verify(request)
    return _plan(request)


def _plan(request: PlanRequest) -> dict:
    """`api.plan` as `certgrasp plan OBJECT --robot yumi` runs it, with the goal pose in the
    grasp frame handed to the robot constraints and trajectory; theta_range_deg 0 plans the
    widest range that certifies, as `plan` without --theta."""
    from certgrasp_ros import api
    from certgrasp_ros.planner import PlanOptions
    from certgrasp_ros.verifier.certificate import parse_q0_box

    t0 = time.perf_counter()
    options = PlanOptions(
        steps=request.steps,
        q0_box=parse_q0_box(request.q0_box or None),
        solver=request.solver,
        time_limit=request.time_limit_s,
    )
    outcome = api.plan(
        request.object,
        options,
        theta_deg=request.theta_range_deg or None,
        robot=request.robot,
        goal=request.goal,
    )
    plan = outcome.plan
    wider = "".join(
        f"; not certified at ±{f['theta_deg']:g}°: {f['reason']}" for f in outcome.wider_failures
    )
    if not outcome.certified:
        return {
            "certified": False,
            "plan": plan,
            "plan_path": "",
            "message": (wider + f"; not certified at ±{outcome.theta_deg:g}°: {outcome.reason}")[
                2:
            ],
        }
    path = _save(plan, request, plan["object"]["name"])
    return {
        "certified": True,
        "plan": plan,
        "plan_path": str(path),
        "message": _summary(plan, path, time.perf_counter() - t0)
        + (f"; planned at ±{outcome.theta_deg:g}°{wider}" if wider else ""),
    }


def request_ranges(request: PlanRequest, q0_box=None) -> list[float]:
    """The rotation ranges (deg) a request tries: its own, or with 0 the widest-first list
    (the node bounds a call by the time limit times their number)."""
    from certgrasp_ros.api import ranges_to_try

    return ranges_to_try(request.theta_range_deg or None, q0_box)


def _load_and_verify(request: PlanRequest) -> dict:
    """The plan file's certificate recomputed from the file alone (`api.load_and_verify`);
    the node executes its joint trajectory, so a plan without one is refused."""
    from certgrasp_ros.api import load_and_verify
    from certgrasp_ros.verifier.certificate import parse_q0_box

    t0 = time.perf_counter()
    plan, cert = load_and_verify(
        request.plan_file, q0_box=parse_q0_box(request.q0_box or None), executable=True
    )
    if not cert.certified:
        return {
            "certified": False,
            "plan": plan,
            "plan_path": request.plan_file,
            "message": "plan file not certified by the verifier: " + "; ".join(cert.reasons),
        }
    return {
        "certified": True,
        "plan": plan,
        "plan_path": request.plan_file,
        "message": _summary(plan, Path(request.plan_file), time.perf_counter() - t0, loaded=True),
    }


def _save(plan: dict, request: PlanRequest, name: str) -> Path:
    from certgrasp_ros.plan_file import save_plan

    stamp = time.strftime("%Y%m%d_%H%M%S", time.gmtime())
    path = Path(request.output_dir) / f"{name}_{stamp}.json"
    save_plan(plan, path)
    return path


def _summary(plan: dict, path: Path, elapsed: float, loaded: bool = False) -> str:
    from certgrasp_ros.plan_file import q0_theta_text

    cert = plan.get("certificate") or {}
    q0 = cert.get("q0") or {}
    solve = (plan.get("solver") or {}).get("solve_time_s")
    how = (
        f"loaded and re-verified in {elapsed:.1f} s"
        if loaded
        else (
            f"solve {solve:.2f} s"
            if isinstance(solve, int | float)
            else f"planned in {elapsed:.1f} s"
        )
    )
    return (
        f"certified grasp of {(plan.get('object') or {}).get('name', '?')}: {how}, "
        f"{q0_theta_text(q0)}, plan {path}"
    )
