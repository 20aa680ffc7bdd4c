"""Writes config/objects.yaml: the benchmark set (T + rpg01..rpg12) and test shapes.

Run `python -m certgrasp_ros.geometry.benchmark_set [PATH]` to regenerate the file; the
output is a pure function of the parameters below (seeded NumPy generators), so the shipped
file is reproducible. Every shape is translated so its area centroid is the origin: the
object frame origin is the goal-pose reference point.

Random polygons: 4, 5, 6, 4, ... vertices, average radius 5 cm (about 10 cm across),
irregularity 0.5, spikiness 0.3; a draw is rejected (and the same generator drawn again)
unless every interior angle is >= 40°, every edge >= 2.5 cm and the diameter is 8-13 cm,
so no slivers and four fingers have room. The seed and the number of rejected draws are
stored with each object.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import yaml
from shapely.geometry import Polygon

from certgrasp_ros.geometry.random_polygons import area_centroid, interior_angles, random_polygon

RPG_PARAMS = {
    "avg_radius": 0.05,
    "irregularity": 0.5,
    "spikiness": 0.3,
}
RPG_BASE_SEED = 2019
RPG_COUNT = 12
MIN_ANGLE_DEG = 40.0
MIN_EDGE = 0.025  # m
DIAMETER_RANGE = (0.08, 0.13)  # m
DECIMALS = 7  # 0.1 µm: rounding moves the centroid by < 1e-7 m


def acceptable(vertices: np.ndarray) -> bool:
    """No slivers: interior angles >= MIN_ANGLE_DEG, edges >= MIN_EDGE, diameter in range."""
    v = np.asarray(vertices, dtype=float)
    edges = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
    diameter = float(np.max(np.linalg.norm(v[:, None] - v[None, :], axis=-1)))
    return (
        float(np.min(interior_angles(v))) >= math.radians(MIN_ANGLE_DEG)
        and float(np.min(edges)) >= MIN_EDGE
        and DIAMETER_RANGE[0] <= diameter <= DIAMETER_RANGE[1]
    )


def benchmark_polygon(index: int) -> tuple[np.ndarray, dict]:
    """Random polygon number `index` (1-based), centred, with its generation record."""
    n_vertices = 4 + (index - 1) % 3
    seed = RPG_BASE_SEED + index
    v, rejected = acceptable_polygon(np.random.default_rng(seed), n_vertices)
    if v is None:
        raise RuntimeError(f"no acceptable polygon for rpg{index:02d}")
    record = {"seed": seed, "n_vertices": n_vertices, **RPG_PARAMS, "rejected": rejected}
    return v, record


def acceptable_polygon(
    rng: np.random.Generator, n_vertices: int, max_draws: int = 10_000
) -> tuple[np.ndarray | None, int]:
    """(centred polygon, draws rejected) with the benchmark set's parameters and filter, so
    a generated load test holds the same kind of shapes as the benchmark; None if every
    draw was rejected."""
    for rejected in range(max_draws):
        v = random_polygon(rng, n_vertices, **RPG_PARAMS)
        if acceptable(v):
            return _centred(v), rejected
    return None, max_draws


def t_shape() -> np.ndarray:
    """The paper's T: a 10.3 x 3.55 cm bar centred on top of a 3.3 x 8.25 cm stem."""
    bw, bh, sw, sh = 0.103, 0.0355, 0.033, 0.0825
    v = np.array(
        [
            [-sw / 2, 0.0],
            [sw / 2, 0.0],
            [sw / 2, sh],
            [bw / 2, sh],
            [bw / 2, sh + bh],
            [-bw / 2, sh + bh],
            [-bw / 2, sh],
            [-sw / 2, sh],
        ]
    )
    return _centred(v)


def extra_shapes() -> dict[str, dict]:
    """Extra shapes the planner's tests use (not part of the benchmark set)."""
    side = 0.10
    tri = np.array([[0.0, 0.0], [side, 0.0], [side / 2, side * math.sqrt(3) / 2]])
    bar = np.array([[0.0, 0.0], [0.12, 0.0], [0.12, 0.015], [0.0, 0.015]])
    square = np.array([[0.0, 0.0], [side, 0.0], [side, side], [0.0, side]])
    ell = np.array([[0.0, 0.0], [0.10, 0.0], [0.10, 0.04], [0.04, 0.04], [0.04, 0.10], [0.0, 0.10]])
    # 10 cm square with a centred 5 cm square hole, as four convex bars
    o, i = 0.05, 0.025
    frame = [
        [[-o, -o], [o, -o], [o, -i], [-o, -i]],  # bottom
        [[-o, i], [o, i], [o, o], [-o, o]],  # top
        [[-o, -i], [-i, -i], [-i, i], [-o, i]],  # left
        [[i, -i], [o, -i], [o, i], [i, i]],  # right
    ]
    return {
        "triangle": {"polygon": _rounded(_centred(tri))},
        "thin_bar": {"polygon": _rounded(_centred(bar))},
        "square": {"polygon": _rounded(_centred(square))},
        "L_shape": {"polygon": _rounded(_centred(ell))},
        "square_frame": {"pieces": frame},
    }


def benchmark_document() -> dict:
    objects: dict[str, dict] = {
        "T": {
            "polygon": _rounded(t_shape()),
            "description": "paper's T: 10.3 x 3.55 cm bar on a 3.3 x 8.25 cm stem",
        }
    }
    names = ["T"]
    for k in range(1, RPG_COUNT + 1):
        v, record = benchmark_polygon(k)
        name = f"rpg{k:02d}"
        objects[name] = {"polygon": _rounded(v), "generator": record}
        names.append(name)
    objects.update(extra_shapes())
    return {"benchmark": names, "objects": objects}


HEADER = """\
# Benchmark objects for certgrasp_ros (metres; object frame origin = area centroid = goal
# pose reference point). GENERATED by certgrasp_ros.geometry.benchmark_set.write_benchmark_set
# (python -m certgrasp_ros.geometry.benchmark_set config/objects.yaml); do not edit by hand.
# `benchmark` lists the benchmark set (the paper's T and 12 Auer-Held random polygons with
# 4-6 vertices, ~10 cm across); the other objects are simple shapes used by tests.
"""


def write_benchmark_set(path: str | Path | None = None) -> Path:
    """Write the benchmark YAML to `path` (default: the source tree's config/objects.yaml)."""
    if path is None:
        path = Path(__file__).resolve().parents[2] / "config" / "objects.yaml"
    path = Path(path)
    text = yaml.safe_dump(benchmark_document(), sort_keys=False, default_flow_style=None, width=100)
    path.write_text(HEADER + text)
    return path


def _centred(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if Polygon(v).exterior.is_ccw is False:
        v = v[::-1]
    return v - area_centroid(v)


def _rounded(v: np.ndarray) -> list[list[float]]:
    return [[round(float(x), DECIMALS), round(float(y), DECIMALS)] for x, y in v]


if __name__ == "__main__":
    print(write_benchmark_set(sys.argv[1] if len(sys.argv) > 1 else None))
