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

FAMILIES = {
    "16h5": cv2.aruco.DICT_APRILTAG_16h5,
    "25h9": cv2.aruco.DICT_APRILTAG_25h9,
    "36h10": cv2.aruco.DICT_APRILTAG_36h10,
    "36h11": cv2.aruco.DICT_APRILTAG_36h11,
}
# "edge" is this module's AprilTag-style refinement (sub-pixel edge points, one line per
# side fitted in the undistorted image, corners = line intersections), run after OpenCV's
# detection without refinement. OpenCV's own CORNER_REFINE_APRILTAG re-runs quad detection
# on the full image (about 0.4 s per 1280x720 frame here) and returns corners in the
# AprilTag library's pixel convention (pixel centres at +0.5), which we shift back.
REFINE_METHODS = {
    "edge": cv2.aruco.CORNER_REFINE_NONE,
    "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG,
    "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
    "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
    "none": cv2.aruco.CORNER_REFINE_NONE,
}
# Iterative corner undistortion: OpenCV's default is 5 fixed iterations, which leaves
# hundredths of a pixel at the image corners; these criteria converge to ~1e-6 px.
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-9)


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
    # blurred edge crosses the middle level at the true edge. Colour cameras (the D415
    # too) deliver gamma-encoded images (about 2.2); 1.0 for linear/raw sensor data.
    gamma: float = 2.2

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
        if not 0.2 <= self.gamma <= 5.0:
            raise InputError(f"gamma must be in [0.2, 5], got {self.gamma}")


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

    def detect_corners(
        self, image: np.ndarray, camera: CameraModel | None = None, *, rectified: bool = False
    ) -> list[tuple[int, np.ndarray]]:
        """(id, corners (4,2) px in TL, TR, BR, BL order) for every decoded tag.

        Pixel convention: OpenCV's (pixel centres at integer coordinates). `camera` lets the
        edge refinement fit straight lines in the undistorted image (edges of a raw image
        are slightly curved).
        """
        gray = to_gray(image)
        corners, ids, _rejected = self._detector.detectMarkers(gray)
        if ids is None:
            return []
        out = []
        for tag_id, c in zip(ids.ravel(), corners, strict=True):
            c = c.reshape(4, 2).astype(float)
            if self.settings.refine == "apriltag":
                c = c - 0.5
            elif self.settings.refine == "edge":
                c = refine_corners_by_edges(gray, c, camera=None if rectified else camera,
                                            gamma=self.settings.gamma)
            out.append((int(tag_id), c))
        return out


def _undistort_px(points: np.ndarray, camera: CameraModel | None) -> np.ndarray:
    if camera is None or not camera.has_distortion:
        return points
    return cv2.undistortImagePoints(
        points.reshape(-1, 1, 2).astype(np.float64), camera.K, camera.dist_coeffs,
        criteria=_UNDISTORT_CRITERIA,
    ).reshape(-1, 2)


def _distort_px(points: np.ndarray, camera: CameraModel | None) -> np.ndarray:
    if camera is None or not camera.has_distortion:
        return points
    ray = np.c_[points, np.ones(len(points))] @ np.linalg.inv(camera.K).T
    px, _ = cv2.projectPoints(ray, np.zeros(3), np.zeros(3), camera.K, camera.dist_coeffs)
    return px.reshape(-1, 2)


def _fit_lines(points: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Total least squares lines n·p = c, one per row of `points` (k, m, 2), using the
    `valid` (k, m) samples, after one pass dropping residuals beyond 3 robust sigmas."""
    w = valid.astype(float)
    for _ in range(2):
        count = np.maximum(w.sum(axis=1), 1.0)
        centre = (points * w[..., None]).sum(axis=1) / count[:, None]
        d = (points - centre[:, None, :]) * np.sqrt(w)[..., None]
        cov = np.einsum("kmi,kmj->kij", d, d)
        _, vecs = np.linalg.eigh(cov)
        normal = vecs[:, :, 0]  # smallest eigenvalue: across the line
        residual = np.abs(np.einsum("kmi,ki->km", points - centre[:, None, :], normal))
        ordered = np.sort(np.where(w > 0, residual, np.inf), axis=1)  # kept ones first
        kept = np.maximum((w > 0).sum(axis=1), 1)
        sigma = 1.4826 * ordered[np.arange(len(ordered)), (kept - 1) // 2]
        w = (valid & (residual <= np.maximum(3.0 * sigma, 0.15)[:, None])).astype(float)
    return normal, np.einsum("ki,ki->k", normal, centre)


def refine_corners_by_edges(
    gray: np.ndarray,
    corners: np.ndarray,
    *,
    camera: CameraModel | None = None,
    passes: int = 4,
    tolerance_px: float = 0.01,
    gamma: float = 2.2,
) -> np.ndarray:
    """Repeat `refine_corners_by_edges_once` until corners move less than `tolerance_px`.

    `gamma` decodes 8-bit intensities to linear light first (see DetectorSettings.gamma).

    One pass only partly corrects a poor start (OpenCV's unrefined corners are off by
    1-1.5 px on blurred images: the profiles are then sampled off-centre and slightly
    askew); the second pass starts from nearly the right lines.
    """
    current = np.asarray(corners, dtype=float).reshape(4, 2)
    # Work on a float copy of the tag's neighbourhood only (converting the whole frame
    # costs more than the refinement itself).
    side = float(np.mean(np.linalg.norm(current - np.roll(current, -1, axis=0), axis=1)))
    pad = int(np.ceil(0.3 * side)) + 6
    x0 = max(0, int(np.floor(current[:, 0].min())) - pad)
    y0 = max(0, int(np.floor(current[:, 1].min())) - pad)
    x1 = min(gray.shape[1], int(np.ceil(current[:, 0].max())) + pad + 1)
    y1 = min(gray.shape[0], int(np.ceil(current[:, 1].max())) + pad + 1)
    # Linear light, 0-255 scale: a lookup table decodes the gamma of 8-bit images.
    lut = (255.0 * (np.arange(256) / 255.0) ** gamma).astype(np.float32)
    roi = lut[gray[y0:y1, x0:x1]] if gray.dtype == np.uint8 else gray[y0:y1, x0:x1].astype(
        np.float32)
    origin = np.array([x0, y0], dtype=float)
    for _ in range(passes):
        refined = refine_corners_by_edges_once(roi, current, camera=camera, origin=origin)
        moved = float(np.max(np.abs(refined - current)))
        current = refined
        if moved < tolerance_px:
            break
    return current


def refine_corners_by_edges_once(
    gray: np.ndarray,
    corners: np.ndarray,
    *,
    camera: CameraModel | None = None,
    origin: np.ndarray | None = None,
) -> np.ndarray:
    """AprilTag-style corner refinement: sub-pixel edge points → 4 lines → intersections.

    Along each side of the black square, intensity profiles across the edge are sampled
    (bilinear); the edge is where a profile crosses the mean of its dark and bright ends
    (for a blurred step this is the true edge, unlike the gradient-based cornerSubPix,
    which is biased at convex corners). With a camera model the edge points are
    undistorted so the lines are straight; corners are distorted back. Falls back to the
    input corners if an edge has too little contrast (e.g. partly occluded).
    """
    corners = np.asarray(corners, dtype=float).reshape(4, 2)
    img = gray if gray.dtype == np.float32 else gray.astype(np.float32)
    origin = np.zeros(2) if origin is None else np.asarray(origin, dtype=float)  # of `gray`
    ends = np.roll(corners, -1, axis=0)  # side i runs from corner i to corner i+1
    vec = ends - corners
    length = np.linalg.norm(vec, axis=1)
    if length.min() < 4.0:
        return corners
    cell = float(length.mean()) / 8.0  # 36h11: 6 data cells + 1 black border cell a side
    half_width = float(np.clip(0.45 * cell, 1.0, 3.0))  # stay inside the border cells
    offsets = np.arange(-half_width, half_width + 1e-9, 0.25)
    d = vec / length[:, None]
    n = np.stack([d[:, 1], -d[:, 0]], axis=1)
    mid = (corners + ends) / 2.0 - corners.mean(axis=0)
    n *= np.where(np.einsum("ki,ki->k", n, mid) < 0, -1.0, 1.0)[:, None]  # outward
    m = max(6, int(length.min() / 1.5))
    ts = np.linspace(0.12, 0.88, m)
    base = corners[:, None, :] + ts[None, :, None] * vec[:, None, :]  # (4, m, 2)
    pts = base[:, :, None, :] + offsets[None, None, :, None] * n[:, None, None, :]
    prof = cv2.remap(
        img, (pts[..., 0] - origin[0]).reshape(4 * m, -1).astype(np.float32),
        (pts[..., 1] - origin[1]).reshape(4 * m, -1).astype(np.float32),
        cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE,
    )
    dark = prof[:, :3].mean(axis=1)
    bright = prof[:, -3:].mean(axis=1)
    contrast = bright - dark
    level = (dark + bright) / 2.0
    # first sample at or above the mid level, linear interpolation with the one before
    above = prof >= level[:, None]
    j = np.argmax(above, axis=1)
    ok = (contrast >= 5.0) & above.any(axis=1) & (j > 0)
    jj = np.maximum(j, 1)
    rows = np.arange(4 * m)
    p0, p1 = prof[rows, jj - 1], prof[rows, jj]
    frac = (level - p0) / np.where(p1 > p0, p1 - p0, 1.0)
    s_edge = offsets[jj - 1] + frac * (offsets[1] - offsets[0])
    ok = ok.reshape(4, m)
    if ok.sum(axis=1).min() < max(4, m // 2):
        return corners  # an edge without enough contrast (occluded, out of the image)
    edge_pts = base + s_edge.reshape(4, m)[..., None] * n[:, None, :]
    edge_pts = _undistort_px(edge_pts.reshape(-1, 2), camera).reshape(4, m, 2)
    normal, offset = _fit_lines(edge_pts, ok)
    # corner i joins sides i-1 and i
    A = np.stack([np.roll(normal, 1, axis=0), normal], axis=1)  # (4, 2, 2)
    if np.abs(np.linalg.det(A)).min() < 1e-6:
        return corners
    rhs = np.stack([np.roll(offset, 1), offset], axis=1)
    ideal = np.linalg.solve(A, rhs[..., None])[..., 0]
    refined = _distort_px(ideal, camera)
    if np.max(np.linalg.norm(refined - corners, axis=1)) > max(2.0, 0.5 * cell):
        return corners  # the fit wandered off: keep the input corners
    return refined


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
        raise InputError(f"{what} {size:g} m is outside [{MIN_TAG_SIZE:g}, {MAX_TAG_SIZE:g}] m "
                         "(the edge of the outer black square, in metres)")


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
    """Every decoded tag with its pose; unconfigured ids are kept and flagged, not dropped."""
    gray = to_gray(image)
    if gray.shape != (camera.height, camera.width):
        raise InputError(
            f"image is {gray.shape[1]}x{gray.shape[0]} but camera {camera.name!r} is "
            f"{camera.width}x{camera.height}"
        )
    detector = detector or TagDetector(DetectorSettings(family=tags.family))
    out = []
    for tag_id, corners in detector.detect_corners(gray, camera, rectified=rectified):
        size = tags.size_of(tag_id)
        R, t, err = estimate_tag_pose(corners, size, camera, rectified=rectified)
        out.append(
            TagDetection(
                id=tag_id,
                corners=corners,
                size=size,
                rotation=R,
                translation=t,
                reprojection_error_px=err,
                configured=tags.is_configured(tag_id),
                frame=tags.frame_of(tag_id),
            )
        )
    out.sort(key=lambda d: d.id)
    return out
