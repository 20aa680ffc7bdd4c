"""`certgrasp batch` killed halfway (SIGKILL of one worker, then Ctrl-C) and resumed: every
object ends with exactly one row and its plan file; none is lost or duplicated."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_batch import SIZES, write_catalogue

from certgrasp_ros.cli.main import main

OBJECTS = SIZES  # each plans in about a second: the batch must outlast the interruption


def data_rows(out: Path) -> list[dict]:
    path = out / "results.csv"
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def wait_rows(out: Path, n: int, proc: subprocess.Popen, timeout: float = 90.0) -> None:
    end = time.monotonic() + timeout
    while len(data_rows(out)) < n:
        assert proc.poll() is None, "the batch ended before it was interrupted"
        assert time.monotonic() < end, f"no {n} rows within {timeout} s"
        time.sleep(0.1)


def workers_of(pid: int) -> list[int]:
    """The batch's worker processes (spawned children; not the resource tracker)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == pid and b"spawn_main" in cmdline:
            found.append(int(entry.name))
    return found


def wait_respawned(pid: int, killed: int, timeout: float = 60.0) -> None:
    """Until the killed worker's replacement runs: the driver ignores SIGINT for the moment
    it starts a worker (the worker inherits the ignoring)."""
    end = time.monotonic() + timeout
    while not (len(live := workers_of(pid)) == 2 and killed not in live):
        assert time.monotonic() < end, "the killed worker was not replaced"
        time.sleep(0.05)


@pytest.mark.slow
def test_killed_batch_resumes_without_losing_or_duplicating_rows(tmp_path, capsys):
    catalogue = write_catalogue(tmp_path / "catalogue.yaml", sizes=OBJECTS, malformed={})
    out = tmp_path / "out"
    batch = ["batch", str(catalogue), "-o", str(out), "--theta", "10", "--time-limit", "10"]
    cmd = [sys.executable, "-m", "certgrasp_ros.cli.main", *batch, "--workers", "2"]
    stderr = open(tmp_path / "stderr.txt", "w+")  # noqa: SIM115 - read after the run
    # SIGINT as at a terminal: a test run in the background (`make test &`, nohup) inherits
    # it ignored, and so would the batch
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.DEVNULL,
        stderr=stderr,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        wait_rows(out, 1, proc)
        workers = workers_of(proc.pid)
        assert len(workers) == 2
        os.kill(workers[0], signal.SIGKILL)  # its object is planned again by a new worker
        wait_respawned(proc.pid, workers[0])
        time.sleep(0.2)  # the start ends once the new worker has its preparation data
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    stderr.seek(0)
    err = stderr.read()
    assert "Traceback" not in err and "run again with --resume" in err
    assert "interrupted, stopping the workers" in err
    assert not workers_of(proc.pid) and all(not Path(f"/proc/{w}").exists() for w in workers)
    before = data_rows(out)
    names = [r["object"] for r in before]
    assert 1 <= len(names) < len(OBJECTS) and len(set(names)) == len(names)

    assert main([*batch, "--resume"]) == 0
    assert f"({len(before)} from the earlier run)" in capsys.readouterr().out
    after = data_rows(out)
    assert after[: len(before)] == before  # written rows are kept as they were
    assert sorted(r["object"] for r in after) == sorted(f"rect{w}x{h}" for w, h in OBJECTS)
    for row in after:
        assert row["certified"] == "true", row["reason"]
        assert (out / row["plan_file"]).is_file()
    # resumed once more: nothing left to plan, nothing appended
    assert main([*batch, "--resume"]) == 0
    assert data_rows(out) == after
