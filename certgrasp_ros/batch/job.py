"""One batch job: plan and verify one object as `certgrasp plan` does, return a plain result.

The same function runs in a local worker process and as a Ray task, so the two give the
same plans. It never raises for a problem with the object: the reason goes into the
result, and the batch writes it as that object's row.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass


@dataclass(frozen=True)
class JobSettings:
    """What every object of a batch is planned with (the batch's CLI options)."""

    theta_deg: float | None  # None: the widest of api.WIDEST_FIRST that certifies
    robot: str | None
    time_limit: float  # s per range tried, as `certgrasp plan --time-limit`
    planner_workers: int  # attempts at once inside one object's planning call

    def ranges(self) -> list[float]:
        from certgrasp_ros.api import ranges_to_try

        return ranges_to_try(self.theta_deg)

    def hard_limit(self) -> float:
        """Seconds after which a job is stopped from outside: every range's limit and the
        planner's own grace, plus room for the imports and a robot's joint trajectory."""
        from certgrasp_ros.planner.solve import OVERRUN_GRACE

        return len(self.ranges()) * (self.time_limit + OVERRUN_GRACE) * 2.0 + 60.0


def run_job(name: str, obj, settings: JobSettings) -> dict:
    """Plan `obj`; a dict with the row's fields and `plan` (the plan dict, or None when the
    planner produced no waypoints). Exceptions other than KeyboardInterrupt are reasons."""
    t0 = time.perf_counter()
    try:
        return _plan(name, obj, settings, t0)
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 - one object's failure must not end the batch
        from certgrasp_ros.errors import InputError, NotCertifiedError

        if isinstance(exc, InputError | NotCertifiedError):
            reason = str(exc)
        else:
            where = traceback.extract_tb(exc.__traceback__)[-1]
            reason = (
                f"planner error: {type(exc).__name__}: {exc} "
                f"({where.filename.rsplit('/', 1)[-1]}:{where.lineno})"
            )
        return failure(
            name, reason, total_time_s=time.perf_counter() - t0, theta_deg=settings.theta_deg
        )


def failure(
    name: str, reason: str, total_time_s: float | None = None, theta_deg: float | None = None
) -> dict:
    """The result of an object that was not planned (bad input, a worker that died)."""
    return {
        "object": name,
        "certified": False,
        "reason": reason,
        "theta_deg": theta_deg,
        "time_to_certified_s": None,
        "total_time_s": None if total_time_s is None else round(total_time_s, 3),
        "q0_theta_range_deg": None,
        "inner_box": None,
        "solver": "",
        "plan": None,
    }


def _plan(name: str, obj, settings: JobSettings, t0: float) -> dict:
    from certgrasp_ros import api
    from certgrasp_ros.planner import PlanOptions

    options = PlanOptions(time_limit=settings.time_limit, workers=settings.planner_workers)
    outcome = api.plan(obj, options, theta_deg=settings.theta_deg, robot=settings.robot)
    result, plan = outcome.result, outcome.plan
    elapsed = time.perf_counter() - t0
    q0 = (result.certificate or {}).get("q0") or {}
    certified = outcome.certified
    solver = result.solver or {}
    return {
        "object": name,
        "certified": certified,
        "reason": "" if certified else outcome.reason,
        "theta_deg": outcome.theta_deg,
        "time_to_certified_s": round(elapsed, 3) if certified else None,
        "total_time_s": round(elapsed, 3),
        "q0_theta_range_deg": q0.get("theta_range_deg") if certified else None,
        "inner_box": q0.get("inner_box") if certified else None,
        "solver": solver.get("solver", ""),
        "plan": plan if result.waypoints is not None else None,
    }
