"""The planner node's worker process: it runs `plan_request.run_job` for /plan_grasp.

The planner node never plans on its own threads: CasADi/HiGHS and the verifier hold the GIL
for seconds, which would freeze the node (no "busy" answers, no parameter services). A
separate process (spawned, never forked from a process with DDS threads) runs the job; a
call that outlives its time limit is ended by killing that process, so the time limit
bounds every call. The process stays warm between calls (imports paid once). It is not
daemonic, so the planner may run two attempts at once in processes of its own, as the CLI
does; it leads its own process group, and stopping it kills the whole group, so a killed
call leaves no solver running.
"""

from __future__ import annotations

import atexit
import multiprocessing
import os
import signal
import traceback
from dataclasses import asdict

from certgrasp_ros.errors import InputError
from certgrasp_ros.plan_request import PlanRequest, run_job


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
