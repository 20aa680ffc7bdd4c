"""Start certgrasp nodes as their own processes, as `ros2 run` would, and stop them again.

The command-line runs of a whole graph (`certgrasp demo`, `certgrasp experiment`) need the
nodes as separate processes, each with its parameters and a log file, and need to notice
when one of them dies: a run waiting on a dead node would otherwise wait until its timeout.
Plain subprocesses, no ROS: the ROS side of such a run is certgrasp_ros.experiment.client.
"""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path
from typing import IO


class NodeGraph:
    """The node processes of one run, each logging to `<log_dir>/<name>.log`."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.procs: dict[str, subprocess.Popen] = {}
        self._logs: list[IO[str]] = []

    def start(self, name: str, params_file: Path | None, params: dict[str, str]) -> None:
        """Run certgrasp_ros.nodes.<name>_node with a parameter file and `-p key:=value`s."""
        args = [sys.executable, "-m", f"certgrasp_ros.nodes.{name}_node", "--ros-args"]
        if params_file is not None:
            args += ["--params-file", str(params_file)]
        for key, value in params.items():
            args += ["-p", f"{key}:={value}"]
        log = open(self.log_dir / f"{name}.log", "a")  # noqa: SIM115 (closed in stop)
        self._logs.append(log)
        self.procs[name] = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT)

    def restart(self, name: str, params_file: Path | None, params: dict[str, str]) -> None:
        """Stop one node (SIGINT, as Ctrl-C would) and start it again with other parameters."""
        proc = self.procs.pop(name)
        proc.send_signal(signal.SIGINT)
        _reap(proc)
        self.start(name, params_file, params)

    def dead(self) -> str:
        """Name and exit code of a node that stopped, '' while all run."""
        for name, proc in self.procs.items():
            if proc.poll() is not None:
                return f"{name} exited with code {proc.returncode} (log: {self.log_dir / name}.log)"
        return ""

    def stop(self) -> None:
        """SIGINT to every node at once (they shut down in parallel), then wait for each."""
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in self.procs.values():
            _reap(proc)
        for log in self._logs:
            log.close()


def _reap(proc: subprocess.Popen, timeout: float = 10.0) -> None:
    """Wait for a signalled node; kill it if it does not end within `timeout` s."""
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=timeout)
