"""The planner node's worker process: attempts two at a time, and nothing left running
after a call is ended (plain Python; no ROS graph needed)."""

from __future__ import annotations

import os
import sys
import threading
import time
from pathlib import Path

import pytest

from certgrasp_ros.nodes.planning_job import PlanWorker
from certgrasp_ros.plan_request import PlanRequest

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux") or (os.cpu_count() or 1) < 2,
    reason="reads /proc; two attempts at a time need two cores",
)


def _group(pgid: int) -> list[int]:
    """Pids of the live processes in process group pgid (zombies excluded)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if fields[0] != "Z" and int(fields[2]) == pgid:
            pids.append(int(stat.parent.name))
    return pids


@pytest.mark.slow
def test_a_killed_call_ran_attempts_in_parallel_and_leaves_no_process():
    worker = PlanWorker()
    worker.start()
    pgid = worker.pid
    seen: list[int] = []

    def watch() -> None:  # the group while the call runs: the worker and its attempt pool
        deadline = time.monotonic() + 25.0
        while time.monotonic() < deadline and len(seen) < 2:
            seen[:] = _group(pgid)
            time.sleep(0.2)

    # The T on YuMi at +-10 deg takes several attempts (about 60 s, its final-grasp filter
    # first): ended after 30 s.
    request = PlanRequest(object="T", theta_range_deg=10.0, time_limit_s=60.0, robot="yumi")
    watcher = threading.Thread(target=watch)
    watcher.start()
    try:
        with pytest.raises(TimeoutError, match="worker was stopped"):
            worker.run(request, timeout_s=30.0)
    finally:
        watcher.join()
        worker.stop()
    assert len(seen) >= 2, f"only {seen} in the worker's group: attempts ran one at a time"
    deadline = time.monotonic() + 5.0
    while _group(pgid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _group(pgid) == [], "attempt processes outlived the stopped worker"


@pytest.mark.slow
def test_worker_answers_and_stays_warm_after_a_plan(tmp_path):
    worker = PlanWorker()
    try:
        request = PlanRequest(
            object="square",
            theta_range_deg=10.0,
            steps=4,
            time_limit_s=60.0,
            output_dir=str(tmp_path),
            robot="yumi",
        )
        answer = worker.run(request, timeout_s=120.0)
        assert answer["ok"] and answer["certified"], answer.get("message")
        assert Path(answer["plan_path"]).parent == tmp_path
        pid = worker.pid
        bad = worker.run(PlanRequest(object="no_such_object"), timeout_s=60.0)
        assert not bad["ok"] and "no_such_object" in bad["message"]
        assert worker.pid == pid  # the same warm process answered both
    finally:
        worker.stop()


@pytest.mark.slow
def test_a_request_without_a_range_plans_the_widest_that_certifies(tmp_path):
    """theta_range_deg 0 (the node's default), as `plan` without --theta: the square on
    YuMi with 4 steps is not certifiable at +-22.5 deg, a narrower range is planned."""
    worker = PlanWorker()
    try:
        request = PlanRequest(
            object="square", steps=4, time_limit_s=60.0, output_dir=str(tmp_path), robot="yumi"
        )
        assert request.theta_range_deg == 0.0
        answer = worker.run(request, timeout_s=300.0)
        assert answer["ok"] and answer["certified"], answer.get("message")
        assert "not certified at ±22.5°" in answer["message"]
        assert "; planned at ±" in answer["message"]
        lo, hi = answer["plan"]["certificate"]["q0"]["theta_range_deg"]
        assert -lo >= 7.5 - 1e-6 and hi >= 7.5 - 1e-6
    finally:
        worker.stop()
