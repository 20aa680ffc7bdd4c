"""One batch: load INPUT, skip what a resumed OUT_DIR holds, plan the rest locally or on
Ray, write each result as it arrives, show progress, and sum up."""

from __future__ import annotations

import math
import signal
import statistics
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from certgrasp_ros.batch.catalogue import load_catalogue, plan_file_name
from certgrasp_ros.batch.job import JobSettings, failure, run_job
from certgrasp_ros.batch.results import RESULTS, ResultsWriter, check_settings, read_existing
from certgrasp_ros.errors import InputError


@dataclass
class BatchOptions:
    input: str
    out_dir: Path
    theta_deg: float | None = None
    robot: str | None = None
    time_limit: float = 60.0
    workers: int | None = None  # local worker processes (None: every core)
    ray: str | None = None  # Ray address: run as Ray tasks
    resume: bool = False
    progress: bool = True


@dataclass
class BatchSummary:
    """The whole catalogue's outcome (rows of earlier runs of a resumed batch included)
    and the throughput of this run."""

    objects: int
    certified: int
    failed: list[dict]  # [{"object", "reason"}]
    median_time_to_certified_s: float | None
    worst_time_to_certified_s: float | None
    planned_now: int  # objects planned by this run
    elapsed_s: float
    objects_per_minute: float | None
    runner: str
    skipped: int = 0  # rows found by --resume
    dropped: int = 0  # partial or orphaned lines --resume removed
    interrupted: bool = False
    results: str = ""
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "extra"} | self.extra


def run_batch(
    options: BatchOptions, job_fn: Callable[[str, object, JobSettings], dict] = run_job
) -> BatchSummary:
    """Plan every object of `options.input` not yet in `options.out_dir`; InputError for a
    bad INPUT or option (nothing is planned then). A KeyboardInterrupt (or SIGTERM) stops
    the batch with the rows written so far and `interrupted` set."""
    settings, runner = _settings(options)
    entries = load_catalogue(options.input)
    if options.ray:  # before anything is written: a cluster that is not there is bad input
        from certgrasp_ros.batch.ray_runner import connect

        connect(options.ray)
    out_dir = Path(options.out_dir)
    check_settings(
        out_dir,
        {
            "input": options.input,
            "theta_deg": options.theta_deg,
            "robot": options.robot,
            "time_limit_s": options.time_limit,
        },
        options.resume,
    )
    existing = read_existing(out_dir) if options.resume else None
    rows = dict(existing.rows) if existing else {}
    writer = ResultsWriter(out_dir)
    todo = [entry for entry in entries if entry.name not in rows]
    jobs = _write_bad_objects(todo, rows, writer, options.theta_deg)
    bar = _progress(len(entries), len(entries) - len(jobs), options.progress)
    t0 = time.perf_counter()
    planned, interrupted = _plan_jobs(jobs, settings, options, job_fn, rows, writer, bar)
    elapsed = time.perf_counter() - t0
    return _summary(
        [entry.name for entry in entries],
        rows,
        planned,
        elapsed,
        runner,
        len(entries) - len(todo),
        existing.dropped if existing else 0,
        interrupted,
        out_dir / RESULTS,
    )


def _write_bad_objects(todo, rows: dict, writer: ResultsWriter, theta_deg: float | None) -> list:
    """Write the row of each object that failed to load (no worker is needed to know it
    fails) and return the (name, object) jobs left to plan."""
    for entry in todo:
        if entry.obj is None:
            rows[entry.name] = writer.write(
                failure(entry.name, entry.error, theta_deg=theta_deg), ""
            )
    return [(entry.name, entry.obj) for entry in todo if entry.obj is not None]


def _plan_jobs(jobs, settings, options, job_fn, rows, writer, bar) -> tuple[int, bool]:
    """Plan `jobs` locally or as Ray tasks and write each result as it arrives, so an
    interrupted batch keeps what it finished; (objects planned, interrupted). The workers
    or tasks are stopped, and the writer and the bar closed, however the run ends."""
    planned, interrupted = 0, False
    previous_term = _sigterm_as_interrupt()
    results = None
    try:
        if options.ray:
            from certgrasp_ros.batch.ray_runner import run_ray

            results = run_ray(jobs, settings, job_fn)
        else:
            from certgrasp_ros.batch.local import run_local

            results = run_local(jobs, settings, options.workers, job_fn)
        for result in results:
            rows[result["object"]] = writer.write(result, plan_file_name(result["object"]))
            planned += 1
            bar.set_postfix_str(
                f"{sum(r['certified'] == 'true' for r in rows.values())} certified", refresh=False
            )
            bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
        # at once: stopping a worker inside a solve can take STOP_GRACE_S
        bar.write("certgrasp batch: interrupted, stopping the workers", file=sys.stderr)
    finally:
        if results is not None:
            results.close()  # stops the workers / cancels the tasks in flight
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, previous_term)
        writer.close()
        bar.close()
    return planned, interrupted


def _settings(options: BatchOptions) -> tuple[JobSettings, str]:
    if options.theta_deg is not None and not (0.0 < options.theta_deg < 60.0):
        raise InputError("--theta must be in (0, 60) degrees")
    if not (options.time_limit > 0 and math.isfinite(options.time_limit)):
        raise InputError("--time-limit must be > 0 s")
    if options.robot:  # a bad robot name fails before any planning
        from certgrasp_ros.api import robot_gripper_constraints

        robot_gripper_constraints(options.robot)
    if options.ray:
        if options.workers is not None:
            raise InputError(
                "--workers is for local runs; a Ray batch runs one task per CPU of the cluster"
            )
        # one CPU per task and one planner worker in it: the cluster's CPUs are the pool
        return (
            JobSettings(options.theta_deg, options.robot, options.time_limit, 1),
            f"Ray tasks ({options.ray})",
        )
    from certgrasp_ros.planner.options import available_cores

    n = available_cores()
    if options.workers is None:
        options.workers = n
    if options.workers < 1:
        raise InputError(f"--workers must be >= 1 (got {options.workers})")
    # The planner runs attempts in parallel itself; together they use the cores once.
    planner = max(1, n // options.workers)
    return (
        JobSettings(options.theta_deg, options.robot, options.time_limit, planner),
        f"{options.workers} local worker{'s' if options.workers > 1 else ''} "
        f"(planner: {planner} each)",
    )


def _summary(
    names, rows, planned, elapsed, runner, skipped, dropped, interrupted, results_path
) -> BatchSummary:
    done = [rows[n] for n in names if n in rows]
    certified = [r for r in done if r["certified"] == "true"]
    times = [float(r["time_to_certified_s"]) for r in certified if r["time_to_certified_s"]]
    failed = [
        {"object": r["object"], "reason": r["reason"]} for r in done if r["certified"] != "true"
    ]
    return BatchSummary(
        objects=len(names),
        certified=len(certified),
        failed=failed,
        median_time_to_certified_s=round(statistics.median(times), 3) if times else None,
        worst_time_to_certified_s=round(max(times), 3) if times else None,
        planned_now=planned,
        elapsed_s=round(elapsed, 2),
        objects_per_minute=round(60.0 * planned / elapsed, 2) if planned and elapsed else None,
        runner=runner,
        skipped=skipped,
        dropped=dropped,
        interrupted=interrupted,
        results=str(results_path),
        extra={"done": len(done)},
    )


def _progress(total: int, initial: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit="obj",
        desc="certgrasp batch",
        file=sys.stderr,
        disable=not enabled,
        dynamic_ncols=True,
        mininterval=0.5,
    )


def _sigterm_as_interrupt():
    """SIGTERM stops the batch as Ctrl-C does (rows kept, workers stopped); the previous
    handler is returned for restoring."""

    def handler(*_):
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        return signal.getsignal(signal.SIGTERM)  # only the main thread may set handlers
    return signal.signal(signal.SIGTERM, handler)
