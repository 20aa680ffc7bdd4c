"""Where each arm can put its gripper centre on the grasp plane, as a convex polygon.

Sampling: a grid of gripper centres (x, y) in the grasp frame; at every point, for every yaw
candidate and at two heights (on the plane and at the approach height above it), the fingers
vertical, IK must converge within the joint limits (minus the IK margin). The grid is swept
by a flood fill from the point nearest the arm's preferred posture, each solve seeded by its
already-solved neighbour, so the sampled set is what the seeded trajectory IK can follow.

Convex inner approximation: start from the convex hull of the reachable connected component
and cut away, one half-plane at a time, every grid point inside that is not reachable (each
cut keeps as many reachable points as possible). Every grid point of the final polygon is
reachable for every yaw at both heights. Between grid points this is a sampled claim, so the
polygon is then validated at random interior points (seeded from the nearest grid solution)
and shrunk towards its centroid until they pass too. The trajectory check stays the final
word: a plan whose IK fails is refused, never returned.
"""

from __future__ import annotations

import json
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

from certgrasp_ros.paths import config_path
from certgrasp_ros.robot.config import RobotConfig, load_robot_config
from certgrasp_ros.robot.ik import arm_seeds, solve_arm_ik_seeds
from certgrasp_ros.robot.model import ArmKinematics, RobotModel

CACHE_FORMAT = "certgrasp-reach/1"
# Bump when sampling, fitting or IK code changes what a region means: old caches are refused.
ALGORITHM_VERSION = 3
_CUT_DIRECTIONS = 32
_START_TRIES = 10  # flood-fill starts tried before declaring an arm unable to reach the plane


@dataclass(frozen=True)
class ReachRegion:
    """One arm's convex reach region on the grasp plane: A @ [x, y] <= b (grasp frame, m)."""

    arm: str
    A: np.ndarray  # (m, 2)
    b: np.ndarray  # (m,)
    vertices: np.ndarray  # (k, 2) CCW
    grid_x: np.ndarray  # (nx,)
    grid_y: np.ndarray  # (ny,)
    reachable: np.ndarray  # (ny, nx) bool: reachable for every yaw at both heights
    validation_points: int
    validation_shrinks: int

    @property
    def area(self) -> float:
        x, y = self.vertices[:, 0], self.vertices[:, 1]
        return float(0.5 * abs(x @ np.roll(y, -1) - y @ np.roll(x, -1)))

    def contains(self, xy: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(self.A @ np.asarray(xy, float) <= self.b + tol))

    def to_dict(self) -> dict:
        return {
            "arm": self.arm,
            "A": self.A.tolist(),
            "b": self.b.tolist(),
            "vertices": self.vertices.tolist(),
            "grid_x": self.grid_x.tolist(),
            "grid_y": self.grid_y.tolist(),
            "reachable": self.reachable.astype(int).tolist(),
            "validation_points": self.validation_points,
            "validation_shrinks": self.validation_shrinks,
            "area_m2": self.area,
        }

    @classmethod
    def from_dict(cls, d: dict) -> ReachRegion:
        return cls(
            arm=d["arm"],
            A=np.asarray(d["A"], float),
            b=np.asarray(d["b"], float),
            vertices=np.asarray(d["vertices"], float),
            grid_x=np.asarray(d["grid_x"], float),
            grid_y=np.asarray(d["grid_y"], float),
            reachable=np.asarray(d["reachable"], bool),
            validation_points=int(d["validation_points"]),
            validation_shrinks=int(d["validation_shrinks"]),
        )


# ----- sampling ---------------------------------------------------------------------------
def _heights(cfg: RobotConfig) -> tuple[float, ...]:
    return (0.0, cfg.approach_height) if cfg.approach_height > 0 else (0.0,)


def sample_reachability(
    robot: RobotModel, arm: ArmKinematics, xs: np.ndarray, ys: np.ndarray
) -> tuple[np.ndarray, dict[tuple[int, int], list[np.ndarray]]]:
    """Reachable mask (ny, nx) for all yaw candidates and both heights, plus the solutions
    (one full q per yaw/height pair) at every reachable grid point."""
    cfg = robot.cfg
    poses = [(yaw, h) for yaw in cfg.yaw_candidates for h in _heights(cfg)]
    q_home = robot.seed_configuration()
    q_home[arm.q_idx] = arm.config.preferred
    # start at the grid point nearest the tool position of the preferred posture
    robot.forward(q_home)
    home_xy = robot.to_grasp(robot.data.oMf[arm.tool_frame].translation)[:2]
    gx, gy = np.meshgrid(xs, ys)
    reachable = np.zeros(gx.shape, bool)
    # per-arm limits (e.g. each arm on its own side: there is no arm-arm collision model);
    # cells outside count as visited and are never sampled
    visited = np.zeros(gx.shape, bool)
    for lim, g in ((arm.config.reach_x, gx), (arm.config.reach_y, gy)):
        if lim is not None:
            visited |= (g < lim[0] - 1e-9) | (g > lim[1] + 1e-9)
    solutions: dict[tuple[int, int], list[np.ndarray]] = {}
    # flood from the cell nearest the preferred posture; if that cell fails, from the next
    # nearest ones (a few tries)
    by_distance = np.argsort(((gx - home_xy[0]) ** 2 + (gy - home_xy[1]) ** 2).ravel())
    starts = [np.unravel_index(k, gx.shape) for k in by_distance if not visited.ravel()[k]]
    for start in starts[:_START_TRIES]:
        if reachable.any():
            break
        queue: deque[tuple[tuple[int, int], list[np.ndarray] | None]] = deque([(start, None)])
        visited[start] = True
        while queue:
            cell, parent = queue.popleft()
            xy = (gx[cell], gy[cell])
            sols = []
            for k, (yaw, h) in enumerate(poses):
                target = robot.tool_target(xy, yaw, h)
                seeds = ([parent[k]] if parent is not None else []) + arm_seeds(
                    robot, arm, q_home, yaw
                )
                res = solve_arm_ik_seeds(robot, arm, target, seeds)
                if not res.converged:
                    break
                sols.append(res.q)
            if len(sols) != len(poses):
                continue
            reachable[cell] = True
            solutions[cell] = sols
            i, j = cell
            for ni, nj in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
                if 0 <= ni < gx.shape[0] and 0 <= nj < gx.shape[1] and not visited[ni, nj]:
                    visited[ni, nj] = True
                    queue.append(((ni, nj), sols))
    return reachable, solutions


# ----- convex inner approximation ----------------------------------------------------------
def _halfplanes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A, b of a CCW convex polygon (outward unit normals)."""
    edges = np.roll(vertices, -1, axis=0) - vertices
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.einsum("ij,ij->i", normals, vertices)


def _clip(vertices: np.ndarray, a: np.ndarray, c: float) -> np.ndarray:
    """Convex polygon ∩ {x : a.x <= c} (Sutherland-Hodgman with one plane)."""
    out = []
    n = len(vertices)
    for k in range(n):
        p, q = vertices[k], vertices[(k + 1) % n]
        fp, fq = a @ p - c, a @ q - c
        if fp <= 0:
            out.append(p)
        if fp * fq < 0:
            out.append(p + (q - p) * (fp / (fp - fq)))
    return np.asarray(out, float).reshape(-1, 2)


def _inside(vertices: np.ndarray, pts: np.ndarray, tol: float) -> np.ndarray:
    if len(vertices) < 3:
        return np.zeros(len(pts), bool)
    A, b = _halfplanes(vertices)
    return np.all(pts @ A.T <= b + tol, axis=1)


def _component(mask: np.ndarray) -> np.ndarray:
    """The largest 4-connected component of a boolean grid."""
    labels = np.zeros(mask.shape, int)
    best, best_size, label = 0, 0, 0
    for start in zip(*np.nonzero(mask), strict=True):
        if labels[start]:
            continue
        label += 1
        labels[start] = label
        stack, size = [start], 0
        while stack:
            i, j = stack.pop()
            size += 1
            for ni, nj in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
                if (
                    0 <= ni < mask.shape[0]
                    and 0 <= nj < mask.shape[1]
                    and mask[ni, nj]
                    and not labels[ni, nj]
                ):
                    labels[ni, nj] = label
                    stack.append((ni, nj))
        if size > best_size:
            best, best_size = label, size
    return labels == best if best else np.zeros(mask.shape, bool)


def convex_inner_polygon(xs: np.ndarray, ys: np.ndarray, reachable: np.ndarray) -> np.ndarray:
    """Vertices (CCW) of a convex polygon all of whose grid points are reachable."""
    gx, gy = np.meshgrid(xs, ys)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    good = reachable.ravel()
    comp = _component(reachable).ravel()
    if comp.sum() < 3:
        raise ValueError("fewer than three reachable grid points: no reach region")
    hull = ConvexHull(pts[comp])
    poly = pts[comp][hull.vertices]
    tol = 1e-9
    step = min(np.min(np.diff(xs)), np.min(np.diff(ys)))
    angles = np.linspace(0.0, 2.0 * np.pi, _CUT_DIRECTIONS, endpoint=False)
    dirs = np.column_stack([np.cos(angles), np.sin(angles)])
    while True:
        inside = _inside(poly, pts, tol)
        bad = np.flatnonzero(inside & ~good)
        if bad.size == 0:
            return poly
        # Cut the bad point nearest the centroid with the half-plane keeping most good points.
        centre = pts[inside & good].mean(axis=0) if np.any(inside & good) else poly.mean(axis=0)
        worst = bad[np.argmin(np.linalg.norm(pts[bad] - centre, axis=1))]
        best_poly, best_kept = None, -1
        for d in dirs:
            # keep {x : d.x <= d.p_bad - half a grid step}: the bad point ends up outside
            cut = _clip(poly, d, d @ pts[worst] - 0.5 * step)
            if len(cut) < 3:
                continue
            kept = int(np.count_nonzero(_inside(cut, pts, tol) & good))
            if kept > best_kept:
                best_poly, best_kept = cut, kept
        if best_poly is None:
            raise ValueError("reach region collapsed while cutting unreachable grid points")
        poly = best_poly


def _validate(
    robot: RobotModel,
    arm: ArmKinematics,
    poly: np.ndarray,
    xs,
    ys,
    solutions: dict,
    n: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, int]:
    """Shrink poly towards its centroid until n random interior points are reachable."""
    cfg = robot.cfg
    poses = [(yaw, h) for yaw in cfg.yaw_candidates for h in _heights(cfg)]
    cells = np.array(list(solutions.keys()))
    cell_xy = np.column_stack([xs[cells[:, 1]], ys[cells[:, 0]]])
    shrinks = 0
    while n > 0:
        A, b = _halfplanes(poly)
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        points = []
        while len(points) < n:
            p = rng.uniform(lo, hi)
            if np.all(A @ p <= b):
                points.append(p)
        failed = False
        for p in points:
            near = tuple(cells[np.argmin(np.linalg.norm(cell_xy - p, axis=1))])
            for k, (yaw, h) in enumerate(poses):
                target = robot.tool_target(p, yaw, h)
                res = solve_arm_ik_seeds(
                    robot,
                    arm,
                    target,
                    [solutions[near][k]] + arm_seeds(robot, arm, solutions[near][k], yaw),
                )
                if not res.converged:
                    failed = True
                    break
            if failed:
                break
        if not failed:
            break
        centroid = poly.mean(axis=0)
        poly = centroid + 0.95 * (poly - centroid)
        shrinks += 1
        if shrinks > 40:
            raise ValueError(f"arm {arm.name}: reach region did not validate")
    return poly, shrinks


def compute_reach_regions(
    cfg: RobotConfig | str,
    *,
    step: float | None = None,
    validation_samples: int | None = None,
    seed: int = 0,
) -> dict[str, ReachRegion]:
    """Sample, fit and validate every arm's reach region (seconds to minutes: cache it)."""
    cfg = load_robot_config(cfg)
    if cfg.reach is None:
        raise ValueError(f"robot {cfg.name!r} has no 'reach' sampling settings")
    robot = RobotModel(cfg)
    h = step or cfg.reach.step
    xs = np.arange(cfg.reach.x[0], cfg.reach.x[1] + 1e-9, h)
    ys = np.arange(cfg.reach.y[0], cfg.reach.y[1] + 1e-9, h)
    n_val = cfg.reach.validation_samples if validation_samples is None else validation_samples
    rng = np.random.default_rng(seed)
    regions = {}
    for name, arm in robot.arms.items():
        reachable, solutions = sample_reachability(robot, arm, xs, ys)
        poly = convex_inner_polygon(xs, ys, reachable)
        poly, shrinks = _validate(robot, arm, poly, xs, ys, solutions, n_val, rng)
        A, b = _halfplanes(poly)
        regions[name] = ReachRegion(name, A, b, poly, xs, ys, reachable, n_val, shrinks)
    return regions


# ----- caching ----------------------------------------------------------------------------
def cache_dir() -> Path:
    return Path.home() / ".cache" / "certgrasp_ros"


def _payload(cfg: RobotConfig, regions: dict[str, ReachRegion], seconds: float) -> dict:
    return {
        "format": CACHE_FORMAT,
        "algorithm": ALGORITHM_VERSION,
        "robot": cfg.name,
        "fingerprint": cfg.fingerprint(),
        "yaw_candidates": list(cfg.yaw_candidates),
        "heights": list(_heights(cfg)),
        "compute_time_s": seconds,
        "regions": {name: r.to_dict() for name, r in regions.items()},
    }


def _read(path: Path, cfg: RobotConfig) -> dict[str, ReachRegion] | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if (
        data.get("format") != CACHE_FORMAT
        or data.get("algorithm") != ALGORITHM_VERSION
        or data.get("fingerprint") != cfg.fingerprint()
    ):
        return None
    return {name: ReachRegion.from_dict(d) for name, d in data["regions"].items()}


def write_reach_cache(
    cfg: RobotConfig, regions: dict[str, ReachRegion], path: Path, seconds: float = 0.0
) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_payload(cfg, regions, seconds)))


def reach_regions(cfg: RobotConfig | str, *, compute: bool = True) -> dict[str, ReachRegion]:
    """Reach regions for a configuration: the shipped file in config/ if its fingerprint
    (hash of URDF + config) matches, else ~/.cache/certgrasp_ros/, else computed and cached
    there (unless compute=False, then FileNotFoundError)."""
    cfg = load_robot_config(cfg)
    shipped = config_path(cfg.reach.cache) if cfg.reach else None
    cached = cache_dir() / f"reach_{cfg.name}_{cfg.fingerprint()}.json"
    for path in (shipped, cached):
        if path is not None and path.is_file():
            regions = _read(path, cfg)
            if regions is not None:
                return regions
    if not compute:
        raise FileNotFoundError(f"no reach regions cached for robot {cfg.name!r}")
    t0 = time.perf_counter()
    regions = compute_reach_regions(cfg)
    write_reach_cache(cfg, regions, cached, time.perf_counter() - t0)
    return regions
