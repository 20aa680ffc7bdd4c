"""Run batch jobs as Ray tasks: one task per object, one CPU each, on a running cluster.

The task is the local workers' `run_job` (same request, same planner settings), so a Ray
batch gives the plans a local one does. Ray itself re-runs a task whose worker process or
node dies (max_retries=1); a second death is that object's failure row. At most as many
tasks are submitted as the cluster has CPUs, so a task runs soon after submission and its
hard limit can be timed from then. Ray is an optional extra (`pip install .[ray]`).
"""

from __future__ import annotations

import logging
import socket
import time
from collections import deque
from collections.abc import Callable, Iterator

from certgrasp_ros.batch.job import JobSettings, failure, run_job
from certgrasp_ros.errors import InputError

POLL_S = 0.5
RETRIES = 1  # re-runs of a task whose worker died


def connect(address: str) -> None:
    """Join the cluster at `address` ('auto': the one running on this machine; 'local': a
    new one on this machine; else host:port or ray://host:port), unless this process is
    connected already (then that cluster is used)."""
    try:
        import ray
    except ImportError:
        raise InputError(
            "--ray needs Ray: pip install '.[ray]' (in the certgrasp_ros "
            "source tree) on every machine of the cluster"
        ) from None
    _check_reachable(address)
    if ray.is_initialized():
        return
    try:
        ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise InputError(f"--ray {address}: cannot join the Ray cluster: {first}") from None


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """A HOST:PORT (or ray://HOST:PORT) that refuses or drops a TCP connection is bad input
    now: ray.init retries such an address for minutes before it gives up."""
    if address in ("auto", "local"):
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        raise InputError(f"--ray {address}: expected auto, local, HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise InputError(
            f"--ray {address}: cannot reach the Ray head ({exc.strerror or exc})"
        ) from None


def run_ray(
    jobs: list[tuple[str, object]],
    settings: JobSettings,
    job_fn: Callable[[str, object, JobSettings], dict] = run_job,
) -> Iterator[dict]:
    """Results of `job_fn(name, obj, settings)` as Ray tasks, in completion order; closing
    the iterator cancels the tasks still in flight."""
    import ray

    task = ray.remote(num_cpus=1, max_retries=RETRIES, retry_exceptions=False)(job_fn)
    pending = deque(jobs)
    in_flight: dict = {}  # ObjectRef -> (name, submitted at)
    limit = (RETRIES + 1) * settings.hard_limit()
    try:
        while pending or in_flight:
            cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))  # a cluster may grow
            while pending and len(in_flight) < cpus:
                name, obj = pending.popleft()
                in_flight[task.remote(name, obj, settings)] = (name, time.perf_counter())
            ready, _ = ray.wait(list(in_flight), num_returns=1, timeout=POLL_S)
            for ref in ready:
                name, _ = in_flight.pop(ref)
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayError as exc:
                    first = (str(exc).strip().splitlines() or [""])[0]
                    yield failure(
                        name,
                        f"Ray task failed after {RETRIES} re-run ({type(exc).__name__}: {first})",
                        theta_deg=settings.theta_deg,
                    )
            now = time.perf_counter()
            for ref, (name, submitted) in list(in_flight.items()):
                if now - submitted > limit:
                    ray.cancel(ref, force=True)
                    del in_flight[ref]
                    yield failure(
                        name,
                        f"stopped after {limit:.0f} s, past the time limit and the planner's grace",
                        theta_deg=settings.theta_deg,
                    )
    finally:
        for ref in in_flight:
            ray.cancel(ref, force=True)
