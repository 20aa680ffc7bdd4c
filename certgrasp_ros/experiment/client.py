"""A ROS client of a running certgrasp graph: latest messages, service calls, waits.

Waits end with NotCertifiedError when the time is up or a node of the graph died, so that a
command-line run says in one line what it was waiting for.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from certgrasp_ros.errors import NotCertifiedError


class GraphClient:
    """One rclpy node spinning in a thread; `latest[topic]` is (message, arrival monotonic)."""

    def __init__(self, name: str, deadline: float, dead: Callable[[], str] = lambda: "") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.deadline = deadline
        self.dead = dead
        rclpy.init(args=[])
        self.node = rclpy.create_node(name)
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
                raise NotCertifiedError(f"timed out waiting for {what}")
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
