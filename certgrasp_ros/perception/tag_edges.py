"""Sub-pixel tag corners that do not depend on knowing the camera's gamma.

A blurred edge crosses the middle level between dark and bright at the true edge only in
linear light; in gamma-encoded values the crossing moves towards the dark side by a
fraction of the blur, so a detector that assumes the wrong gamma sees the black square
too small or too large and the range off by about 1.5 %. The tag itself tells the gamma:
its black border is exactly one cell wide. Where a white data cell touches the border,
the border has an inner edge besides its outer one (to the white margin); a gamma error
moves the two in opposite directions (both towards the black), an error in the assumed
corners moves them the same way. So the decoding gamma is the one at which the measured
border width matches the cell width the corners predict; with it, the outer edges are
located in linear light.

All sampling is done from the tag's own coordinates (cells, x right, y up, origin at the
centre) through the homography of the current corners into the ideal (undistorted) image
and, with a camera model, distorted into the raw image: straight edges stay straight, and
the inner edges are looked for only along the data cells the code makes white.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from certgrasp_ros.perception.camera_info import CameraModel

# Iterative corner undistortion to ~1e-6 px (OpenCV's default 5 iterations leave hundredths).
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-9)
_PROFILE_SAMPLES = 17  # samples per intensity profile across an edge
_GAMMA_RANGE = (0.3, 4.0)  # decoding gammas searched
_MIN_CONTRAST = 8.0  # grey levels between the ends of a usable profile (encoded)
_MIN_ON_LINE = 0.8  # share of a side's usable profiles that must lie on its line

# Tag sides in corner order: side k runs from corner k to corner k+1 (TL→TR, TR→BR, BR→BL,
# BL→TL as printed); `_ALONG` is its direction and `_OUT` its outward normal in tag cells.
_ALONG = np.array([[1.0, 0.0], [0.0, -1.0], [-1.0, 0.0], [0.0, 1.0]])
_OUT = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0]])


@dataclass(frozen=True)
class EdgeFit:
    """Refined corners (raw image px, TL, TR, BR, BL) and what was learnt on the way."""

    corners: np.ndarray
    gamma: float | None  # decoding gamma used: estimated, or the given override
    gamma_estimated: bool
    border_mismatch_px: float  # measured minus predicted border width at that gamma
    reason: str = ""  # non-empty: the corners are not trustworthy (occluded, no contrast)

    @property
    def ok(self) -> bool:
        return not self.reason


@dataclass(frozen=True)
class _Sites:
    """Where to look for edges, in tag cells: one row per profile, the outer edges first
    (`per_side` of them on each side, side after side), then the inner ones."""

    point: np.ndarray  # (n, 2) on the edge
    along: np.ndarray  # (n, 2) direction of the edge
    to_white: np.ndarray  # (n, 2) across the edge, from the black border to the white side
    side: np.ndarray  # (n,) which side of the square (0-3)
    position: np.ndarray  # (n,) coordinate along the side
    per_side: int  # outer sites per side

    @property
    def outer(self) -> int:
        return 4 * self.per_side


@functools.lru_cache(maxsize=256)
def _sites(cells_white: bytes, cells: int) -> _Sites:
    """Outer-edge sites along every side, inner-edge sites along the white data cells.

    Both keep 0.8 cells from the square's corners (where two edges meet), inner sites
    also 0.35 cells from any black cell along the border row (where the edge turns).
    """
    white = np.frombuffer(cells_white, dtype=bool).reshape(cells, cells)
    half = cells / 2.0
    outer_pos = np.arange(-half + 0.8, half - 0.8 + 1e-9, 0.2)
    inner_pos = np.arange(-half + 1.0, half - 1.0 + 1e-9, 0.1)
    margin = 0.35

    def is_white(q: np.ndarray) -> np.ndarray:
        col = np.clip(np.floor(q[:, 0] + half).astype(int), 0, cells - 1)
        row = np.clip(np.floor(half - q[:, 1]).astype(int), 0, cells - 1)
        return white[row, col]

    outer, inner = [], []
    for k in range(4):
        along, out = _ALONG[k], _OUT[k]
        pts = outer_pos[:, None] * along + half * out
        n = len(outer_pos)
        outer.append((pts, np.tile(along, (n, 1)), np.tile(out, (n, 1)), np.full(n, k), outer_pos))
        pts = inner_pos[:, None] * along + (half - 1.0) * out
        row_centre = pts - 0.5 * out  # centre line of the data row next to the border
        keep = np.logical_and.reduce(
            [is_white(row_centre + t * along) for t in (-margin, 0.0, margin)]
        )
        n = int(keep.sum())
        inner.append(
            (
                pts[keep],
                np.tile(along, (n, 1)),
                np.tile(-out, (n, 1)),
                np.full(n, k),
                inner_pos[keep],
            )
        )
    point, along, to_white, side, position = (
        np.concatenate(c) for c in zip(*outer, *inner, strict=True)
    )
    return _Sites(point, along, to_white, side, position, len(outer_pos))


def sites_for(white_cells: np.ndarray) -> _Sites:
    """Sites of a tag whose printed cells (True = white, row 0 at the top) are given."""
    white_cells = np.ascontiguousarray(white_cells, dtype=bool)
    return _sites(white_cells.tobytes(), white_cells.shape[0])


def _undistort(points: np.ndarray, camera: CameraModel | None) -> np.ndarray:
    if camera is None or not camera.has_distortion:
        return points
    return cv2.undistortImagePoints(
        points.reshape(-1, 1, 2).astype(np.float64),
        camera.K,
        camera.dist_coeffs,
        criteria=UNDISTORT_CRITERIA,
    ).reshape(points.shape)


def _distort(points: np.ndarray, camera: CameraModel | None) -> np.ndarray:
    if camera is None or not camera.has_distortion:
        return points
    flat = points.reshape(-1, 2)
    ray = np.c_[flat, np.ones(len(flat))] @ np.linalg.inv(camera.K).T
    px, _ = cv2.projectPoints(ray, np.zeros(3), np.zeros(3), camera.K, camera.dist_coeffs)
    return px.reshape(points.shape)


def _homography(ideal_corners: np.ndarray, half: float) -> np.ndarray:
    tag = np.array([[-half, half], [half, half], [half, -half], [-half, -half]], np.float32)
    return cv2.getPerspectiveTransform(tag, ideal_corners.astype(np.float32)).astype(float)


def _map(H: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Image points of tag points `q` (n, 2) and the homography's Jacobians there (n, 2, 2)."""
    h = np.c_[q, np.ones(len(q))] @ H.T
    p = h[:, :2] / h[:, 2:]
    J = (H[None, :2, :2] - p[:, :, None] * H[None, 2:3, :2]) / h[:, 2, None, None]
    return p, J


def _row_median(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Median of each row's masked entries (NaN for an empty row); np.nanmedian goes
    through masked arrays and costs ~100 times more on rows this short."""
    ordered = np.sort(np.where(mask, values, np.inf), axis=1)
    n = mask.sum(axis=1)
    rows = np.arange(len(values))
    lo, hi = np.maximum((n - 1) // 2, 0), np.maximum(n // 2, 0)
    with np.errstate(invalid="ignore"):
        median = (ordered[rows, lo] + ordered[rows, hi]) / 2.0
    return np.where(n > 0, median, np.nan)


def _robust_lines(t: np.ndarray, y: np.ndarray, valid: np.ndarray) -> tuple:
    """Per row of (4, m) samples, the line y = a + b·t fitted to the valid samples with
    outliers dropped: start from medians (robust to up to half the samples being off,
    e.g. where something covers part of an edge), then least squares over the samples
    within 3 robust sigmas (at least 0.1 px), a few times. Returns a, b, the samples kept
    (a, b are NaN for a row without valid samples)."""
    # slope from the medians of the two halves (samples are ordered along the side)
    half = t.shape[1] // 2
    halves = np.concatenate([y[:, :half], y[:, half : 2 * half]])
    masks = np.concatenate([valid[:, :half], valid[:, half : 2 * half]])
    ends = _row_median(halves, masks)
    w = masks.astype(float)
    t_mid = (np.concatenate([t[:, :half], t[:, half : 2 * half]]) * w).sum(1) / np.maximum(
        w.sum(1), 1.0
    )
    span = t_mid[4:] - t_mid[:4]
    b = (ends[4:] - ends[:4]) / np.where(np.abs(span) > 1e-9, span, 1.0)
    b = np.where(np.isfinite(b), b, 0.0)
    a = _row_median(y - b[:, None] * t, valid)
    keep = valid
    for _ in range(3):
        r = np.abs(y - a[:, None] - b[:, None] * t)
        sigma = 1.4826 * _row_median(r, keep)
        with np.errstate(invalid="ignore"):
            keep = valid & (r <= np.maximum(3.0 * sigma, 0.1)[:, None])
        a, b = _weighted_lines(t, y, keep)
    return a, b, keep


def _weighted_lines(t: np.ndarray, y: np.ndarray, keep: np.ndarray) -> tuple:
    """Least-squares y = a + b·t per row over the kept samples (a NaN for an empty row)."""
    w = keep.astype(float)
    sw = np.maximum(w.sum(axis=1), 1.0)
    mt, my = (w * t).sum(axis=1) / sw, (w * y).sum(axis=1) / sw
    var = (w * (t - mt[:, None]) ** 2).sum(axis=1)
    b = (w * (t - mt[:, None]) * (y - my[:, None])).sum(axis=1) / np.maximum(var, 1e-12)
    return np.where(keep.any(axis=1), my - b * mt, np.nan), b


def _intersections(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray | None:
    """Corner i joins sides i-1 and i."""
    A = np.stack([np.roll(normals, 1, axis=0), normals], axis=1)
    if np.abs(np.linalg.det(A)).min() < 1e-6:
        return None
    rhs = np.stack([np.roll(offsets, 1), offsets], axis=1)
    return np.linalg.solve(A, rhs[..., None])[..., 0]


class _Profiles:
    """Intensity profiles across every site's edge for one set of corners."""

    def __init__(
        self,
        roi: np.ndarray,
        origin: np.ndarray,
        sites: _Sites,
        H: np.ndarray,
        camera: CameraModel | None,
    ) -> None:
        self.sites, self.roi = sites, roi
        p, J = _map(H, sites.point)
        d = np.einsum("nij,nj->ni", J, sites.along)
        n = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.linalg.norm(d, axis=1)[:, None]
        width = np.einsum("ni,ni->n", n, np.einsum("nij,nj->ni", J, sites.to_white))
        n *= np.sign(width)[:, None]  # px per cell across the edge, black → white
        self.point, self.normal = p, n
        self.half_width = np.clip(0.45 * np.abs(width), 0.8, 3.0)
        # Profiles are straight in the ideal image; over a few pixels the distortion is
        # affine, so distorting the two ends and interpolating between them is exact enough.
        ends = np.stack([p - self.half_width[:, None] * n, p + self.half_width[:, None] * n], 1)
        ends = _distort(ends, camera) - origin
        tau = np.linspace(0.0, 1.0, _PROFILE_SAMPLES)[None, :, None]
        raw = ends[:, :1] + tau * (ends[:, 1:] - ends[:, :1])
        self.step = 2.0 * self.half_width / (_PROFILE_SAMPLES - 1)
        self.map_x = np.ascontiguousarray(raw[..., 0], dtype=np.float32)
        self.map_y = np.ascontiguousarray(raw[..., 1], dtype=np.float32)
        encoded = self.sample(None)
        contrast = encoded[:, -3:].mean(axis=1) - encoded[:, :3].mean(axis=1)
        self.valid = contrast >= _MIN_CONTRAST
        # Each side's frame in the ideal image: origin and direction of the predicted
        # line, its normal, and every site's coordinate along it.
        n_outer, m = sites.outer, sites.per_side
        outer_p = p[:n_outer].reshape(4, m, 2)
        self.origin = outer_p[:, 0]
        self.direction = np.stack([n[:n_outer:m, 1], -n[:n_outer:m, 0]], axis=1)
        self.side_normal = n[:n_outer:m]
        self.t_outer = np.einsum("kmi,ki->km", outer_p - self.origin[:, None], self.direction)
        k = sites.side[n_outer:]
        self.inner_side = k
        self.t_inner = np.einsum("ni,ni->n", p[n_outer:] - self.origin[k], self.direction[k])
        self._kept: np.ndarray | None = None

    def sample(self, gamma: float | None) -> np.ndarray:
        """Profiles in linear light for a decoding `gamma` (None: the encoded values)."""
        if gamma is None:
            image = self.roi.astype(np.float32)
        else:
            lut = (255.0 * (np.arange(256) / 255.0) ** gamma).astype(np.float32)
            image = lut[self.roi]
        return cv2.remap(
            image, self.map_x, self.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )

    def crossings(self, gamma: float | None) -> tuple[np.ndarray, np.ndarray]:
        """Offset (px, towards white) of each edge from the site's predicted point, and
        whether the profile crossed the middle level."""
        prof = self.sample(gamma)
        dark = prof[:, :3].mean(axis=1)
        bright = prof[:, -3:].mean(axis=1)
        level = (dark + bright) / 2.0
        above = prof >= level[:, None]
        j = np.argmax(above, axis=1)
        ok = self.valid & above.any(axis=1) & (j > 0)
        jj = np.maximum(j, 1)
        rows = np.arange(len(prof))
        p0, p1 = prof[rows, jj - 1], prof[rows, jj]
        frac = (level - p0) / np.where(p1 > p0, p1 - p0, 1.0)
        offset = -self.half_width + (jj - 1 + frac) * self.step
        return offset, ok

    def side_lines(self, offset: np.ndarray, ok: np.ndarray) -> tuple:
        """Robust line of the outer edge offsets along each side: a, b, samples kept."""
        n_outer = self.sites.outer
        return _robust_lines(
            self.t_outer, offset[:n_outer].reshape(4, -1), ok[:n_outer].reshape(4, -1)
        )

    def border_mismatch(self, gamma: float | None) -> tuple[float, int]:
        """Measured minus predicted border width (px) over the inner sites, and how many
        took part.

        Each side's outer edge line is evaluated at its inner sites, so that a slightly
        rotated prediction does not count as width. A trimmed mean (a fifth off each end)
        keeps a few disturbed cells from moving the gamma.
        """
        offset, ok = self.crossings(gamma)
        if self._kept is None:  # which outer samples are on their lines: fixed per pass
            self._kept = self.side_lines(offset, ok)[2]
        n_outer = self.sites.outer
        a, b = _weighted_lines(
            self.t_outer, offset[:n_outer].reshape(4, -1), self._kept & ok[:n_outer].reshape(4, -1)
        )
        inner_ok = ok[self.sites.outer :] & np.isfinite(a[self.inner_side])
        k = self.inner_side[inner_ok]
        if len(k) == 0:
            return math.nan, 0
        width = np.sort(offset[self.sites.outer :][inner_ok] + a[k] + b[k] * self.t_inner[inner_ok])
        cut = len(width) // 5
        return float(width[cut : len(width) - cut].mean()), len(k)

    def corners(self, offset: np.ndarray, ok: np.ndarray) -> tuple:
        """Corners in the ideal image from the four edge lines, and per side the share of
        its usable profiles that lie on its line."""
        a, b, keep = self.side_lines(offset, ok)
        base = self.origin + a[:, None] * self.side_normal  # the line's point at t = 0
        along = self.direction + b[:, None] * self.side_normal
        normal = np.stack([along[:, 1], -along[:, 0]], axis=1)
        normal /= np.linalg.norm(normal, axis=1)[:, None]
        on_line = keep.sum(axis=1) / np.maximum(ok[: self.sites.outer].reshape(4, -1).sum(1), 1)
        return _intersections(normal, np.einsum("ki,ki->k", normal, base)), on_line


class _Untrusted(Exception):
    """Why the corners cannot be trusted: each step that finds a reason raises it, and the
    refinement ends with that reason (and the border mismatch, where one was measured)."""

    def __init__(self, reason: str, mismatch: float = math.nan) -> None:
        super().__init__(reason)
        self.reason, self.mismatch = reason, mismatch


@dataclass(frozen=True)
class _Region:
    """The part of the image around the tag and what it takes to sample the edge profiles
    there for any set of corners."""

    roi: np.ndarray  # gray values around the tag
    origin: np.ndarray  # (2,) raw image position of the roi's first pixel
    sites: _Sites
    half: float  # half the tag's side in cells
    camera: CameraModel | None

    def profiles(self, ideal: np.ndarray) -> _Profiles:
        """Profiles across the edges predicted by corners `ideal` (undistorted image)."""
        H = _homography(ideal, self.half)
        return _Profiles(self.roi, self.origin, self.sites, H, self.camera)


def refine_tag_corners(
    gray: np.ndarray,
    corners: np.ndarray,
    white_cells: np.ndarray,
    *,
    camera: CameraModel | None = None,
    gamma: float | None = None,
    passes: int = 6,
    tolerance_px: float = 0.01,
) -> EdgeFit:
    """Corners of the tag's outer black square located in linear light.

    `white_cells`: the printed tag's cells (True = white, row 0 at the top, border
    included). `gamma`: decode with this gamma instead of estimating it. `camera`: raw
    image with this distortion (None: an ideal pinhole image). The first pass locates
    the edges with a nominal gamma from OpenCV's corners (off by 1-1.5 px on blurred
    images); the following ones estimate the gamma from the border width and relocate
    the edges, until the corners move less than `tolerance_px`.
    """
    start = np.asarray(corners, dtype=float).reshape(4, 2)
    cells = white_cells.shape[0]
    sites = sites_for(white_cells)
    side_px = float(np.mean(np.linalg.norm(start - np.roll(start, -1, axis=0), axis=1)))
    try:
        if side_px < 2.0 * cells:
            raise _Untrusted(f"tag too small ({side_px:.0f} px) to locate its edges")
        roi, origin = _crop(gray, start, side_px)
        region = _Region(roi, origin, sites, cells / 2.0, camera)
        ideal = _undistort(start, camera)
        ideal, current_gamma, mismatch = _locate_edges(region, ideal, gamma, passes, tolerance_px)
    except _Untrusted as untrusted:
        return EdgeFit(start, gamma, gamma is None, untrusted.mismatch, untrusted.reason)
    refined = _distort(ideal, camera)
    cell = side_px / cells
    if np.max(np.linalg.norm(refined - start, axis=1)) > max(2.5, 0.6 * cell):
        return EdgeFit(
            start,
            current_gamma,
            gamma is None,
            mismatch,
            "refined corners wandered off the detected square",
        )
    return EdgeFit(refined, current_gamma, gamma is None, mismatch)


def _crop(gray: np.ndarray, start: np.ndarray, side_px: float) -> tuple[np.ndarray, np.ndarray]:
    """The image around the detected corners, with room for the profiles and for corners
    that are off by a fraction of the side, and the raw image position of its origin."""
    pad = int(np.ceil(0.3 * side_px)) + 6
    x0 = max(0, int(np.floor(start[:, 0].min())) - pad)
    y0 = max(0, int(np.floor(start[:, 1].min())) - pad)
    x1 = min(gray.shape[1], int(np.ceil(start[:, 0].max())) + pad + 1)
    y1 = min(gray.shape[0], int(np.ceil(start[:, 1].max())) + pad + 1)
    return np.ascontiguousarray(gray[y0:y1, x0:x1]), np.array([x0, y0], dtype=float)


def _locate_edges(
    region: _Region, ideal: np.ndarray, gamma: float | None, passes: int, tolerance_px: float
) -> tuple[np.ndarray, float, float]:
    """The fixed point of corners and gamma: each pass samples the profiles of the current
    corners, re-estimates the gamma from them (unless it is given) and relocates the edges.
    Returns the corners (undistorted image), the gamma and the border mismatch left;
    raises _Untrusted when a pass cannot go on."""
    current_gamma = 2.2 if gamma is None else gamma
    mismatch, slope = math.nan, None
    for i in range(passes):
        prof = region.profiles(ideal)
        if gamma is None and i > 0:
            current_gamma, mismatch, slope = _solve_gamma(prof, current_gamma, slope)
            if not math.isfinite(current_gamma):
                raise _Untrusted(
                    "too few white cells along the border with contrast to estimate the gamma",
                    mismatch,
                )
        elif gamma is not None:
            mismatch = prof.border_mismatch(gamma)[0]
        new = _pass_corners(prof, current_gamma, check_straight=i > 0)
        moved = float(np.max(np.abs(new - ideal)))
        ideal = new
        if moved < tolerance_px and i >= (1 if gamma is not None else 2):
            break
    return ideal, current_gamma, mismatch


def _pass_corners(prof: _Profiles, gamma: float, check_straight: bool) -> np.ndarray:
    """Corners (undistorted image) from the edges located at decoding `gamma`; raises
    _Untrusted when a side lacks contrast, the lines do not meet or (`check_straight`,
    once the gamma is estimated) a side is bent, i.e. partly covered."""
    offset, ok = prof.crossings(gamma)
    n_outer, m = prof.sites.outer, prof.sites.per_side
    use = ok[:n_outer].reshape(4, m)
    short = np.flatnonzero(use.sum(axis=1) < max(4, m // 2))
    if len(short):
        raise _Untrusted(
            f"side {int(short[0]) + 1} of 4 has too little contrast (occluded or out of the image)"
        )
    new, on_line = prof.corners(offset, ok)
    if new is None or not np.all(np.isfinite(new)):
        raise _Untrusted("edge lines do not meet")
    bent = np.flatnonzero(on_line < _MIN_ON_LINE)
    if len(bent) and check_straight:
        k = int(bent[0])
        raise _Untrusted(
            f"side {k + 1} of 4 is not straight ({100 * (1 - on_line[k]):.0f} % "
            "of its edge off the line: partly occluded?)"
        )
    return new


def _solve_gamma(prof: _Profiles, start: float, slope: float | None) -> tuple:
    """Decoding gamma at which the border width matches the prediction: secant steps on
    log gamma kept inside _GAMMA_RANGE, the first one with the `slope` (px per unit of
    log gamma) of the previous pass when there is one. Returns the gamma, the mismatch
    left (px) and the slope."""
    lo, hi = (math.log(g) for g in _GAMMA_RANGE)
    x0 = min(max(math.log(start), lo), hi)
    f0, used = prof.border_mismatch(math.exp(x0))
    if used < 6 or not math.isfinite(f0):
        return math.nan, f0, slope
    if abs(f0) < 5e-4:
        return math.exp(x0), f0, slope
    step = -f0 / slope if slope else (0.1 if f0 < 0 else -0.1)
    x1 = min(max(x0 + step, lo), hi)
    f1, _ = prof.border_mismatch(math.exp(x1))
    for _ in range(8):
        if abs(f1) < 5e-4 or f1 == f0:
            break
        slope = (f1 - f0) / (x1 - x0)
        x2 = min(max(x1 - f1 / slope, lo), hi)
        x0, f0 = x1, f1
        x1 = x2
        f1, _ = prof.border_mismatch(math.exp(x1))
    if f1 != f0 and x1 != x0:
        slope = (f1 - f0) / (x1 - x0)
    return math.exp(x1), f1, slope
