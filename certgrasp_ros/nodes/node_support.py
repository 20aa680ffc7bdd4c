"""What every certgrasp node shares: parameter declaration, QoS profiles and `main()`.

The parameters themselves are tables in nodes/parameters.py (plain, for the tests and the
docs); `declare_all` turns a table into declared parameters.

`run_node` follows the Jazzy rclpy idiom (init + try/except/finally; the `with rclpy.init()`
form is reported to fail on Jazzy) and turns a user mistake at start-up (bad parameter,
missing file) into one line and exit code 2 instead of a traceback.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable, Mapping, Sequence

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from certgrasp_ros.errors import InputError
from certgrasp_ros.nodes.parameters import FromConfig, ParamSpec, Unset

#: Latched outputs (the plan): late subscribers still get the last message.
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: Joint states and joint commands: reliable, with one second of history at 250 Hz. A
#: reliable KEEP_LAST writer overwrites samples a slow reader has not acknowledged yet, so
#: with ros2_control's depth of 10 a recorder or monitor that lags 40 ms loses messages.
STREAM_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=250,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def declare(
    node: Node,
    name: str,
    default: object,
    description: str,
    *,
    low: float | None = None,
    high: float | None = None,
    read_only: bool = False,
    constraints: str = "",
):
    """Declare a parameter with a descriptor (rclpy enforces the range on every set)."""
    desc = ParameterDescriptor(
        description=description, read_only=read_only, additional_constraints=constraints
    )
    if low is not None and high is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        elif isinstance(default, float):
            desc.floating_point_range = [
                FloatingPointRange(from_value=float(low), to_value=float(high))
            ]
    return node.declare_parameter(name, default, desc).value


def declare_all(
    node: Node, specs: Sequence[ParamSpec], defaults: Mapping[str, object] | None = None
) -> dict[str, object]:
    """Declare a node's parameter table in order; name -> value (given or default).

    `defaults` supplies the FromConfig defaults, read at start-up; a callable there is called
    with the values declared so far (a default that depends on an earlier parameter). An
    Unset default declares the parameter by type only: its value is None unless given.
    """
    values: dict[str, object] = {}
    for spec in specs:
        default = spec.default
        if isinstance(default, FromConfig):
            default = (defaults or {})[spec.name]
            if callable(default):
                default = default(values)
        elif isinstance(default, Unset):
            default = Parameter.Type[default.type.upper()]
        values[spec.name] = declare(
            node,
            spec.name,
            default,
            spec.description,
            low=spec.low,
            high=spec.high,
            read_only=spec.read_only,
            constraints=spec.constraints,
        )
    return values


def make_realtime(priority: int, logger) -> bool:
    """SCHED_FIFO for this process's threads: the calling (stream) thread at `priority`, the
    others (rclpy executor, DDS) one below, so that none of them is preempted by ordinary
    load while holding the GIL the stream thread needs (priority inversion). Like
    ros2_control's controller manager: tried, and a warning if not permitted."""
    try:
        me = threading.get_native_id()
        for tid in map(int, os.listdir("/proc/self/task")):
            level = priority if tid == me else max(priority - 1, 1)
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(level))
    except (PermissionError, OSError, AttributeError) as exc:
        logger.warning(f"realtime_priority {priority} not granted ({exc}): normal scheduling")
        return False
    return True


def run_node(
    factory: Callable[[], Node], args: Sequence[str] | None = None, threads: int = 1, name: str = ""
) -> int:
    """Create the node, spin until Ctrl-C / SIGTERM / shutdown, clean up; exit code."""
    rclpy.init(args=list(args) if args is not None else sys.argv)
    node = None
    code = 0
    try:
        node = factory()
        if threads > 1:
            executor = MultiThreadedExecutor(num_threads=threads)
            executor.add_node(node)
            executor.spin()
        else:
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (InputError, ParameterException) as exc:
        print(f"{name or getattr(factory, '__name__', 'node')}: error: {exc}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code
