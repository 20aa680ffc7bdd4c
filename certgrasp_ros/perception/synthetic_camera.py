"""A synthetic D415-like colour camera: printed AprilTags on a table, with lens distortion.

Every output pixel is traced back through the exact distortion model: pixel → undistorted
normalised ray (iterative inverse of plumb_bob) → intersection with the tag's plane →
texture coordinate; `cv2.remap` then samples the printed tag (black square + white
border). Pixels are supersampled (area integration, like a real sensor), then blurred
(optics) and given noise (sensor), so corner positions are not trivially exact. The ground
truth is returned with the image.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import cv2
import numpy as np

from certgrasp_ros.perception.camera_info import CameraModel
from certgrasp_ros.perception.detection import FAMILIES, family_name, tag_object_points
from certgrasp_ros.perception.pose import invert, planar_transform

_TEXTURE_PX_PER_CELL = 24  # texture resolution: far finer than a camera pixel at 0.5 m
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 1e-10)


@dataclass(frozen=True)
class PlacedTag:
    """A printed tag somewhere in the scene: `base_T_tag` is its frame (z out of the face)."""

    tag_id: int
    size: float  # m, outer black square
    base_T_tag: np.ndarray
    border_cells: float = 1.0  # white margin around the black square, in tag cells


@dataclass(frozen=True)
class RenderSettings:
    """Image formation knobs. Defaults give a mild, realistic colour image."""

    supersample: int = 3  # sub-samples per pixel and axis
    blur_sigma_px: float = 0.7  # optics
    noise_sigma: float = 2.0  # grey levels (0-255), sensor noise
    # Where the noise arises: "encoded" adds it to the output values (a fixed sigma), "linear"
    # in linear light before the encoding, as in a sensor: shot noise growing with the square
    # root of the intensity over a read-noise floor, `noise_sigma` linear grey levels at white.
    noise_space: str = "encoded"
    black_level: float = 30.0
    white_level: float = 215.0
    table_level: float = 120.0
    vignetting: float = 0.15  # relative darkening at the image corners
    gamma: float = 2.2  # output encoding of the camera: 2.2 sRGB-like (D415 colour), 1 linear
    family: str = "36h11"

    def __post_init__(self) -> None:
        if self.noise_space not in ("encoded", "linear"):
            raise ValueError(f"noise_space must be encoded or linear, got {self.noise_space!r}")


@dataclass
class SyntheticFrame:
    """The rendered image (H, W, 3) uint8 RGB and the truth behind it."""

    image: np.ndarray
    camera: CameraModel
    base_T_camera: np.ndarray
    tags: list[PlacedTag]
    camera_T_tags: dict[int, np.ndarray] = field(default_factory=dict)  # first tag per id
    corners_px: dict[int, np.ndarray] = field(default_factory=dict)  # (4,2), distorted image


@functools.lru_cache(maxsize=64)
def tag_texture(
    tag_id: int, border_cells: float, family: str = "36h11"
) -> tuple[np.ndarray, float]:
    """Float texture of the printed tag (white border included) and its edge in tag cells."""
    dictionary = cv2.aruco.getPredefinedDictionary(FAMILIES[family_name(family)])
    cells = dictionary.markerSize + 2  # data bits + 1-cell black border on each side
    marker = cv2.aruco.generateImageMarker(dictionary, tag_id, cells * _TEXTURE_PX_PER_CELL, 1)
    pad = int(round(border_cells * _TEXTURE_PX_PER_CELL))
    printed = cv2.copyMakeBorder(marker, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
    return printed.astype(np.float32) / 255.0, cells + 2 * border_cells


def _background(
    camera: CameraModel, settings: RenderSettings, rng: np.random.Generator
) -> np.ndarray:
    """Table: a grey level with a gentle gradient and low-contrast texture."""
    h, w = camera.height, camera.width
    xx = np.linspace(-0.5, 0.5, w, dtype=np.float32)[None, :]
    yy = np.linspace(-0.5, 0.5, h, dtype=np.float32)[:, None]
    grad = 1.0 + 0.08 * xx + 0.05 * yy
    low = cv2.resize(
        rng.normal(0.0, 1.0, (9, 16)).astype(np.float32), (w, h), interpolation=cv2.INTER_CUBIC
    )
    return (settings.table_level * grad + 4.0 * low) / 255.0


def _vignetting(camera: CameraModel, amount: float) -> np.ndarray:
    xx = np.linspace(-1.0, 1.0, camera.width, dtype=np.float32)[None, :]
    yy = np.linspace(-1.0, 1.0, camera.height, dtype=np.float32)[:, None]
    return 1.0 - amount * (xx**2 + yy**2) / 2.0


def project(camera: CameraModel, camera_T_points: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distorted pixel coordinates of points given in a frame `camera_T_points`."""
    rvec, _ = cv2.Rodrigues(camera_T_points[:3, :3])
    px, _ = cv2.projectPoints(
        np.asarray(points, dtype=np.float64).reshape(-1, 3),
        rvec,
        camera_T_points[:3, 3],
        camera.K,
        camera.dist_coeffs,
    )
    return px.reshape(-1, 2)


def _pixel_box(
    camera: CameraModel, camera_T_tag: np.ndarray, half: float
) -> tuple[int, int, int, int] | None:
    """The pixels [u0, u1) x [v0, v1) the printed square may cover, with a margin; None when
    the tag is not visible (its back, behind the camera, or out of the image)."""
    # Only the printed side, facing the camera, is visible.
    if camera_T_tag[2, 3] <= 0 or float(np.dot(camera_T_tag[:3, 2], camera_T_tag[:3, 3])) >= 0:
        return None
    # Outline of the printed square, densely sampled so the distorted bbox is safe.
    s = np.linspace(-half, half, 9)
    outline = np.concatenate(
        [
            np.c_[s, np.full(9, half)],
            np.c_[s, np.full(9, -half)],
            np.c_[np.full(9, half), s],
            np.c_[np.full(9, -half), s],
        ]
    )
    outline = np.c_[outline, np.zeros(len(outline))]
    in_cam = outline @ camera_T_tag[:3, :3].T + camera_T_tag[:3, 3]
    if np.any(in_cam[:, 2] <= 1e-3):
        return None
    px = project(camera, camera_T_tag, outline)
    u0 = int(max(0, np.floor(px[:, 0].min()) - 2))
    u1 = int(min(camera.width, np.ceil(px[:, 0].max()) + 3))
    v0 = int(max(0, np.floor(px[:, 1].min()) - 2))
    v1 = int(min(camera.height, np.ceil(px[:, 1].max()) + 3))
    if u1 <= u0 or v1 <= v0:
        return None
    return u0, u1, v0, v1


def _render_tag(
    coverage: np.ndarray,
    shade: np.ndarray,
    camera: CameraModel,
    camera_T_tag: np.ndarray,
    tag: PlacedTag,
    settings: RenderSettings,
) -> None:
    """Paint one tag into the buffers: `coverage` (fraction of pixel covered by paper) and
    `shade` (covered fraction times albedo, 0 = black ink, 1 = white paper)."""
    texture, edge_cells = tag_texture(tag.tag_id, tag.border_cells, settings.family)
    cell = tag.size / (edge_cells - 2 * tag.border_cells)
    half = cell * edge_cells / 2.0  # half edge of the printed square (with border)
    box = _pixel_box(camera, camera_T_tag, half)
    if box is None:
        return
    u0, u1, v0, v1 = box
    ss = settings.supersample
    # Sub-sample centres of pixels [u0, u1) x [v0, v1); pixel centres are at integers.
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    us = (u0 + np.arange(u1 - u0)[:, None] + offs[None, :]).ravel()
    vs = (v0 + np.arange(v1 - v0)[:, None] + offs[None, :]).ravel()
    uu, vv = np.meshgrid(us, vs)
    pts = np.stack([uu.ravel(), vv.ravel()], axis=1).reshape(-1, 1, 2)
    norm = cv2.undistortPoints(
        pts, camera.K, camera.dist_coeffs, R=None, P=None, criteria=_UNDISTORT_CRITERIA
    ).reshape(-1, 2)
    # Ray (xn, yn, 1) meets the tag plane at tag coordinates H^-1 (xn, yn, 1), H = [r1 r2 t].
    H = np.column_stack([camera_T_tag[:3, 0], camera_T_tag[:3, 1], camera_T_tag[:3, 3]])
    q = np.linalg.solve(H, np.c_[norm, np.ones(len(norm))].T)
    X, Y = q[0] / q[2], q[1] / q[2]
    res = texture.shape[0] / (2 * half)  # texture px per metre
    map_x = ((X + half) * res - 0.5).astype(np.float32).reshape(uu.shape)
    map_y = ((half - Y) * res - 0.5).astype(np.float32).reshape(uu.shape)
    albedo = cv2.remap(
        texture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0.0
    )
    alpha = cv2.remap(
        np.ones_like(texture),
        map_x,
        map_y,
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0.0,
    )
    # Area integration over each pixel's sub-samples, then paint over what is below.
    hh, ww = v1 - v0, u1 - u0
    cov = alpha.reshape(hh, ss, ww, ss).mean(axis=(1, 3))
    ink = (alpha * albedo).reshape(hh, ss, ww, ss).mean(axis=(1, 3))
    sl = (slice(v0, v1), slice(u0, u1))
    shade[sl] = ink + (1.0 - cov) * shade[sl]
    coverage[sl] = cov + (1.0 - cov) * coverage[sl]


def render_tags(
    camera: CameraModel,
    base_T_camera: np.ndarray,
    tags: list[PlacedTag],
    *,
    settings: RenderSettings | None = None,
    rng: np.random.Generator | int | None = None,
) -> SyntheticFrame:
    """Image of `tags` seen from `base_T_camera` (optical frame), with truth."""
    settings = settings or RenderSettings()
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    h, w = camera.height, camera.width
    background = _background(camera, settings, rng)
    shade = np.zeros((h, w), np.float32)
    coverage = np.zeros_like(shade)
    camera_T_base = invert(base_T_camera)
    frame = SyntheticFrame(
        image=np.empty(0), camera=camera, base_T_camera=base_T_camera, tags=list(tags)
    )
    for tag in tags:
        camera_T_tag = camera_T_base @ tag.base_T_tag
        _render_tag(coverage, shade, camera, camera_T_tag, tag, settings)
        frame.camera_T_tags.setdefault(tag.tag_id, camera_T_tag)
        frame.corners_px.setdefault(
            tag.tag_id, project(camera, camera_T_tag, tag_object_points(tag.size))
        )
    # Covered fraction c of a pixel shows ink/paper, the rest the table.
    # Light mixes linearly (pixel area, optics); the levels are given gamma-encoded.
    g = settings.gamma
    black, white = (settings.black_level / 255.0) ** g, (settings.white_level / 255.0) ** g
    grey = coverage * black + shade * (white - black) + (1.0 - coverage) * background**g
    grey *= _vignetting(camera, settings.vignetting)
    if settings.blur_sigma_px > 0:
        grey = cv2.GaussianBlur(grey, (0, 0), settings.blur_sigma_px)
    # Colour: a slightly warm light, independent noise per channel (Bayer-like).
    tint = np.array([1.03, 1.0, 0.95], np.float32)
    linear = settings.noise_space == "linear"
    if linear:
        rgb = np.maximum(grey, 0.0)[:, :, None] * tint[None, None, :] ** g
        if settings.noise_sigma > 0:
            floor = 0.01  # read noise, as a fraction of full scale
            sigma = settings.noise_sigma / 255.0 * np.sqrt((rgb + floor) / (white + floor))
            rgb = rgb + sigma * rng.standard_normal(rgb.shape, dtype=np.float32)
        grey = rgb
    grey = np.power(np.maximum(grey, 0.0), 1.0 / g) * 255.0 if g != 1.0 else grey * 255.0
    rgb = grey if linear else grey[:, :, None] * tint[None, None, :]
    if settings.noise_sigma > 0 and not linear:
        rgb = rgb + settings.noise_sigma * rng.standard_normal(rgb.shape, dtype=np.float32)
    frame.image = np.clip(np.rint(rgb), 0, 255).astype(np.uint8)
    return frame


def object_tag(
    tag_id: int,
    size: float,
    base_T_grasp: np.ndarray,
    planar: tuple[float, float, float],
    object_T_tag: np.ndarray,
    border_cells: float = 1.0,
) -> PlacedTag:
    """The tag printed on an object lying at planar pose (x, y, θ) in the grasp frame."""
    base_T_object = base_T_grasp @ planar_transform(*planar)
    return PlacedTag(tag_id, size, base_T_object @ object_T_tag, border_cells)


def render_object_frame(
    object_name: str,
    planar: tuple[float, float, float],
    *,
    config=None,
    camera: CameraModel | None = None,
    settings: RenderSettings | None = None,
    rng: np.random.Generator | int | None = None,
) -> SyntheticFrame:
    """The shipped camera's view of one configured object at (x, y, θ) in the grasp frame.

    For demos and tests: `ObjectPerception(config, frame.camera).process(frame.image)` should
    give `planar` back.
    """
    from certgrasp_ros.paths import config_path
    from certgrasp_ros.perception.camera_info import load_camera_info
    from certgrasp_ros.perception.pose import load_perception_config

    config = config or load_perception_config()
    spec = config.object_tag(object_name)
    camera = camera or load_camera_info(config_path(config.camera_info_file or "camera_d415.yaml"))
    tag = object_tag(
        spec.tag_id,
        config.tags.size_of(spec.tag_id),
        config.base_T_grasp,
        planar,
        spec.object_T_tag,
    )
    return render_tags(camera, config.base_T_camera, [tag], settings=settings, rng=rng)
