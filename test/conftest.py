"""Session set-up shared by the test suite, and helpers for tests on a real ROS graph.

The ROS environment is fixed here, before anything imports rclpy: a private
ROS_DOMAIN_ID per test run (in the ranges Fast DDS can use on Linux: 1-101 and 215-232;
claimed with a lock file so that concurrent sessions on one machine never share one) and
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, so parallel runs do not see each other's nodes and
no traffic leaves the host (CERTGRASP_KEEP_DOMAIN=1 keeps a ROS_DOMAIN_ID you set). Node
processes started by tests inherit this environment (and the ROS wheels' LD_LIBRARY_PATH
bootstrap, which re-execs Python once per interpreter and is a no-op for children that
inherit it).
"""

from __future__ import annotations

import fcntl
import os
import tempfile

_DOMAINS = list(range(1, 102)) + list(range(215, 233))


def _claim_domain() -> tuple[int, object]:
    """A domain id no other test session on this machine holds (a lock file per id, kept
    for the whole session), starting from one derived from the pid."""
    start = os.getpid() % len(_DOMAINS)
    for k in range(len(_DOMAINS)):
        domain = _DOMAINS[(start + k) % len(_DOMAINS)]
        handle = open(
            os.path.join(tempfile.gettempdir(), f"certgrasp_ros_domain_{domain}.lock"), "w"
        )
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return domain, handle
    return _DOMAINS[start], None


if not (os.environ.get("CERTGRASP_KEEP_DOMAIN") and "ROS_DOMAIN_ID" in os.environ):
    _DOMAIN, _DOMAIN_LOCK = _claim_domain()
    os.environ["ROS_DOMAIN_ID"] = str(_DOMAIN)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")

import math  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

REPO = Path(__file__).resolve().parent.parent

# The 16 actuated YuMi joints a plan streams (arm joints in kinematic order 1,2,7,3,4,5,6),
# with their limits (rad, rad/s; gripper: m, m/s) from the published description.
YUMI_ARM = [
    ("1", -2.94087978961, 2.94087978961, 3.14159265359),
    ("2", -2.50454747661, 0.759218224618, 3.14159265359),
    ("7", -2.94087978961, 2.94087978961, 3.14159265359),
    ("3", -2.15548162621, 1.3962634016, 3.14159265359),
    ("4", -5.06145483078, 5.06145483078, 6.98131700798),
    ("5", -1.53588974176, 2.40855436775, 6.98131700798),
    ("6", -3.99680398707, 3.99680398707, 6.98131700798),
]
YUMI_LIMITS = {
    **{f"yumi_joint_{j}_{s}": (lo, hi, v) for s in "rl" for j, lo, hi, v in YUMI_ARM},
    "gripper_r_joint": (0.0, 0.025, 2.0),
    "gripper_l_joint": (0.0, 0.025, 2.0),
}
YUMI_JOINTS = list(YUMI_LIMITS)
START = [0.3, -1.2, -0.5, 0.4, 0.2, 0.6, 0.1, -0.3, -1.2, 0.5, 0.4, -0.2, 0.6, -0.1, 0.02, 0.02]


def fixture_urdf_text() -> str:
    """A minimal URDF with the YuMi joint names and limits (no geometry)."""
    links = ['<link name="base"/>'] + [f'<link name="l_{n}"/>' for n in YUMI_JOINTS]
    joints = []
    for n, (lo, hi, v) in YUMI_LIMITS.items():
        kind = "prismatic" if n.startswith("gripper") else "revolute"
        joints.append(
            f'<joint name="{n}" type="{kind}"><parent link="base"/><child link="l_{n}"/>'
            f'<axis xyz="0 0 1"/><limit lower="{lo}" upper="{hi}" velocity="{v}" effort="300"/>'
            "</joint>"
        )
    return '<robot name="yumi_fixture">' + "".join(links + joints) + "</robot>"


def fixture_trajectory(
    duration: float = 2.0, step: float = 0.1, amplitude: float = 0.15, start=START
) -> dict:
    """Plan-file `joint_trajectory`: a smooth 16-joint motion away from `start` (default
    START) and back half-way.

    Velocities stay far below the limits (peak about amplitude * pi / duration rad/s).
    """
    n_points = int(round(duration / step)) + 1
    points = []
    for k in range(n_points):
        t = k * step
        s = 0.5 - 0.5 * math.cos(math.pi * t / duration)  # 0 -> 1, zero speed at both ends
        q = [q0 + amplitude * s * (1 if i % 2 else -1) for i, q0 in enumerate(start[:14])]
        q += [start[14] - 0.01 * s, start[15] - 0.01 * s]
        points.append({"positions": q, "time_from_start": t})
    return {"joint_names": list(YUMI_JOINTS), "points": points}


@pytest.fixture(scope="session")
def fixture_urdf(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("robot") / "yumi_fixture.urdf"
    path.write_text(fixture_urdf_text())
    return path


@pytest.fixture(scope="session")
def ros_context():
    """rclpy initialised once for the session (in-process probe nodes share it)."""
    import rclpy

    rclpy.init(args=[])
    yield
    rclpy.try_shutdown()


class GraphProbe:
    """An in-process test node spinning in a background thread, with waiting helpers."""

    def __init__(self, name: str = "test_probe") -> None:
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        self.node = Node(name)
        # Single-threaded: rclpy's multi-threaded executor costs ~0.9 ms of CPU per message
        # here (0.4 ms single-threaded), too much for two 250 Hz streams on a loaded 2-core
        # machine: the probe fell more than the writers' one-second history behind.
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        # Entities created while the executor waits are only picked up when it wakes; a
        # 50 Hz no-op timer keeps it waking (a new client would otherwise never be served).
        self.node.create_timer(0.02, lambda: None)
        self.messages: dict[str, list] = {}
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def subscribe(self, msg_type, topic: str, qos=10) -> None:
        self.messages.setdefault(topic, [])

        def store(msg, topic=topic):
            with self._lock:
                self.messages[topic].append((time.monotonic(), msg))

        self.node.create_subscription(msg_type, topic, store, qos)

    def received(self, topic: str) -> list:
        with self._lock:
            return [m for _, m in self.messages.get(topic, [])]

    def latest(self, topic: str):
        got = self.received(topic)
        return got[-1] if got else None

    def call(self, srv_type, name: str, request=None, timeout: float = 30.0):
        client = self.node.create_client(srv_type, name)
        try:
            assert client.wait_for_service(timeout_sec=timeout), f"service {name} not available"
            future = client.call_async(request or srv_type.Request())
            deadline = time.monotonic() + timeout
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.01)
            assert future.done(), f"service {name} did not answer within {timeout} s"
            return future.result()
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        # stop spinning first (and wait for it), so that the node is really destroyed now and
        # not left half-alive, still subscribed, for the rest of the session
        self.executor.shutdown(timeout_sec=5.0)
        self._thread.join(timeout=5.0)
        self.executor.remove_node(self.node)
        self.node.destroy_node()


def wait_for(predicate: Callable[[], object], timeout: float = 30.0, what: str = "condition"):
    """Poll until `predicate()` is truthy (generous timeouts: the CI machine is loaded)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


REALTIME_NODES = {"executor_node", "mock_hardware_node"}


class NodeProcess:
    """A node started as `ros2 run` would: its own process, parameters on --ros-args."""

    def __init__(
        self,
        module: str,
        params: dict | None = None,
        log_dir: Path | None = None,
        extra_args: list[str] | None = None,
    ) -> None:
        args = [sys.executable, "-m", f"certgrasp_ros.nodes.{module}", "--ros-args"]
        params = dict(params or {})
        if module in REALTIME_NODES:
            # SCHED_FIFO streams (granted when the suite runs as root) would starve the
            # in-process probe, which runs at normal priority and then sees messages late.
            params.setdefault("realtime_priority", 0)
        if module == "executor_node":
            # Without SCHED_FIFO a loaded 2-core machine delays the mock's states by more
            # than the default watchdog's 20 ms now and then (seen: one abort in a 20 s
            # stream); the tests of the watchdog itself (test_issue19_*) set it to 5.
            params.setdefault("state_timeout_cycles", 50)
        for key, value in params.items():
            args += ["-p", f"{key}:={_param_text(value)}"]
        args += extra_args or []
        self.module = module
        self.log_path = (
            log_dir or Path("/tmp")
        ) / f"{module}_{os.getpid()}_{time.monotonic_ns()}.log"
        self._log = open(self.log_path, "w")  # noqa: SIM115 (closed in stop)
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT, cwd=REPO)

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def kill(self) -> None:
        if self.alive():
            self.proc.kill()
            self.proc.wait(timeout=10)

    def stop(self) -> int | None:
        if self.alive():
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        self._log.close()
        return self.proc.returncode


def _param_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return "[" + ",".join(_param_text(v) for v in value) + "]"
    if isinstance(value, str):
        return f"'{value}'" if value else "''"
    return repr(value)


@pytest.fixture
def probe(ros_context):
    p = GraphProbe()
    yield p
    p.close()


@pytest.fixture
def node_procs(tmp_path):
    """Start node processes; all are stopped (SIGINT, then kill) at teardown."""
    started: list[NodeProcess] = []

    def start(module: str, params: dict | None = None, **kw) -> NodeProcess:
        proc = NodeProcess(module, params, log_dir=tmp_path, **kw)
        started.append(proc)
        return proc

    yield start
    for proc in reversed(started):
        proc.stop()
        # shown by pytest only when the test failed: what each node said
        print(f"----- {proc.module} (exit {proc.proc.returncode}) -----\n{proc.output()}")


def certificate_naming(joint_trajectory: dict, certified: bool = True) -> dict:
    """A plan-file certificate that names this trajectory (its digest, the 250 Hz samples),
    as the verifier writes it for a trajectory that follows the certified finger paths."""
    from certgrasp_ros.execution import trajectory_digest, trajectory_from_plan

    digest = trajectory_digest(trajectory_from_plan({"joint_trajectory": joint_trajectory}))
    return {
        "certified": certified,
        "reasons": [],
        "trajectory_matches_fingers": certified,
        "trajectory": {"sha256": digest, "rate_hz": 250.0},
    }


def publish_plan(
    probe: GraphProbe, joint_trajectory: dict, certified: bool = True, named: dict | None = None
):
    """Publish a plan on the planner's latched topics (trajectory + certificate, same stamp);
    the certificate names `named` (default: this very trajectory).

    Returns the publishers (keep them alive: latched messages live in the publisher).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

    from certgrasp_ros.execution import trajectory_from_plan
    from certgrasp_ros.nodes.node_support import LATCHED_QOS
    from certgrasp_ros.ros_messages import certificate_msg, joint_trajectory_msg

    stamp = probe.node.get_clock().now().to_msg()
    traj = trajectory_from_plan({"joint_trajectory": joint_trajectory})
    pubs = (
        probe.node.create_publisher(
            JointTrajectoryMsg, "/certified_grasp/joint_trajectory", LATCHED_QOS
        ),
        probe.node.create_publisher(DiagnosticArray, "/certified_grasp/certificate", LATCHED_QOS),
    )
    certificate = certificate_naming(named or joint_trajectory, certified)
    pubs[1].publish(certificate_msg({"certificate": certificate}, stamp))
    pubs[0].publish(joint_trajectory_msg(traj, stamp))
    return pubs


# A 10 cm square squeezed by a pinwheel of four fingers from 2 mm outside a form-closure
# grasp: the verifier certifies it. Each YuMi gripper takes the two fingers at one corner
# (right hand bottom right, left hand top left, so the arms do not cross and the gripper
# bodies stay apart). Opened by `spread` x 2 mm instead, the fingers no longer cage the
# square: not certified.
SQUARE_A, SQUARE_R, SQUARE_ALONG = 0.05, 0.004, 0.025


def fixture_plan(certified: bool = True, steps: int = 5, duration: float = 2.0) -> dict:
    """A plan-file dict (DESIGN §6) with waypoints and a synthetic YuMi joint trajectory."""
    import numpy as np

    a, r, s = SQUARE_A, SQUARE_R, SQUARE_ALONG
    grasp = np.array([[s, -(a + r)], [a + r, -s], [-s, a + r], [-(a + r), s]])
    normals = np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    spread = 0.002 if certified else 0.03
    fractions = np.linspace(1.0, 0.0, steps) ** 1.5
    waypoints = np.array([grasp + f * spread * normals for f in fractions])
    return {
        "format": "certgrasp-plan/1",
        "object": {"name": "square", "pieces": [[[-a, -a], [a, -a], [a, a], [-a, a]]]},
        "finger_radius": r,
        "goal": [0.0, 0.0, 0.0],
        "waypoints": waypoints.tolist(),
        "limit_orientations": [[-0.1, 0.1]] * steps,
        "certificate": {"certified": certified, "reasons": []},
        "solver": {"solver": "fixture", "status": "hand-made", "solve_time_s": 0.0},
        "joint_trajectory": fixture_trajectory(duration=duration),
        "grasp_frame": {"xyz": [0.4, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]},
        "robot": "yumi",
    }


def with_yumi_trajectory(plan: dict) -> dict:
    """The plan with the YuMi joint trajectory of its waypoints instead of the synthetic one
    (a plan file's trajectory must follow its finger paths to be certified)."""
    from certgrasp_ros.robot.joint_trajectory import plan_joint_trajectory

    return plan_joint_trajectory({k: v for k, v in plan.items() if k != "joint_trajectory"}, "yumi")


def forged_trajectory(plan: dict, joint: str = "yumi_joint_1_r", offset: float = 0.3) -> dict:
    """A copy of the plan whose trajectory has `offset` added to one joint after its first
    point (waypoints and certificate untouched): the issue-19 forgery."""
    import copy

    out = copy.deepcopy(plan)
    jt = out["joint_trajectory"]
    j = jt["joint_names"].index(joint)
    for point in jt["points"][1:]:
        point["positions"][j] += offset
    return out


@pytest.fixture(scope="session")
def plan_files(tmp_path_factory) -> dict[str, Path]:
    """Plan files on disk: 'certified' (with its YuMi trajectory), 'uncertified' (synthetic
    trajectory), 'long' (more steps: slower to verify) and 'forged' (the certified one with
    a joint trajectory that leaves its finger paths)."""
    import json

    root = tmp_path_factory.mktemp("plans")
    certified = with_yumi_trajectory(fixture_plan(True, duration=1.0))
    plans = {
        "certified": certified,
        "uncertified": fixture_plan(False),
        "long": with_yumi_trajectory(fixture_plan(True, steps=25)),
        "forged": forged_trajectory(certified),
    }
    paths = {}
    for name, plan in plans.items():
        paths[name] = root / f"{name}.json"
        paths[name].write_text(json.dumps(plan))
    return paths


def set_remote_parameters(probe: GraphProbe, node: str, values: dict, timeout: float = 30.0):
    """Set parameters of another node through its set_parameters service (like `ros2 param set`).

    Returns the list of rcl_interfaces/SetParametersResult, one per parameter.
    """
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    request = SetParameters.Request()
    request.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
    return probe.call(SetParameters, f"/{node}/set_parameters", request, timeout).results
