"""Planar objects: loading, validation and the convex pieces the planner and verifier use.

An object file (YAML or JSON, metres, object frame = goal frame) holds either
`polygon: [[x, y], ...]` (a simple polygon, either orientation) or
`pieces: [[[x, y], ...], ...]` (convex pieces whose union is the object; objects with holes
come this way), and optionally `name` and `finger_radius`. A multi-object file
(`config/objects.yaml`) holds `objects: {NAME: {...}}`; select one with `FILE#NAME`.
Every user mistake becomes one `InputError` line naming the problem.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import shapely
import yaml
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.polygon import orient

from certgrasp_ros.errors import InputError
from certgrasp_ros.file_io import read_text
from certgrasp_ros.geometry.decomposition import decompose, merge_convex_pairs
from certgrasp_ros.geometry.polygon_ops import (
    as_ccw,
    is_convex_ccw,
    remove_collinear,
    remove_duplicates,
    signed_area,
    to_polygon,
)
from certgrasp_ros.paths import config_path

MIN_DIAMETER = 0.005  # m; smaller than a finger: almost surely millimetres or centimetres
MAX_DIAMETER = 2.0  # m; larger than the robot's reach
MAX_COORD = 10.0  # m from the object frame's origin (the goal), as for plan files
# m; a finger radius beyond this is a unit mistake (the YuMi's fingers are ~0.01 m). The
# planner's --finger-radius and the object files' finger_radius share this bound.
MAX_FINGER_RADIUS = 0.1
# Relative area below which a polygon counts as degenerate (area / diameter^2).
MIN_AREA_RATIO = 1e-6
BENCHMARK_FILE = "objects.yaml"
DUPLICATE_TOL = 1e-9  # m; consecutive vertices closer than this are one vertex


@dataclass(frozen=True, eq=False)
class PlanarObject:
    """A rigid planar object as a union of convex pieces, in its own (goal) frame.

    `pieces` are read-only (k, 2) CCW arrays in metres; `polygon` is their union (a single
    polygon, possibly with holes). `source` says where it came from (file#name or "inline").
    """

    name: str
    pieces: list[np.ndarray]
    polygon: Polygon
    finger_radius: float | None = None
    source: str = "inline"

    @property
    def diameter(self) -> float:
        pts = np.vstack(self.pieces)
        return float(np.max(np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)))

    def to_dict(self) -> dict:
        """The plan-file form: name and pieces (plain lists)."""
        return {"name": self.name, "pieces": [p.tolist() for p in self.pieces]}


def object_from_polygon(
    points, name: str = "object", finger_radius: float | None = None, source: str = "inline"
) -> PlanarObject:
    """Validate a simple polygon (either orientation) and decompose it into convex pieces."""
    label = f"object '{name}': polygon"
    ring = _clean_ring(points, what=label)
    _check_size([ring], what=label)
    if _thickness(ring) < MIN_AREA_RATIO * _ring_diameter(ring):
        raise InputError(f"{label} is degenerate (all vertices on one line)")
    poly = Polygon(ring)
    if not poly.is_valid or not poly.exterior.is_simple:
        raise InputError(f"{label} is self-intersecting")
    _check_area([ring], labels=[label])
    poly = orient(poly, 1.0)
    pieces = decompose(poly)
    return _make(name, pieces, poly, finger_radius, source)


def object_from_pieces(
    pieces,
    name: str = "object",
    finger_radius: float | None = None,
    source: str = "inline",
    merge: bool = True,
) -> PlanarObject:
    """Validate convex pieces whose union is one connected object (holes allowed).

    With `merge`, touching pieces whose union is convex are merged (fewer MIQP binaries).
    """
    if not isinstance(pieces, Sequence) or isinstance(pieces, str) or len(pieces) == 0:
        raise InputError(f"object '{name}': pieces is empty or not a list of polygons")
    rings = []
    labels = [f"object '{name}': piece {k}" for k in range(len(pieces))]
    for label, piece in zip(labels, pieces, strict=True):
        ring = _clean_ring(piece, what=label)
        if _thickness(ring) < MIN_AREA_RATIO * _ring_diameter(ring):
            raise InputError(f"{label} is degenerate (zero or near-zero area)")
        ring = as_ccw(ring)
        if not Polygon(ring).is_valid:  # also catches star polygons that only turn left
            raise InputError(f"{label} is self-intersecting")
        if not is_convex_ccw(ring, tol=1e-9 * _ring_diameter(ring)):
            raise InputError(f"{label} is not convex")
        rings.append(remove_collinear(ring))
    _check_size(rings, what=f"object '{name}': pieces")
    _check_area(rings, labels=labels)
    union = shapely.union_all([to_polygon(r) for r in rings])
    if not isinstance(union, Polygon):
        n = len(union.geoms) if isinstance(union, MultiPolygon) else "several"
        raise InputError(
            f"object '{name}': pieces do not form one connected object ({n} separate parts)"
        )
    union = orient(union, 1.0)
    if merge:
        rings = merge_convex_pairs(rings)
    return _make(name, rings, union, finger_radius, source)


def object_from_dict(
    data: Mapping, name: str | None = None, source: str = "inline"
) -> PlanarObject:
    """An object from a parsed file: `polygon:` or `pieces:`, optional `name`, `finger_radius`."""
    if not isinstance(data, Mapping):
        raise InputError(f"{source}: object must be a mapping with 'polygon' or 'pieces'")
    obj_name = str(data.get("name") or name or "object")
    radius = data.get("finger_radius")
    if radius is not None:
        try:
            radius = float(radius)
        except (TypeError, ValueError):
            raise InputError(f"object '{obj_name}': finger_radius is not a number") from None
        if not math.isfinite(radius) or radius < 0.0 or radius > MAX_FINGER_RADIUS:
            raise InputError(
                f"object '{obj_name}': finger_radius {radius} must be in "
                f"[0, {MAX_FINGER_RADIUS:g}] m (units are metres)"
            )
    has_poly, has_pieces = "polygon" in data, "pieces" in data
    if has_poly == has_pieces:
        raise InputError(
            f"object '{obj_name}' ({source}): give exactly one of 'polygon' or 'pieces'"
        )
    if has_poly:
        return object_from_polygon(data["polygon"], obj_name, radius, source)
    return object_from_pieces(data["pieces"], obj_name, radius, source)


def load_object(spec: str | Path | Mapping | PlanarObject) -> PlanarObject:
    """Load an object from a file path, `FILE#NAME`, or a benchmark name.

    `spec` may be a path to .yaml/.yml/.json holding one object, `FILE#NAME` selecting from a
    multi-object file (`config/objects.yaml#T` finds the shipped file from anywhere), a bare
    name from the shipped `config/objects.yaml` (e.g. "T", "rpg03"), or an already parsed
    mapping.
    """
    if isinstance(spec, PlanarObject):
        return spec
    if isinstance(spec, Mapping):
        return object_from_dict(spec)
    text = str(spec).strip()
    if not text:
        raise InputError("object: empty object specification")
    file_part, _, obj_name = text.partition("#")
    path = Path(file_part)
    if not obj_name and path.suffix.lower() not in (".yaml", ".yml", ".json"):
        if path.exists():
            raise InputError(f"{text}: object files must end in .yaml, .yml or .json")
        return _load_named(_shipped_file(), text)
    path = _resolve_file(path)
    if obj_name:
        return _load_named(path, obj_name)
    data = _read_file(path)
    if (
        isinstance(data, Mapping)
        and "objects" in data
        and not ("polygon" in data or "pieces" in data)
    ):
        raise InputError(f"{path}: holds several objects; select one with {path}#NAME")
    return object_from_dict(data, name=path.stem, source=str(path))


def benchmark_names() -> list[str]:
    """Names of the benchmark set in the shipped objects.yaml (T and rpg01..rpg12)."""
    data = _read_file(_shipped_file())
    return [str(n) for n in data.get("benchmark", [])]


def object_names(path: str | Path | None = None) -> list[str]:
    """All object names in a multi-object file (default: the shipped objects.yaml)."""
    data = _read_file(_resolve_file(Path(path)) if path else _shipped_file())
    objects = data.get("objects", {}) if isinstance(data, Mapping) else {}
    return [str(n) for n in objects]


# --- internals -------------------------------------------------------------------------


def _shipped_file() -> Path:
    try:
        return config_path(BENCHMARK_FILE)
    except FileNotFoundError as exc:
        raise InputError(f"shipped {BENCHMARK_FILE} not found: {exc}") from None


def _resolve_file(path: Path) -> Path:
    if path.is_file():
        return path
    if path.parts and path.parts[0] == "config" and len(path.parts) == 2:
        shipped = _shipped_file().parent / path.name
        if shipped.is_file():
            return shipped
    raise InputError(f"{path}: object file not found")


def _load_named(path: Path, name: str) -> PlanarObject:
    data = _read_file(path)
    objects = data.get("objects") if isinstance(data, Mapping) else None
    if not isinstance(objects, Mapping):
        raise InputError(f"{path}: no 'objects' mapping to select '{name}' from")
    if name not in objects:
        known = ", ".join(map(str, objects))
        raise InputError(f"unknown object '{name}' in {path.name} (known: {known})")
    entry = objects[name]
    if isinstance(entry, Mapping) and "name" not in entry:
        entry = {**entry, "name": name}
    return _cached_object(path, name, entry)


def _cached_object(path: Path, name: str, entry) -> PlanarObject:
    key = (str(path.resolve()), path.stat().st_mtime_ns, name)
    return _object_cache(key, json.dumps(entry, sort_keys=True, default=str))


@lru_cache(maxsize=64)
def _object_cache(key: tuple, entry_json: str) -> PlanarObject:
    return object_from_dict(json.loads(entry_json), source=f"{key[0]}#{key[2]}")


def _read_file(path: Path):
    key = (str(path.resolve()), path.stat().st_mtime_ns)
    return _read_cached(key)


@lru_cache(maxsize=16)
def _read_cached(key: tuple):
    path = Path(key[0])
    text = read_text(path, "object file")
    try:
        if path.suffix.lower() == ".json":
            return json.loads(text)
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
        return yaml.load(text, Loader=loader)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: malformed JSON at line {exc.lineno}: {exc.msg}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "syntax error"
        raise InputError(f"{path}: malformed YAML{where}: {problem}") from None
    except RecursionError:
        raise InputError(f"{path}: nested too deeply") from None


def _clean_ring(points, what: str) -> np.ndarray:
    if points is None:
        raise InputError(f"{what} is empty")
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what}: vertices must be [x, y] number pairs") from None
    if arr.size == 0:
        raise InputError(f"{what} is empty")
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InputError(f"{what}: vertices must be [x, y] number pairs")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what}: non-finite coordinate (nan or inf)")
    if np.max(np.abs(arr)) > MAX_COORD:  # before any norm: 1e300 squared overflows
        raise InputError(
            f"{what}: a vertex is more than {MAX_COORD:g} m from the object "
            "frame's origin (units are metres)"
        )
    ring = remove_duplicates(arr, tol=DUPLICATE_TOL)
    if len(ring) < 3:
        raise InputError(f"{what} has fewer than 3 distinct vertices ({len(ring)})")
    return ring


def _thickness(ring: np.ndarray) -> float:
    """Smallest spread of the vertices across any line (0 when all are collinear)."""
    centred = ring - ring.mean(axis=0)
    return float(np.linalg.svd(centred, compute_uv=False)[-1] / math.sqrt(len(ring)))


def _ring_diameter(ring: np.ndarray) -> float:
    return float(np.max(np.linalg.norm(ring[:, None, :] - ring[None, :, :], axis=-1)))


def _check_size(rings: list[np.ndarray], what: str) -> None:
    pts = np.vstack(rings)
    diameter = _ring_diameter(pts)
    if diameter < MIN_DIAMETER or diameter > MAX_DIAMETER:
        raise InputError(
            f"{what}: size {diameter:.4g} m is outside [{MIN_DIAMETER}, {MAX_DIAMETER}] m "
            "(units are metres)"
        )


def _check_area(rings: list[np.ndarray], labels: list[str]) -> None:
    diameter = _ring_diameter(np.vstack(rings))
    for label, ring in zip(labels, rings, strict=True):
        if abs(signed_area(ring)) < MIN_AREA_RATIO * diameter**2:
            raise InputError(f"{label} is degenerate (zero or near-zero area)")


def _make(name, pieces, polygon, finger_radius, source) -> PlanarObject:
    frozen = []
    for p in pieces:
        arr = np.array(p, dtype=float)
        arr.setflags(write=False)
        frozen.append(arr)
    return PlanarObject(
        name=name, pieces=frozen, polygon=polygon, finger_radius=finger_radius, source=source
    )
