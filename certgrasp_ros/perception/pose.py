"""From tag poses in the camera to the object's planar pose (x, y, θ) in the grasp frame.

Chain of frames (names say which frame a quantity is in, `base_T_camera` = pose of the
camera optical frame expressed in the base frame):

    base_T_object = base_T_camera · camera_T_tag · inv(object_T_tag)
    grasp_T_object = inv(base_T_grasp) · base_T_object  →  (x, y, θ) on the grasp plane

`object_T_tag` is where the tag is printed on the object (config `tag_pose_in_object`),
`base_T_camera` the camera extrinsics and `base_T_grasp` the grasp plane (table surface)
from the robot config `config/yumi.yaml` (`grasp_frame`) or, failing that, apriltag.yaml.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from certgrasp_ros.errors import InputError
from certgrasp_ros.file_io import read_text
from certgrasp_ros.paths import config_path
from certgrasp_ros.perception.detection import (
    DetectorSettings,
    RejectedTag,
    TagDetection,
    TagTable,
)
from certgrasp_ros.rotations import rotation_from_rpy, rpy_from_rotation  # noqa: F401 (re-exported)


def transform(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 homogeneous transform from a translation and URDF roll-pitch-yaw."""
    T = np.eye(4)
    T[:3, :3] = rotation_from_rpy(rpy)
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


def invert(T: np.ndarray) -> np.ndarray:
    Ti = np.eye(4)
    Ti[:3, :3] = T[:3, :3].T
    Ti[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return Ti


def planar_pose(frame_T_object: np.ndarray) -> tuple[float, float, float]:
    """(x, y, θ) of an object frame projected onto the frame's xy plane.

    θ is the heading of the object's x axis projected onto the plane, so a slightly tilted
    object (tag not flat) still gets its in-plane rotation.
    """
    x_axis = frame_T_object[:3, 0]
    return (
        float(frame_T_object[0, 3]),
        float(frame_T_object[1, 3]),
        float(math.atan2(x_axis[1], x_axis[0])),
    )


def planar_transform(x: float, y: float, theta: float, z: float = 0.0) -> np.ndarray:
    """4x4 transform of a planar pose (rotation about z)."""
    return transform((x, y, z), (0.0, 0.0, theta))


def look_at(eye, target, up=(1.0, 0.0, 0.0)) -> np.ndarray:
    """base_T_camera of an optical frame (z forward, x right, y down) at `eye` aiming at `target`.

    `up` is the base-frame direction that should appear at the top of the image.
    """
    eye, target, up = (np.asarray(v, dtype=float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)  # image right = forward × up
    if np.linalg.norm(x) < 1e-9:
        raise InputError("look_at: 'up' is parallel to the viewing direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)  # image down
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = eye
    return T


@dataclass(frozen=True)
class ObjectTag:
    """Which tag marks an object and where it is printed on it."""

    object_name: str
    tag_id: int
    object_T_tag: np.ndarray  # 4x4, the tag frame in the object frame


@dataclass
class PerceptionConfig:
    """Everything the perception pipeline needs besides the image and the intrinsics."""

    detector: DetectorSettings
    tags: TagTable
    base_T_camera: np.ndarray
    base_T_grasp: np.ndarray
    objects: dict[str, ObjectTag]
    base_frame: str = "yumi_base_link"
    camera_frame: str = "camera_color_optical_frame"
    camera_info_file: str | None = None
    grasp_frame_source: str = ""
    rectified: bool = False
    source: str = ""
    extra: dict = field(default_factory=dict)

    def object_tag(self, name: str | None) -> ObjectTag:
        """The named object, or the only one when no name is given."""
        if name is None:
            if len(self.objects) != 1:
                raise InputError(
                    f"several objects configured ({', '.join(sorted(self.objects))}): name one"
                )
            return next(iter(self.objects.values()))
        if name not in self.objects:
            known = ", ".join(sorted(self.objects)) or "none"
            raise InputError(f"object {name!r} has no tag in {self.source} (configured: {known})")
        return self.objects[name]


def _pose_entry(doc: dict, key: str, source: str) -> np.ndarray:
    entry = doc.get(key)
    if not isinstance(entry, dict):
        raise InputError(f"{source}: '{key}' must be a mapping with xyz and rpy")
    try:
        xyz = [float(v) for v in entry.get("xyz", [0.0, 0.0, 0.0])]
        rpy = [float(v) for v in entry.get("rpy", [0.0, 0.0, 0.0])]
    except (TypeError, ValueError):
        raise InputError(f"{source}: '{key}' xyz/rpy must be numbers") from None
    if len(xyz) != 3 or len(rpy) != 3:
        raise InputError(f"{source}: '{key}' needs 3 xyz and 3 rpy values")
    return transform(xyz, rpy)


def _read_yaml(path: Path) -> dict:
    text = read_text(path, "file")
    try:  # the C loader when there is one: ~10x faster on apriltag.yaml
        doc = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except RecursionError:
        raise InputError(f"{path} nests too deeply") from None
    except yaml.YAMLError:
        raise InputError(f"{path} is not valid YAML") from None
    if not isinstance(doc, dict):
        raise InputError(f"{path} must hold a mapping")
    return doc


def _gamma_entry(value, source: str) -> float | None:
    """`gamma`: absent, null or "auto" = estimated by the detector; else a number."""
    if value is None or (isinstance(value, str) and value.strip().lower() == "auto"):
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(f"{source}: gamma must be a number or auto, got {value!r}") from None


def grasp_frame_from_robot_config(path: Path | None = None) -> np.ndarray | None:
    """base_T_grasp from config/yumi.yaml's `grasp_frame` ({xyz, rpy}) when the file has one."""
    path = path or config_path("yumi.yaml")
    if not path.is_file():
        return None
    doc = _read_yaml(path)
    if "grasp_frame" not in doc:
        return None
    return _pose_entry(doc, "grasp_frame", str(path))


def load_perception_config(
    path: str | Path | None = None, *, robot_config: str | Path | None = None
) -> PerceptionConfig:
    """Read config/apriltag.yaml (or `path`); the grasp frame prefers the robot config's.

    `robot_config`: the robot config whose `grasp_frame` wins (default config/yumi.yaml);
    "none" uses this file's `grasp_frame` (tests and recordings that must not depend on
    the robot's current calibration).
    """
    path = Path(path) if path is not None else config_path("apriltag.yaml")
    doc = _read_yaml(path)
    source = str(path)
    detector = DetectorSettings(
        family=str(doc.get("family", "36h11")),
        max_hamming=int(doc.get("max_hamming", 0)),
        refine=str(doc.get("refine", "apriltag")),
        decimate=float(doc.get("decimate", 1.0)),
        blur=float(doc.get("blur", 0.0)),
        gamma=_gamma_entry(doc.get("gamma"), source),
    )
    if "size" not in doc:
        raise InputError(f"{source}: 'size' (tag edge, outer black square, metres) is required")
    tag_doc = doc.get("tag") or {}
    tags = TagTable.from_lists(
        default_size=float(doc["size"]),
        ids=[int(i) for i in tag_doc.get("ids", [])],
        frames=tag_doc.get("frames", []) or [],
        sizes=[float(s) for s in tag_doc.get("sizes", []) or []],
        family=detector.family,
    )
    camera_doc = doc.get("camera") or {}
    if "pose_in_base" not in camera_doc:
        raise InputError(f"{source}: camera.pose_in_base (camera extrinsics) is required")
    base_T_camera = _pose_entry(camera_doc, "pose_in_base", source)
    base_T_grasp, grasp_source = _grasp_frame(doc, source, robot_config)
    return PerceptionConfig(
        detector=detector,
        tags=tags,
        base_T_camera=base_T_camera,
        base_T_grasp=base_T_grasp,
        objects=_object_tags(doc, source),
        base_frame=str(camera_doc.get("base_frame", "yumi_base_link")),
        camera_frame=str(camera_doc.get("frame", "camera_color_optical_frame")),
        camera_info_file=camera_doc.get("info"),
        grasp_frame_source=grasp_source,
        rectified=bool(camera_doc.get("rectified", False)),
        source=source,
    )


# Status of an object look-up. Plain strings so that nodes and JSON carry them verbatim.
OK, NO_TAG, WRONG_TAG, SEVERAL_TAGS = "ok", "no_tag", "wrong_tag", "several_tags"
TAG_NOT_LOCATED = "tag_not_located"  # decoded, but its corners could not be located


@dataclass(frozen=True)
class ObjectLocation:
    """Where the object is, or why that cannot be said."""

    status: str  # ok | no_tag | wrong_tag | several_tags | tag_not_located
    message: str
    object_name: str
    tag_id: int
    base_T_object: np.ndarray | None = None
    planar: tuple[float, float, float] | None = None  # (x, y, θ) in the grasp frame
    height_m: float | None = None  # object origin above the grasp plane
    tilt_rad: float | None = None  # angle between object z and grasp-plane normal
    reprojection_error_px: float | None = None
    tag_size_px: float | None = None
    seen_ids: tuple[int, ...] = ()
    gamma: float | None = None  # decoding gamma of the object's tag
    gamma_estimated: bool = False

    @property
    def found(self) -> bool:
        return self.status == OK

    def to_dict(self) -> dict:
        d = {
            "status": self.status,
            "message": self.message,
            "name": self.object_name,
            "tag_id": self.tag_id,
            "seen_ids": list(self.seen_ids),
        }
        if self.found:
            x, y, th = self.planar
            d.update(
                {
                    "x": x,
                    "y": y,
                    "theta": th,
                    "theta_deg": math.degrees(th),
                    "height_m": self.height_m,
                    "tilt_deg": math.degrees(self.tilt_rad),
                    "position_base": [float(v) for v in self.base_T_object[:3, 3]],
                    "reprojection_error_px": self.reprojection_error_px,
                    "tag_size_px": self.tag_size_px,
                    "gamma": self.gamma,
                    "gamma_estimated": self.gamma_estimated,
                }
            )
        return d


def _grasp_frame(doc: dict, source: str, robot_config: str | Path | None) -> tuple[np.ndarray, str]:
    """base_T_grasp and the file it comes from: the robot config's grasp frame, else this
    file's (load_perception_config says when)."""
    skip_robot = robot_config is not None and str(robot_config).lower() in ("none", "")
    robot_path = Path(robot_config) if robot_config is not None and not skip_robot else None
    if robot_path is not None and not robot_path.is_file():
        raise InputError(f"robot config not found: {robot_path}")
    base_T_grasp = None if skip_robot else grasp_frame_from_robot_config(robot_path)
    grasp_source = str(robot_path or config_path("yumi.yaml"))
    if base_T_grasp is None:
        if "grasp_frame" not in doc:
            raise InputError(f"{source}: no grasp_frame here nor in the robot config")
        base_T_grasp = _pose_entry(doc, "grasp_frame", source)
        grasp_source = source
    return base_T_grasp, grasp_source


def _object_tags(doc: dict, source: str) -> dict[str, ObjectTag]:
    """The configured objects by name, each with its tag and the tag's pose on it."""
    objects = {}
    for name, entry in (doc.get("objects") or {}).items():
        if not isinstance(entry, dict) or "tag_id" not in entry:
            raise InputError(f"{source}: objects.{name} needs tag_id and tag_pose_in_object")
        objects[str(name)] = ObjectTag(
            object_name=str(name),
            tag_id=int(entry["tag_id"]),
            object_T_tag=_pose_entry(entry, "tag_pose_in_object", f"{source}: objects.{name}")
            if "tag_pose_in_object" in entry
            else np.eye(4),
        )
    return objects


def locate_object(
    detections: list[TagDetection],
    config: PerceptionConfig,
    object_name: str | None = None,
    rejected: list[RejectedTag] | tuple = (),
) -> ObjectLocation:
    """The object's planar pose from its tag, refusing to guess between several candidates.

    Without `object_name` the object is the one whose tag is in view (several configured
    objects in view is "several candidate tags"). `rejected` tags count as seen: when the
    object's tag is one of them there is no pose, and the reason says why.
    """
    detections = sorted([*detections, *rejected], key=lambda d: d.id)
    seen = tuple(d.id for d in detections)
    if object_name is None and len(config.objects) != 1:
        object_name = _object_in_view(detections, config, seen)
        if isinstance(object_name, ObjectLocation):
            return object_name
    spec = config.object_tag(object_name)
    frame = config.tags.frame_of(spec.tag_id)
    mine = [d for d in detections if d.id == spec.tag_id]
    problem = _tag_problem(detections, mine, spec, frame, seen)
    if problem is not None:
        return problem
    return _located(mine[0], spec, frame, config, seen)


def _object_in_view(
    detections: list, config: PerceptionConfig, seen: tuple[int, ...]
) -> str | ObjectLocation:
    """The one configured object whose tag is in view, or the no-pose answer saying why
    there is none or more than one."""
    by_tag = {o.tag_id: o for o in config.objects.values()}
    in_view = sorted({by_tag[d.id].object_name for d in detections if d.id in by_tag})
    if len(in_view) == 1:
        return in_view[0]
    if not detections:
        return ObjectLocation(NO_TAG, "no tag seen", "", -1)
    if not in_view:
        ids = ", ".join(str(i) for i in seen)
        return ObjectLocation(
            WRONG_TAG,
            f"tag(s) {ids} seen but none marks a configured object",
            "",
            -1,
            seen_ids=seen,
        )
    return ObjectLocation(
        SEVERAL_TAGS,
        f"tags of several objects seen ({', '.join(in_view)}): name the object",
        "",
        -1,
        seen_ids=seen,
    )


def _tag_problem(
    detections: list, mine: list, spec, frame: str, seen: tuple[int, ...]
) -> ObjectLocation | None:
    """The no-pose answer when the object's tag is not seen exactly once and located; None
    when it is."""
    if not detections:
        return ObjectLocation(
            NO_TAG,
            f"no tag seen (object {spec.object_name!r} is {frame})",
            spec.object_name,
            spec.tag_id,
        )
    if not mine:
        others = ", ".join(
            f"{d.id}{'' if d.configured else ' (not configured)'}" for d in detections
        )
        return ObjectLocation(
            WRONG_TAG,
            f"tag(s) {others} seen but object {spec.object_name!r} is {frame}",
            spec.object_name,
            spec.tag_id,
            seen_ids=seen,
        )
    if len(mine) > 1:
        where = "; ".join(
            f"({d.corners.mean(axis=0)[0]:.0f}, {d.corners.mean(axis=0)[1]:.0f}) px" for d in mine
        )
        return ObjectLocation(
            SEVERAL_TAGS,
            f"{frame} seen {len(mine)} times (at {where}): cannot tell which one is "
            f"object {spec.object_name!r}",
            spec.object_name,
            spec.tag_id,
            seen_ids=seen,
        )
    if isinstance(mine[0], RejectedTag):
        return ObjectLocation(
            TAG_NOT_LOCATED,
            f"{frame} seen but not located, no pose: {mine[0].reason}",
            spec.object_name,
            spec.tag_id,
            seen_ids=seen,
        )
    return None


def _located(
    tag, spec, frame: str, config: PerceptionConfig, seen: tuple[int, ...]
) -> ObjectLocation:
    """The object's pose from its one located tag."""
    base_T_object = config.base_T_camera @ tag.transform @ invert(spec.object_T_tag)
    grasp_T_object = invert(config.base_T_grasp) @ base_T_object
    tilt = math.acos(max(-1.0, min(1.0, float(grasp_T_object[2, 2]))))
    planar = planar_pose(grasp_T_object)
    return ObjectLocation(
        OK,
        f"object {spec.object_name!r} at x={planar[0] * 1e3:.1f} mm, y={planar[1] * 1e3:.1f} mm, "
        f"θ={math.degrees(planar[2]):.1f}° in the grasp frame ({frame}, "
        f"reprojection {tag.reprojection_error_px:.2f} px, tag {tag.size_px:.0f} px)",
        spec.object_name,
        spec.tag_id,
        base_T_object=base_T_object,
        planar=planar,
        height_m=float(grasp_T_object[2, 3]),
        tilt_rad=tilt,
        reprojection_error_px=tag.reprojection_error_px,
        tag_size_px=tag.size_px,
        seen_ids=seen,
        gamma=tag.gamma,
        gamma_estimated=tag.gamma_estimated,
    )
