"""A ROS client of a running certgrasp graph: latest messages, service calls, waits.

Waits end with NotCertifiedError when the time is up or a node of the graph died, so that a
command-line run says in one line what it was waiting for. Used by `certgrasp experiment`
and `certgrasp demo`; the node processes themselves are certgrasp_ros.graph_launcher's.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from certgrasp_ros.errors import NotCertifiedError


class GraphClient:
    """One rclpy node spinning in a thread; `latest[topic]` is (message, arrival monotonic)."""

    def __init__(
        self,
        name: str,
        deadline: float,
        dead: Callable[[], str] = lambda: "",
        timed_out: str = "timed out",
    ) -> None:
        """`deadline`: time.monotonic() at which every wait gives up; `dead`: why the graph
        cannot answer any more ('' while it can); `timed_out`: how a wait past the deadline
        begins its message (followed by "waiting for <what>")."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.deadline = deadline
        self.dead = dead
        self.timed_out = timed_out
        rclpy.init(args=[])
        self.node = rclpy.create_node(name)
        # single-threaded: half the CPU per message of rclpy's multi-threaded executor, which
        # matters for a recorder's two 250 Hz streams on a small machine
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.latest: dict[str, tuple[object, float]] = {}
        # clients are kept: destroying one while the executor spins in another thread races
        self._clients: dict[str, object] = {}
        self.node.create_timer(0.05, lambda: None)  # keeps the executor waking for new clients
        self._spinner = threading.Thread(target=self.executor.spin, daemon=True)
        self._spinner.start()

    def keep(self, msg_type, topic: str, qos=10) -> None:
        def store(msg) -> None:
            self.latest[topic] = (msg, time.monotonic())

        self.node.create_subscription(msg_type, topic, store, qos)

    def status(self, topic: str) -> dict[str, str]:
        """Key/values of the first status of the latest DiagnosticArray kept from `topic`,
        with its text under "message"; {} before one arrived."""
        from certgrasp_ros.ros_messages import status_values

        msg, _ = self.latest.get(topic, (None, 0.0))
        if msg is None:
            return {}
        values = status_values(msg)
        values["message"] = msg.status[0].message if msg.status else ""
        return values

    def wait(self, predicate: Callable[[], object], what: str, timeout: float | None = None):
        """Poll until predicate() is truthy; its value."""
        end = self.deadline if timeout is None else min(self.deadline, time.monotonic() + timeout)
        while True:
            value = predicate()
            if value:
                return value
            if self.dead():
                raise NotCertifiedError(f"{self.dead()} while waiting for {what}")
            if not self._spinner.is_alive():
                raise NotCertifiedError(f"this client stopped spinning while waiting for {what}")
            if time.monotonic() > end:
                raise NotCertifiedError(f"{self.timed_out} waiting for {what}")
            time.sleep(0.02)

    def call(self, name: str, srv_type=None):
        """Call a std_srvs/Trigger (or `srv_type`) service once it is there."""
        if srv_type is None:
            from std_srvs.srv import Trigger as srv_type
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        self.wait(client.service_is_ready, f"the service {name}")
        future = client.call_async(srv_type.Request())
        self.wait(future.done, f"the answer of {name}")
        return future.result()

    def now_s(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def close(self) -> None:
        import rclpy

        self.executor.shutdown(timeout_sec=5.0)
        self._spinner.join(timeout=5.0)  # destroy only after spinning really stopped
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        rclpy.try_shutdown()
