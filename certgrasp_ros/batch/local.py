"""Run batch jobs on this machine: a pool of worker processes, one object at a time each.

Not `concurrent.futures` or `multiprocessing.Pool`: a killed worker breaks the first (every
pending job fails) and silently loses its job in the second. Here the driver knows which
object each worker holds, so a worker that dies has its object planned once more by a new
worker, and a second death is that object's failure row; a job past its hard limit is
stopped the same way. The workers are not daemonic, so a planner with two workers of its
own (`--workers 1` on two cores) can still start them.
"""

from __future__ import annotations

import multiprocessing
import signal
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator
from multiprocessing.connection import wait

from certgrasp_ros.batch.job import JobSettings, failure, run_job

POLL_S = 0.5
STOP_GRACE_S = 5.0  # a worker asked to stop (SIGTERM) gets this long before SIGKILL


def run_local(
    jobs: list[tuple[str, object]],
    settings: JobSettings,
    workers: int,
    job_fn: Callable[[str, object, JobSettings], dict] = run_job,
) -> Iterator[dict]:
    """Results of `job_fn(name, obj, settings)` for every (name, obj), in completion order.

    Closing the iterator (or an exception in the caller, KeyboardInterrupt included) stops
    every worker: the objects in flight get no result.
    """
    ctx = multiprocessing.get_context("spawn")
    pending = deque((name, obj, 0) for name, obj in jobs)
    slots: list[_Slot] = []
    try:
        while pending or any(slot.job for slot in slots):
            while len(slots) < workers and len(pending) > len(slots) - _busy(slots):
                slots.append(_Slot(ctx, job_fn))
            for slot in slots:
                if slot.job is None and pending:
                    slot.give(pending.popleft(), settings)
            busy = [slot for slot in slots if slot.job is not None]
            wait([s.conn for s in busy] + [s.process.sentinel for s in busy], timeout=POLL_S)
            for slot in busy:
                result = slot.poll()
                if result is not None:
                    yield result
                    continue
                if slot.process.is_alive() and slot.running_s() <= settings.hard_limit():
                    continue
                name, obj, tries = slot.job
                died = not slot.process.is_alive()
                code = slot.stop()
                slots.remove(slot)
                if died and tries == 0:
                    pending.appendleft((name, obj, 1))  # planned again first, by a new worker
                elif died:
                    yield failure(
                        name,
                        "worker process died twice while planning this "
                        f"object ({_exit_text(code)})",
                        theta_deg=settings.theta_deg,
                    )
                else:
                    yield failure(
                        name,
                        f"stopped after {settings.hard_limit():.0f} s, past "
                        "the time limit and the planner's grace",
                        theta_deg=settings.theta_deg,
                    )
    finally:
        for slot in slots:
            slot.stop()


class _Slot:
    """One worker process, its pipe and the job it holds ((name, obj, tries) or None)."""

    def __init__(self, ctx, job_fn) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(
            target=_worker_main, args=(child, job_fn), name="certgrasp-batch-worker", daemon=False
        )
        # Started with SIGINT ignored (inherited through exec, kept by Python): a Ctrl-C
        # reaches the whole process group, and only the driver decides what stops.
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            self.process.start()
        finally:
            signal.signal(signal.SIGINT, previous)
        child.close()
        self.job: tuple | None = None
        self.started = 0.0

    def give(self, job: tuple, settings: JobSettings) -> None:
        self.job, self.started = job, time.perf_counter()
        try:
            self.conn.send((job[0], job[1], settings))
        except OSError:  # died meanwhile: found by the next poll
            pass

    def poll(self) -> dict | None:
        """The finished job's result, or None (still running, or the worker died)."""
        try:
            if not self.conn.poll():
                return None
            result = self.conn.recv()
        except (EOFError, OSError):
            self.process.join(STOP_GRACE_S)  # the pipe closes as the process ends
            return None
        self.job = None
        return result

    def running_s(self) -> float:
        return time.perf_counter() - self.started

    def stop(self) -> int | None:
        """End the worker (SIGTERM, then SIGKILL); its exit code."""
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(STOP_GRACE_S)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()
        return self.process.exitcode


def _busy(slots: list[_Slot]) -> int:
    return sum(slot.job is not None for slot in slots)


def _worker_main(conn, job_fn) -> None:
    """Plan the jobs the driver sends until it closes the pipe; SIGTERM unwinds (so the
    planner's own worker pools are terminated in its `finally`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        result = job_fn(*message)
        try:
            conn.send(result)
        except OSError:
            return


def _exit_text(code: int | None) -> str:
    if code is None:
        return "exit status unknown"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"
