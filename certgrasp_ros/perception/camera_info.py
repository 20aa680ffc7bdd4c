"""Camera intrinsics in the standard ROS camera-info YAML (what camera_calibration writes).

The same numbers arrive on a `sensor_msgs/CameraInfo` topic (fields `k`, `d`, `r`, `p`);
`CameraModel.from_message_fields` builds the model from those, so files and topics go
through one validation path and give the same one-line errors.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from certgrasp_ros.errors import InputError
from certgrasp_ros.file_io import read_text

# Distortion models OpenCV can undistort with the coefficient vector as given.
SUPPORTED_MODELS = ("plumb_bob", "rational_polynomial", "none", "")


@dataclass(frozen=True)
class CameraModel:
    """Pinhole camera with lens distortion, as in sensor_msgs/CameraInfo.

    K is the raw (distorted) image's camera matrix, D its distortion coefficients,
    R the rectification rotation, P the 3x4 projection matrix of the rectified image.
    """

    width: int
    height: int
    K: np.ndarray  # (3, 3)
    D: np.ndarray  # (n,)
    distortion_model: str = "plumb_bob"
    R: np.ndarray | None = None  # (3, 3)
    P: np.ndarray | None = None  # (3, 4)
    name: str = "camera"

    def __post_init__(self) -> None:
        K = np.asarray(self.K, dtype=float).reshape(3, 3)
        D = np.asarray(self.D, dtype=float).reshape(-1)
        R = np.eye(3) if self.R is None else np.asarray(self.R, dtype=float).reshape(3, 3)
        if self.P is None:
            P = np.hstack([K, np.zeros((3, 1))])
        else:
            P = np.asarray(self.P, dtype=float).reshape(3, 4)
        for label, matrix in (("K", K), ("D", D), ("R", R), ("P", P)):
            if not np.all(np.isfinite(matrix)):
                raise InputError(
                    f"camera {self.name!r}: {label} holds a non-finite value (nan or inf)"
                )
        if self.width <= 0 or self.height <= 0:
            raise InputError(f"camera {self.name!r}: image size {self.width}x{self.height}")
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise InputError(f"camera {self.name!r}: focal lengths must be positive, K={K.ravel()}")
        if self.distortion_model not in SUPPORTED_MODELS:
            raise InputError(
                f"camera {self.name!r}: distortion model {self.distortion_model!r} not supported "
                f"(use one of {', '.join(m for m in SUPPORTED_MODELS if m)})"
            )
        if D.size not in (0, 4, 5, 8, 12, 14):
            raise InputError(f"camera {self.name!r}: {D.size} distortion coefficients")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "D", D)
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "P", P)

    @property
    def dist_coeffs(self) -> np.ndarray:
        """Coefficients in OpenCV's layout (k1, k2, p1, p2, k3, ...), zeros when absent."""
        return self.D if self.D.size else np.zeros(5)

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.D != 0.0))

    @classmethod
    def from_message_fields(
        cls,
        *,
        width: int,
        height: int,
        k,
        d,
        r=None,
        p=None,
        distortion_model: str = "plumb_bob",
        name: str = "camera",
    ) -> CameraModel:
        """Build from CameraInfo-style fields (k: 9 values row-major, p: 12 values)."""
        k = np.asarray(k, dtype=float)
        if k.size != 9 or not np.any(k):
            raise InputError(f"camera {name!r}: camera matrix k must hold 9 non-zero values")
        p_arr = None if p is None or not np.any(np.asarray(p, dtype=float)) else p
        r_arr = None if r is None or not np.any(np.asarray(r, dtype=float)) else r
        return cls(
            width=int(width),
            height=int(height),
            K=k,
            D=np.asarray(d, dtype=float),
            distortion_model=distortion_model,
            R=r_arr,
            P=p_arr,
            name=name,
        )

    def to_yaml_dict(self) -> dict:
        """The camera_calibration YAML layout (matrices as rows/cols/data)."""

        def mat(a: np.ndarray) -> dict:
            a = np.atleast_2d(a)
            return {"rows": a.shape[0], "cols": a.shape[1], "data": [float(x) for x in a.ravel()]}

        return {
            "image_width": int(self.width),
            "image_height": int(self.height),
            "camera_name": self.name,
            "camera_matrix": mat(self.K),
            "distortion_model": self.distortion_model,
            "distortion_coefficients": mat(self.D.reshape(1, -1)),
            "rectification_matrix": mat(self.R),
            "projection_matrix": mat(self.P),
        }


def _matrix(doc: dict, key: str, shape: tuple[int, int] | None, source: str) -> np.ndarray:
    entry = doc.get(key)
    if not isinstance(entry, dict) or "data" not in entry:
        raise InputError(f"{source}: '{key}' must be a mapping with rows, cols, data")
    data = np.asarray(entry["data"], dtype=float).reshape(-1)
    rows, cols = int(entry.get("rows", 1)), int(entry.get("cols", data.size))
    if rows * cols != data.size:
        raise InputError(f"{source}: '{key}' has {data.size} values for {rows}x{cols}")
    if shape is not None and (rows, cols) != shape:
        raise InputError(f"{source}: '{key}' must be {shape[0]}x{shape[1]}, got {rows}x{cols}")
    return data.reshape(rows, cols)


def load_camera_info(path: str | Path) -> CameraModel:
    """Read a camera-info YAML file; every problem becomes one InputError line."""
    path = Path(path)
    source = str(path)
    text = read_text(path, "camera file")
    try:
        doc = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except RecursionError:
        raise InputError(f"camera file {source} nests too deeply") from None
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        where = f" (line {line + 1})" if line is not None else ""
        raise InputError(f"camera file {source} is not valid YAML{where}") from None
    if not isinstance(doc, dict):
        raise InputError(f"camera file {source} must hold a mapping (camera-info YAML)")
    try:
        width, height = int(doc["image_width"]), int(doc["image_height"])
    except KeyError as exc:
        raise InputError(f"{source}: missing {exc.args[0]}") from None
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{source}: image_width and image_height must be integers") from None
    try:
        K = _matrix(doc, "camera_matrix", (3, 3), source)
        D = _matrix(doc, "distortion_coefficients", None, source).reshape(-1)
        R = P = None
        if "rectification_matrix" in doc:
            R = _matrix(doc, "rectification_matrix", (3, 3), source)
        if "projection_matrix" in doc:
            P = _matrix(doc, "projection_matrix", (3, 4), source)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{source}: matrices must hold numbers ({exc})") from None
    return CameraModel(
        width=width,
        height=height,
        K=K,
        D=D,
        distortion_model=str(doc.get("distortion_model", "plumb_bob")),
        R=R,
        P=P,
        name=str(doc.get("camera_name", path.stem)),
    )


def save_camera_info(camera: CameraModel, path: str | Path) -> None:
    """Write the camera in the camera-info YAML layout (readable by ROS camera drivers)."""
    Path(path).write_text(yaml.safe_dump(camera.to_yaml_dict(), sort_keys=False))
