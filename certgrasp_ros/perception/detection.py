"""AprilTag detection with OpenCV's cv2.aruco and per-tag pose by planar-square PnP (IPPE).

Conventions follow apriltag_ros: the tag size is the edge of the outer *black* square;
the tag frame has x right, y up and z out of the tag face; corners come in the tag's own
order top-left, top-right, bottom-right, bottom-left (as the tag is printed), matching
`cv2.SOLVEPNP_IPPE_SQUARE`'s object points (-L/2, L/2, 0), (L/2, L/2, 0), (L/2, -L/2, 0),
(-L/2, -L/2, 0). With a raw image the detected corners are undistorted (not the image)
before the PnP; with a rectified image the projection matrix P is the camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from certgrasp_ros.errors import InputError
from certgrasp_ros.perception.camera_info import CameraModel
from certgrasp_ros.perception.tag_edges import UNDISTORT_CRITERIA as _UNDISTORT_CRITERIA
from certgrasp_ros.perception.tag_edges import refine_tag_corners

FAMILIES = {
    "16h5": cv2.aruco.DICT_APRILTAG_16h5,
    "25h9": cv2.aruco.DICT_APRILTAG_25h9,
    "36h10": cv2.aruco.DICT_APRILTAG_36h10,
    "36h11": cv2.aruco.DICT_APRILTAG_36h11,
}
# "edge" is this package's refinement (perception/tag_edges.py: sub-pixel edge points in
# linear light with the gamma estimated from the tag's border, one line per side fitted in
# the undistorted image, corners = line intersections), run after OpenCV's detection
# without refinement. OpenCV's own CORNER_REFINE_APRILTAG re-runs quad detection
# on the full image (about 0.4 s per 1280x720 frame here) and returns corners in the
# AprilTag library's pixel convention (pixel centres at +0.5), which we shift back.
REFINE_METHODS = {
    "edge": cv2.aruco.CORNER_REFINE_NONE,
    "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG,
    "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
    "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
    "none": cv2.aruco.CORNER_REFINE_NONE,
}


def family_name(family: str) -> str:
    """Normalise 'tag36h11' / '36h11' / 'tagStandard…' spellings to the short key."""
    key = family.lower().removeprefix("tag")
    if key not in FAMILIES:
        raise InputError(f"tag family {family!r} not supported (use one of {', '.join(FAMILIES)})")
    return key


def tag_object_points(size: float) -> np.ndarray:
    """Corners of a tag of edge `size` (m) in the tag frame, in IPPE_SQUARE order."""
    h = size / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


@dataclass(frozen=True)
class DetectorSettings:
    """Detector knobs named as in apriltag_ros (family, max_hamming, refine, decimate, blur)."""

    family: str = "36h11"
    max_hamming: int = 0  # bit errors corrected when decoding; 0 = exact codes only
    refine: str = "edge"  # corner refinement: edge | apriltag | subpix | contour | none
    decimate: float = 1.0  # quad detection on an image decimated by this factor
    blur: float = 0.0  # Gaussian sigma (px) applied before quad detection
    # Encoding of the image intensities: the edge refinement works in linear light, where a
    # blurred edge crosses the middle level at the true edge. None: estimated per tag from
    # its black border's width; a number (2.2 sRGB-like, 1.0 linear) overrides that.
    gamma: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "family", family_name(self.family))
        if self.refine not in REFINE_METHODS:
            raise InputError(
                f"refine {self.refine!r} not supported (use one of {', '.join(REFINE_METHODS)})"
            )
        if self.max_hamming < 0:
            raise InputError(f"max_hamming must be >= 0, got {self.max_hamming}")
        if self.decimate < 1.0:
            raise InputError(f"decimate must be >= 1, got {self.decimate}")
        if self.blur < 0.0:
            raise InputError(f"blur must be >= 0, got {self.blur}")
        if self.gamma is not None and not 0.2 <= self.gamma <= 5.0:
            raise InputError(f"gamma must be in [0.2, 5] or left to the detector, got {self.gamma}")


class TagDetector:
    """One configured cv2.aruco.ArucoDetector; reuse it across frames (it is not free to build)."""

    def __init__(self, settings: DetectorSettings | None = None) -> None:
        self.settings = settings or DetectorSettings()
        dictionary = cv2.aruco.getPredefinedDictionary(FAMILIES[self.settings.family])
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = REFINE_METHODS[self.settings.refine]
        # OpenCV corrects floor(maxCorrectionBits * rate) bits; express max_hamming that way.
        max_bits = int(dictionary.maxCorrectionBits)
        if self.settings.max_hamming > max_bits:
            raise InputError(
                f"max_hamming {self.settings.max_hamming} exceeds what tag{self.settings.family} "
                f"can correct ({max_bits})"
            )
        params.errorCorrectionRate = (
            (self.settings.max_hamming + 0.5) / max_bits if self.settings.max_hamming else 0.0
        )
        # Read each bit from the centre of its cell only: with blur, light bleeds into the
        # black cells of a gamma-encoded image, and OpenCV's default sampling (13 % margin,
        # 4 px per cell) then misreads bits — with max_hamming 0 the tag is lost (measured:
        # 0/20 detected at blur 1.5 px, noise 6; 20/20 with these).
        params.perspectiveRemoveIgnoredMarginPerCell = 0.3
        params.perspectiveRemovePixelPerCell = 8
        params.aprilTagQuadDecimate = float(self.settings.decimate)
        params.aprilTagQuadSigma = float(self.settings.blur)
        if self.settings.refine == "subpix":
            params.cornerRefinementWinSize = 3
            params.cornerRefinementMaxIterations = 50
            params.cornerRefinementMinAccuracy = 0.01
        self._detector = cv2.aruco.ArucoDetector(dictionary, params)
        self._dictionary = dictionary
        self._white: dict[int, np.ndarray] = {}

    def detect_corners(
        self, image: np.ndarray, camera: CameraModel | None = None, *, rectified: bool = False
    ) -> list[TagCorners]:
        """Corners (4,2) px in TL, TR, BR, BL order of every decoded tag.

        Pixel convention: OpenCV's (pixel centres at integer coordinates). `camera` lets the
        edge refinement fit straight lines in the undistorted image (edges of a raw image
        are slightly curved). A tag whose edges cannot be located (a side occluded, out of
        the image) comes back with a `reason` instead of corners to trust.
        """
        gray = to_gray(image)
        corners, ids, _rejected = self._detector.detectMarkers(gray)
        if ids is None:
            return []
        out = []
        for tag_id, c in zip(ids.ravel(), corners, strict=True):
            c = c.reshape(4, 2).astype(float)
            if self.settings.refine == "apriltag":
                out.append(TagCorners(int(tag_id), c - 0.5))
            elif self.settings.refine == "edge":
                fit = refine_tag_corners(
                    gray,
                    c,
                    self.white_cells(int(tag_id)),
                    camera=None if rectified else camera,
                    gamma=self.settings.gamma,
                )
                out.append(
                    TagCorners(int(tag_id), fit.corners, fit.gamma, fit.gamma_estimated, fit.reason)
                )
            else:
                out.append(TagCorners(int(tag_id), c))
        return out

    def white_cells(self, tag_id: int) -> np.ndarray:
        """The printed cells of a tag (True = white, row 0 at the top, border included)."""
        cells = self._white.get(tag_id)
        if cells is None:
            n = int(self._dictionary.markerSize) + 2
            cells = cv2.aruco.generateImageMarker(self._dictionary, tag_id, n, borderBits=1) > 127
            self._white[tag_id] = cells
        return cells


@dataclass(frozen=True)
class TagCorners:
    """One decoded tag's corners and, after the edge refinement, the gamma it decoded with."""

    id: int
    corners: np.ndarray  # (4, 2) px, TL, TR, BR, BL as printed
    gamma: float | None = None
    gamma_estimated: bool = False
    reason: str = ""  # non-empty: the corners could not be located precisely


def to_gray(image: np.ndarray) -> np.ndarray:
    """8-bit grey image from grey, 3-channel or 4-channel input (channel order barely matters)."""
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise InputError(f"image must be 8-bit, got {image.dtype}")
    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    if image.ndim == 3 and image.shape[2] == 1:
        return image[:, :, 0]
    raise InputError(f"image shape {image.shape} is neither grey nor colour")


@dataclass(frozen=True)
class TagDetection:
    """One tag: its corners in the image and its pose in the camera optical frame."""

    id: int
    corners: np.ndarray  # (4, 2) px, as detected in the given image
    size: float  # m, outer black square edge used for the pose
    rotation: np.ndarray  # (3, 3) camera_R_tag
    translation: np.ndarray  # (3,) camera_p_tag, m
    reprojection_error_px: float  # RMS over the 4 corners
    configured: bool = True  # False: id not in tag.ids, pose computed with the default size
    frame: str = ""
    gamma: float | None = None  # decoding gamma of the edge refinement (None: not refined)
    gamma_estimated: bool = False  # True: found from the tag, False: configured

    @property
    def size_px(self) -> float:
        """Mean edge length in the image (px): how large, hence how trustworthy, the tag is."""
        c = self.corners
        return float(np.mean(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)))

    @property
    def quaternion(self) -> np.ndarray:
        """camera_q_tag as (x, y, z, w)."""
        return quaternion_from_matrix(self.rotation)

    @property
    def transform(self) -> np.ndarray:
        """4x4 camera_T_tag."""
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.translation
        return T

    def to_dict(self) -> dict:
        return {
            "id": self.id,
            "frame": self.frame,
            "configured": self.configured,
            "size_m": self.size,
            "corners": [[float(u), float(v)] for u, v in self.corners],
            "position": [float(x) for x in self.translation],
            "quaternion": [float(x) for x in self.quaternion],
            "reprojection_error_px": float(self.reprojection_error_px),
            "size_px": self.size_px,
            "gamma": self.gamma,
            "gamma_estimated": self.gamma_estimated,
        }


@dataclass(frozen=True)
class RejectedTag:
    """A decoded tag whose corners could not be located, hence without a pose."""

    id: int
    corners: np.ndarray  # (4, 2) px, OpenCV's unrefined corners
    reason: str
    frame: str = ""
    configured: bool = True

    def to_dict(self) -> dict:
        return {
            "id": self.id,
            "frame": self.frame,
            "configured": self.configured,
            "reason": self.reason,
            "corners": [[float(u), float(v)] for u, v in self.corners],
        }


def quaternion_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) with w >= 0 of a rotation matrix."""
    R = np.asarray(R, dtype=float)
    m = [
        1.0 + R[0, 0] + R[1, 1] + R[2, 2],
        1.0 + R[0, 0] - R[1, 1] - R[2, 2],
        1.0 - R[0, 0] + R[1, 1] - R[2, 2],
        1.0 - R[0, 0] - R[1, 1] + R[2, 2],
    ]
    k = int(np.argmax(m))
    s = 2.0 * np.sqrt(max(m[k], 1e-300))
    if k == 0:
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4]
    elif k == 1:
        q = [s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif k == 2:
        q = [(R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4, (R[1, 0] - R[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return q if q[3] >= 0 else -q


def estimate_tag_pose(
    corners: np.ndarray, size: float, camera: CameraModel, *, rectified: bool = False
) -> tuple[np.ndarray, np.ndarray, float]:
    """camera_R_tag, camera_p_tag and RMS reprojection error (px) of one tag.

    Raw image: undistort the corners into the ideal pinhole image of K, then IPPE_SQUARE
    with K and no distortion. Rectified image: the corners already follow P, so use P.
    """
    corners = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    obj = tag_object_points(size)
    if rectified:
        K = camera.P[:, :3]
        ideal = corners
        dist = np.zeros(5)
    else:
        K = camera.K
        dist = camera.dist_coeffs
        if camera.has_distortion:
            ideal = cv2.undistortImagePoints(
                corners.reshape(-1, 1, 2), K, dist, criteria=_UNDISTORT_CRITERIA
            ).reshape(4, 2)
        else:
            ideal = corners
    ok, rvec, tvec = cv2.solvePnP(obj, ideal, K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if not ok:
        raise RuntimeError("solvePnP(IPPE_SQUARE) failed on a detected tag")
    # IPPE is exact for a noise-free square; a few Levenberg-Marquardt steps make it the
    # least-squares pose for noisy corners.
    rvec, tvec = cv2.solvePnPRefineLM(obj, ideal, K, None, rvec, tvec)
    projected, _ = cv2.projectPoints(obj, rvec, tvec, K, dist if not rectified else None)
    error = float(np.sqrt(np.mean(np.sum((projected.reshape(4, 2) - corners) ** 2, axis=1))))
    R, _ = cv2.Rodrigues(rvec)
    return R, tvec.reshape(3), error


# m: a printed tag on a table-top object. Outside, the number is a unit mistake, and an
# extreme one (1e9, inf) gives poses of no meaning (NaN, or OpenCV failing).
MIN_TAG_SIZE, MAX_TAG_SIZE = 0.001, 1.0


def _check_tag_size(size: float, what: str) -> None:
    if not (math.isfinite(size) and MIN_TAG_SIZE <= size <= MAX_TAG_SIZE):
        raise InputError(
            f"{what} {size:g} m is outside [{MIN_TAG_SIZE:g}, {MAX_TAG_SIZE:g}] m "
            "(the edge of the outer black square, in metres)"
        )


@dataclass
class TagTable:
    """The configured tags (apriltag_ros tag.ids / tag.frames / tag.sizes) and the default size."""

    default_size: float
    sizes: dict[int, float] = field(default_factory=dict)
    frames: dict[int, str] = field(default_factory=dict)
    family: str = "36h11"

    def __post_init__(self) -> None:
        if not self.default_size > 0:
            raise InputError(f"tag size must be positive (metres), got {self.default_size}")
        _check_tag_size(self.default_size, "tag size")
        for tag_id, size in self.sizes.items():
            if not size > 0:
                raise InputError(f"tag {tag_id}: size must be positive, got {size}")
            _check_tag_size(size, f"tag {tag_id}: size")

    @classmethod
    def from_lists(
        cls, *, default_size: float, ids, frames=(), sizes=(), family: str = "36h11"
    ) -> TagTable:
        """Parallel lists as in apriltag_ros; a length mismatch is an error, not a guess."""
        ids, frames, sizes = list(ids), list(frames), list(sizes)
        if frames and len(frames) != len(ids):
            raise InputError(f"tag.frames has {len(frames)} entries but tag.ids has {len(ids)}")
        if sizes and len(sizes) != len(ids):
            raise InputError(f"tag.sizes has {len(sizes)} entries but tag.ids has {len(ids)}")
        if len(set(ids)) != len(ids):
            raise InputError(f"tag.ids has duplicates: {ids}")
        short = family_name(family)
        return cls(
            default_size=float(default_size),
            sizes={
                int(i): float(s)
                for i, s in zip(ids, sizes or [default_size] * len(ids), strict=True)
            },
            frames={
                int(i): str(f)
                for i, f in zip(ids, frames or [f"tag{short}:{i}" for i in ids], strict=True)
            },
            family=short,
        )

    def size_of(self, tag_id: int) -> float:
        return self.sizes.get(tag_id, self.default_size)

    def frame_of(self, tag_id: int) -> str:
        return self.frames.get(tag_id, f"tag{self.family}:{tag_id}")

    def is_configured(self, tag_id: int) -> bool:
        # With no list configured every tag is accepted at the default size (apriltag_ros).
        return not self.sizes or tag_id in self.sizes


def detect_tags(
    image: np.ndarray,
    camera: CameraModel,
    tags: TagTable,
    *,
    detector: TagDetector | None = None,
    rectified: bool = False,
) -> list[TagDetection]:
    """Every decoded tag with its pose; unconfigured ids are kept and flagged, not dropped.
    Tags whose corners cannot be located are left out (see `scan_tags` for why)."""
    return scan_tags(image, camera, tags, detector=detector, rectified=rectified)[0]


def scan_tags(
    image: np.ndarray,
    camera: CameraModel,
    tags: TagTable,
    *,
    detector: TagDetector | None = None,
    rectified: bool = False,
) -> tuple[list[TagDetection], list[RejectedTag]]:
    """Posed tags, and the decoded tags left without a pose with the reason why."""
    gray = to_gray(image)
    if gray.shape != (camera.height, camera.width):
        raise InputError(
            f"image is {gray.shape[1]}x{gray.shape[0]} but camera {camera.name!r} is "
            f"{camera.width}x{camera.height}"
        )
    detector = detector or TagDetector(DetectorSettings(family=tags.family))
    out, rejected = [], []
    for found in detector.detect_corners(gray, camera, rectified=rectified):
        if found.reason:
            rejected.append(
                RejectedTag(
                    found.id,
                    found.corners,
                    found.reason,
                    tags.frame_of(found.id),
                    tags.is_configured(found.id),
                )
            )
            continue
        size = tags.size_of(found.id)
        R, t, err = estimate_tag_pose(found.corners, size, camera, rectified=rectified)
        out.append(
            TagDetection(
                id=found.id,
                corners=found.corners,
                size=size,
                rotation=R,
                translation=t,
                reprojection_error_px=err,
                configured=tags.is_configured(found.id),
                frame=tags.frame_of(found.id),
                gamma=found.gamma,
                gamma_estimated=found.gamma_estimated,
            )
        )
    out.sort(key=lambda d: d.id)
    rejected.sort(key=lambda d: d.id)
    return out, rejected
