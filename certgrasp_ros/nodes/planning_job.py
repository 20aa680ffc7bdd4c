"""The planner node's worker process, and the /plan_grasp request it runs through
`certgrasp_ros.api` (plain Python).

The planner node never plans on its own threads: CasADi/HiGHS and the verifier hold the GIL
for seconds, which would freeze the node (no "busy" answers, no parameter services). A
separate process (spawned, never forked from a process with DDS threads) runs the job; a
call that outlives its time limit is ended by killing that process, so the time limit
bounds every call. The process stays warm between calls (imports paid once). It is not
daemonic, so the planner may run two attempts at once in processes of its own, as the CLI
does; it leads its own process group, and stopping it kills the whole group, so a killed
call leaves no solver running.

A job either plans (`api.plan`: object + goal + YuMi constraints -> MILP/QP -> verifier ->
joint trajectory) or loads a precomputed plan file, whose certificate is recomputed by the
verifier (`api.load_and_verify`): a plan is published only if the verifier certifies it
now, its joint trajectory included.
"""

from __future__ import annotations

import atexit
import math
import multiprocessing
import os
import signal
import time
import traceback
from dataclasses import asdict, dataclass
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
    options = PlanOptions(steps=request.steps, q0_box=parse_q0_box(request.q0_box or None),
                          solver=request.solver, time_limit=request.time_limit_s)
    outcome = api.plan(request.object, options, theta_deg=request.theta_range_deg or None,
                       robot=request.robot, goal=request.goal)
    plan = outcome.plan
    wider = "".join(f"; not certified at ±{f['theta_deg']:g}°: {f['reason']}"
                    for f in outcome.wider_failures)
    if not outcome.certified:
        return {
            "certified": False,
            "plan": plan,
            "plan_path": "",
            "message": (wider + f"; not certified at ±{outcome.theta_deg:g}°: "
                        f"{outcome.reason}")[2:],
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
    plan, cert = load_and_verify(request.plan_file, q0_box=parse_q0_box(request.q0_box or None),
                                 executable=True)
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


# --- the worker process -------------------------------------------------------------------


def _serve(conn) -> None:
    """Worker main loop: receive request dicts, answer result dicts (never raises)."""
    if hasattr(os, "setpgrp"):  # the planner's attempt processes join this group
        os.setpgrp()
    try:  # warm up: pay the heavy imports before the first request
        import certgrasp_ros.planner.solve  # noqa: F401
        import certgrasp_ros.verifier  # noqa: F401
    except ImportError:
        pass
    while True:
        try:
            request = conn.recv()
        except EOFError:
            return
        try:
            result = run_job(PlanRequest(**request))
            answer = {"ok": True, **result}
        except InputError as exc:
            answer = {"ok": False, "message": str(exc)}
        except ImportError as exc:
            answer = {"ok": False, "message": f"planning pipeline not available: {exc}"}
        except Exception as exc:  # a planner bug must come back as an answer, not a dead node
            answer = {
                "ok": False,
                "message": f"planning failed: {type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(),
            }
        conn.send(answer)


class PlanWorker:
    """A warm worker process; `run` returns the job's answer or raises TimeoutError."""

    def __init__(self) -> None:
        self._ctx = multiprocessing.get_context("spawn")
        self._proc = None
        self._conn = None
        self._in_flight = False
        # before multiprocessing's own exit handler, which would wait for a non-daemonic
        # worker blocked on its next request
        atexit.register(self.stop)

    def _ensure(self) -> None:
        if self._proc is None or not self._proc.is_alive():
            parent, child = self._ctx.Pipe()
            self._proc = self._ctx.Process(
                target=_serve, args=(child,), daemon=False, name="certgrasp_plan_worker"
            )
            self._proc.start()
            child.close()
            self._conn = parent

    def start(self) -> None:
        self._ensure()

    def run(self, request: PlanRequest, timeout_s: float) -> dict:
        self._ensure()
        self._in_flight = True
        conn = self._conn  # stop() from another thread (node shutdown) may clear self._conn
        try:
            conn.send(asdict(request))
            if not conn.poll(timeout_s):
                self.stop()
                raise TimeoutError(
                    f"planning did not finish within {timeout_s:.0f} s (the worker was stopped)"
                )
            try:
                return conn.recv()
            except (EOFError, OSError):
                self.stop()
                return {"ok": False, "message": "the planning worker died (see the node's log)"}
        finally:
            self._in_flight = False

    @property
    def pid(self) -> int | None:
        """The worker's pid, which is also its process group id (None when not running)."""
        return self._proc.pid if self._proc is not None else None

    def stop(self) -> None:
        """End the worker: an idle one by closing its pipe (it exits cleanly, releasing what
        its attempt pools held); a busy or stuck one by killing its whole process group."""
        if self._proc is not None and self._proc.pid is not None and not self._in_flight:
            self._conn.close()
            self._proc.join(timeout=5.0)
            if self._proc.exitcode is not None:
                self._proc = self._conn = None
                return
        if self._proc is not None and self._proc.pid is not None:
            try:
                os.killpg(self._proc.pid, signal.SIGKILL)
            except (AttributeError, ProcessLookupError, PermissionError):
                pass  # no process group (not POSIX, or not set up yet): the worker alone
            if self._proc.is_alive():
                self._proc.kill()
            self._proc.join(timeout=5.0)
        self._proc = None
        self._conn = None
