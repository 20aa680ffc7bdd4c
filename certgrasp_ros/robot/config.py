"""Robot configuration: everything that makes one dual-arm robot different from another.

The kinematics, reachability, IK and trajectory code never names a robot; it reads a
`RobotConfig` loaded from `config/<robot>.yaml` (YuMi, Baxter, ...). A robot is a URDF plus
two arms, each arm a list of joints, one gripper joint, a gripper frame and the two frames
whose origins are the point fingers. Bad files raise `InputError` naming the problem.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import site
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import yaml

from certgrasp_ros.errors import InputError
from certgrasp_ros.file_io import read_text
from certgrasp_ros.paths import config_path, urdf_path

_ERD_SCHEME = "example-robot-data://"


@dataclass(frozen=True)
class ArmConfig:
    """One arm: joints in kinematic order, its gripper and the planner fingers it carries.

    `jaw_tips` are two frames (jaw a, jaw b) whose origins are the point fingers;
    `planner_fingers` = (i, j) says planner finger i is held by jaw a and finger j by jaw b.
    The gripper yaw psi is the direction from finger i to finger j in the grasp plane.
    """

    name: str
    joints: tuple[str, ...]
    gripper_joint: str
    gripper_frame: str
    jaw_tips: tuple[str, str]
    planner_fingers: tuple[int, int]
    finger_direction: tuple[float, float, float]  # finger axis (base -> free end), gripper frame
    seed: tuple[float, ...]
    preferred: tuple[float, ...]
    reach_x: tuple[float, float] | None = None  # optional per-arm limits of the sampled grid
    reach_y: tuple[float, float] | None = None


@dataclass(frozen=True)
class ReachSampling:
    """Grid over the grasp plane on which reachability is sampled (grasp-frame metres)."""

    x: tuple[float, float]
    y: tuple[float, float]
    step: float
    validation_samples: int
    cache: str  # shipped default, a file name under config/


@dataclass(frozen=True)
class IKSettings:
    """Damped least squares settings. Tolerances are what 'converged' means."""

    damping: float
    max_iterations: int
    tol_position: float  # m
    tol_rotation: float  # rad
    posture_gain: float
    joint_margin: float  # rad kept away from each joint limit
    max_step: float  # rad per iteration, per joint


@dataclass(frozen=True)
class TrajectorySettings:
    """How plan waypoints become timed joint points."""

    cartesian_step: float  # m: max finger travel between consecutive joint points
    accel_time: float  # s: ramp time of the trapezoidal profile per segment
    position_tolerance: float  # m: FK vs planned finger position
    vertical_tolerance: float  # rad: finger axis vs grasp-plane normal
    interpolation_tolerance: float  # m: joint-space midpoints vs straight finger segment


@dataclass(frozen=True)
class CollisionSettings:
    """Which shapes stand for the robot's links in the collision check.

    `hulls` names a file of convex hulls (vertices per shape name, in link frames); `links`
    maps each arm to {shape name: URDF link}; `urdf_links` (per arm) and `static` (the body)
    are URDF links whose own collision geometry is used. Every arm shape is checked against
    the other arm's, the static links and the table, keeping `clearance` (m)."""

    hulls: Path
    links: dict[str, dict[str, str]]
    urdf_links: dict[str, tuple[str, ...]]
    static: tuple[str, ...]
    clearance: float


@dataclass(frozen=True)
class RobotConfig:
    """A dual-arm robot as configuration. All lengths in metres, angles in radians."""

    name: str
    urdf: Path
    base_frame: str
    table_z: float
    grasp_xyz: tuple[float, float, float]
    grasp_rpy: tuple[float, float, float]
    finger_radius: float
    finger_length: float
    approach_height: float
    velocity_scale: float
    stream_rate_hz: float
    # m: polygon in the tool frame (x along the closing axis), or "collision": the gripper's
    # collision hull seen from above (robot/footprint.py)
    gripper_footprint: tuple[tuple[float, float], ...] | str
    hand_clearance: float  # m, between the two grippers' footprints
    yaw_candidates: tuple[float, ...]  # rad: centres of the yaw sectors
    opening_margin: float
    arms: tuple[ArmConfig, ...]
    locked_joints: dict[str, float] = field(default_factory=dict)
    yaw_half_width: float = 0.0  # rad: half-width of each yaw sector
    # rad, grasp frame: axes along which the second arm's hand may be apart from the first's
    hand_separation: tuple[float, ...] | None = None
    reach: ReachSampling | None = None
    ik: IKSettings | None = None
    trajectory: TrajectorySettings | None = None
    collision: CollisionSettings | None = None
    source: Path | None = None

    def arm(self, name: str) -> ArmConfig:
        for arm in self.arms:
            if arm.name == name:
                return arm
        raise InputError(f"robot {self.name!r} has no arm {name!r}")

    def fingerprint(self) -> str:
        """Hash of the URDF text and of every setting reachability depends on: the key of
        cached reach regions (editing e.g. velocity limits does not invalidate them)."""
        relevant = {
            "base_frame": self.base_frame,
            "grasp": [self.grasp_xyz, self.grasp_rpy],
            "approach_height": self.approach_height,
            "yaw_candidates": self.yaw_candidates,
            "arms": [asdict(a) for a in self.arms],
            "locked": self.locked_joints,
            "reach": None if self.reach is None else asdict(self.reach),
            "ik": None if self.ik is None else asdict(self.ik),
        }
        digest = hashlib.sha256(self.urdf.read_bytes())
        digest.update(json.dumps(relevant, sort_keys=True).encode())
        return digest.hexdigest()[:16]


def example_robot_data_dirs() -> list[Path]:
    """Where example-robot-data's `robots/` may live: a pip (cmeel) install or a ROS install.

    The PyPI wheel installs no importable Python module; its data sit under
    `site-packages/cmeel.prefix/share/example-robot-data/robots`.
    """
    candidates: list[Path] = []
    for sp in [*site.getsitepackages(), site.getusersitepackages(), *sys.path]:
        candidates.append(Path(sp) / "cmeel.prefix" / "share" / "example-robot-data" / "robots")
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / "share" / "example-robot-data" / "robots")
    candidates.append(Path("/opt/openrobots/share/example-robot-data/robots"))
    seen: list[Path] = []
    for c in candidates:
        if c.is_dir() and c not in seen:
            seen.append(c)
    return seen


def resolve_urdf(spec: str, relative_to: Path | None = None) -> Path:
    """A URDF path from a config entry: `example-robot-data://<rel>`, a package URDF name,
    or a path (relative to the config file's directory)."""
    if spec.startswith(_ERD_SCHEME):
        rel = spec[len(_ERD_SCHEME) :]
        for root in example_robot_data_dirs():
            if (root / rel).is_file():
                return root / rel
        raise InputError(f"URDF {spec!r} not found: is example-robot-data installed?")
    path = Path(spec).expanduser()
    if not path.is_absolute():
        if urdf_path(spec).is_file():
            return urdf_path(spec)
        if relative_to is not None and (relative_to / path).is_file():
            return relative_to / path
    if not path.is_file():
        raise InputError(f"URDF {spec!r} not found")
    return path


def load_robot_config(robot: str | Path | RobotConfig) -> RobotConfig:
    """Load `config/<robot>.yaml` (a robot name) or a YAML file path; pass configs through."""
    if isinstance(robot, RobotConfig):
        return robot
    text = str(robot)
    path = Path(text).expanduser()
    if not (path.suffix in (".yaml", ".yml") and path.is_file()):
        path = config_path(f"{text}.yaml")
    if not path.is_file():
        raise InputError(f"unknown robot {text!r}: no config/{text}.yaml and no such file")
    content = read_text(path, "robot config")
    try:
        raw = yaml.safe_load(content)
    except RecursionError:
        raise InputError(f"{path}: nests too deeply") from None
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: not valid YAML ({exc.__class__.__name__})") from None
    if not isinstance(raw, dict):
        raise InputError(f"{path}: expected a mapping at the top level")
    return _parse(raw, path)


def _get(raw: dict, key: str, where: Path):
    if key not in raw:
        raise InputError(f"{where}: missing key {key!r}")
    return raw[key]


def _floats(value, n: int | None, what: str, where: Path) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InputError(f"{where}: {what} must be numbers") from None
    if n is not None and arr.size != n:
        raise InputError(f"{where}: {what} must have {n} numbers, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{where}: {what} must be finite")
    return tuple(float(v) for v in arr)


def _footprint(raw, where: Path) -> tuple[tuple[float, float], ...] | str:
    """[length, width] (a rectangle), [[x, y], ...] (a convex polygon) or "collision"."""
    if raw == "collision":
        return raw
    what = "gripper_footprint must be [length, width], [[x, y], ...] or 'collision' (m)"
    try:
        arr = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{where}: {what}") from None
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{where}: gripper_footprint must be finite")
    if arr.shape == (2,) and arr.min() >= 0:
        hl, hw = 0.5 * float(arr[0]), 0.5 * float(arr[1])
        return ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))
    if arr.ndim == 2 and arr.shape[1] == 2 and len(arr) >= 3:
        return tuple((float(x), float(y)) for x, y in arr)
    raise InputError(f"{where}: {what}")


def _collision(raw, where: Path) -> CollisionSettings | None:
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise InputError(f"{where}: 'collision' must be a mapping")
    hulls = Path(str(_get(raw, "hulls", where)))
    if not hulls.is_absolute():
        hulls = where.parent / hulls
    links = _get(raw, "links", where)
    if not isinstance(links, dict) or not all(isinstance(v, dict) for v in links.values()):
        raise InputError(f"{where}: collision.links must map each arm to {{shape: link}}")
    clearance = float(raw.get("clearance", 0.0))
    if not math.isfinite(clearance) or clearance < 0:
        raise InputError(f"{where}: collision.clearance must be >= 0 (m)")
    return CollisionSettings(
        hulls=hulls,
        links={str(arm): {str(k): str(v) for k, v in m.items()} for arm, m in links.items()},
        urdf_links={
            str(arm): tuple(str(x) for x in v) for arm, v in (raw.get("urdf_links") or {}).items()
        },
        static=tuple(str(s) for s in raw.get("static", [])),
        clearance=clearance,
    )


def _arms(raw: dict, where: Path) -> tuple[ArmConfig, ...]:
    """The two arms, each driving two planner fingers; 0..3 used once each."""
    raw_arms = _get(raw, "arms", where)
    if not isinstance(raw_arms, dict) or len(raw_arms) != 2:
        raise InputError(f"{where}: 'arms' must map exactly two arm names to arm settings")
    arms = [_arm(arm_name, a, where) for arm_name, a in raw_arms.items()]
    used = sorted(i for arm in arms for i in arm.planner_fingers)
    if used != list(range(len(used))):
        raise InputError(
            f"{where}: planner_fingers of both arms must be 0..{len(used) - 1}, each once"
        )
    return tuple(arms)


def _arm(arm_name, a: dict, where: Path) -> ArmConfig:
    joints = tuple(str(j) for j in _get(a, "joints", where))
    tips = tuple(str(t) for t in _get(a, "jaw_tips", where))
    fingers = tuple(int(i) for i in _get(a, "planner_fingers", where))
    if len(tips) != 2 or len(fingers) != 2:
        raise InputError(
            f"{where}: arm {arm_name}: jaw_tips and planner_fingers need 2 entries each"
        )
    return ArmConfig(
        name=str(arm_name),
        joints=joints,
        gripper_joint=str(_get(a, "gripper_joint", where)),
        gripper_frame=str(_get(a, "gripper_frame", where)),
        jaw_tips=(tips[0], tips[1]),
        planner_fingers=(fingers[0], fingers[1]),
        finger_direction=_floats(
            a.get("finger_direction", [0, 0, 1]), 3, "finger_direction", where
        ),
        seed=_floats(_get(a, "seed", where), len(joints), f"arm {arm_name} seed", where),
        preferred=_floats(
            a.get("preferred", a["seed"]), len(joints), f"arm {arm_name} preferred", where
        ),
        reach_x=_floats(a["reach_x"], 2, "reach_x", where) if "reach_x" in a else None,
        reach_y=_floats(a["reach_y"], 2, "reach_y", where) if "reach_y" in a else None,
    )


def _reach(reach: dict | None, robot, where: Path) -> ReachSampling | None:
    if reach is None:
        return None
    return ReachSampling(
        x=_floats(reach["x"], 2, "reach.x", where),
        y=_floats(reach["y"], 2, "reach.y", where),
        step=float(reach["step"]),
        validation_samples=int(reach.get("validation_samples", 200)),
        cache=str(reach.get("cache", f"reach_{robot}.json")),
    )


def _ik(ik: dict) -> IKSettings:
    return IKSettings(
        damping=float(ik.get("damping", 1e-3)),
        max_iterations=int(ik.get("max_iterations", 200)),
        tol_position=float(ik.get("tol_position", 1e-5)),
        tol_rotation=float(ik.get("tol_rotation", 1e-4)),
        posture_gain=float(ik.get("posture_gain", 0.05)),
        joint_margin=float(ik.get("joint_margin", 0.02)),
        max_step=float(ik.get("max_step", 0.3)),
    )


def _trajectory(traj: dict) -> TrajectorySettings:
    return TrajectorySettings(
        cartesian_step=float(traj.get("cartesian_step", 0.002)),
        accel_time=float(traj.get("accel_time", 0.2)),
        position_tolerance=float(traj.get("position_tolerance", 0.001)),
        vertical_tolerance=float(np.deg2rad(traj.get("vertical_tolerance_deg", 2.0))),
        interpolation_tolerance=float(traj.get("interpolation_tolerance", 0.001)),
    )


def _parse(raw: dict, where: Path) -> RobotConfig:
    arms = _arms(raw, where)
    grasp = _get(raw, "grasp_frame", where)
    cfg = RobotConfig(
        name=str(_get(raw, "robot", where)),
        urdf=resolve_urdf(str(_get(raw, "urdf", where)), where.parent),
        base_frame=str(_get(raw, "base_frame", where)),
        table_z=float(_get(raw, "table_z", where)),
        grasp_xyz=_floats(_get(grasp, "xyz", where), 3, "grasp_frame.xyz", where),
        grasp_rpy=_floats(_get(grasp, "rpy", where), 3, "grasp_frame.rpy", where),
        finger_radius=float(_get(raw, "finger_radius", where)),
        finger_length=float(_get(raw, "finger_length", where)),
        approach_height=float(_get(raw, "approach_height", where)),
        velocity_scale=float(_get(raw, "velocity_scale", where)),
        stream_rate_hz=float(_get(raw, "stream_rate_hz", where)),
        gripper_footprint=_footprint(_get(raw, "gripper_footprint", where), where),
        hand_clearance=float(_get(raw, "hand_clearance", where)),
        yaw_candidates=_floats(_get(raw, "yaw_candidates", where), None, "yaw_candidates", where),
        yaw_half_width=math.radians(float(raw.get("yaw_sector_half_width_deg", 0.0))),
        hand_separation=None
        if raw.get("hand_separation_deg") is None
        else tuple(
            math.radians(v)
            for v in _floats(raw["hand_separation_deg"], None, "hand_separation_deg", where)
        ),
        opening_margin=float(raw.get("opening_margin", 0.0)),
        arms=arms,
        locked_joints={str(k): float(v) for k, v in (raw.get("locked_joints") or {}).items()},
        reach=_reach(raw.get("reach"), raw["robot"], where),  # "robot" read above: present
        ik=_ik(raw.get("ik", {})),
        trajectory=_trajectory(raw.get("trajectory", {})),
        collision=_collision(raw.get("collision"), where),
        source=where,
    )
    if not cfg.yaw_candidates:
        raise InputError(f"{where}: yaw_candidates must not be empty")
    for value, what in (
        (cfg.finger_radius, "finger_radius"),
        (cfg.velocity_scale, "velocity_scale"),
        (cfg.stream_rate_hz, "stream_rate_hz"),
    ):
        if value <= 0:
            raise InputError(f"{where}: {what} must be positive")
    if not cfg.velocity_scale <= 1.0:
        raise InputError(f"{where}: velocity_scale must be at most 1 (a fraction of URDF limits)")
    return cfg
