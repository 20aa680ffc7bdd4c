"""The objects of one batch: a directory of object files, a YAML catalogue, or `random:N:SEED`.

Every entry is loaded here, in the driver, so a malformed object becomes an entry with its
reason (one failure row) instead of a crash, and the workers (possibly on other machines
of a Ray cluster, without the input files) receive the validated object itself.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from certgrasp_ros.errors import InputError

OBJECT_SUFFIXES = (".yaml", ".yml", ".json")
RANDOM_PREFIX = "random:"
MAX_RANDOM = 1_000_000
_SAFE = re.compile(r"[^A-Za-z0-9._-]+")


@dataclass
class Entry:
    """One catalogue object: its name and the loaded object, or the reason it cannot be."""

    name: str
    obj: object | None  # geometry.objects.PlanarObject
    error: str = ""


def load_catalogue(spec: str) -> list[Entry]:
    """The entries of INPUT in a fixed order (the order rows and plans are produced in).

    InputError only when INPUT as a whole is unusable (missing path, empty directory, bad
    `random:` spec, a file that is not a catalogue); a bad object is an entry with `error`.
    """
    text = str(spec).strip()
    if text.startswith(RANDOM_PREFIX):
        return random_catalogue(text)
    path = Path(text)
    if path.is_dir():
        return _directory(path)
    if path.is_file():
        return _yaml_catalogue(path)
    raise InputError(f"{text}: no such directory or catalogue file (or random:N:SEED)")


def random_catalogue(spec: str) -> list[Entry]:
    """`random:N:SEED`: N polygons from the RPG generator with the benchmark set's
    parameters and filter (4, 5, 6, 4, ... vertices, ~10 cm across). Object k is drawn
    from its own generator seeded (SEED, k), so it does not depend on N."""
    from certgrasp_ros.geometry.benchmark_set import acceptable_polygon
    from certgrasp_ros.geometry.objects import object_from_polygon

    parts = spec.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        count, seed = int(parts[1]), int(parts[2])
    except ValueError:
        raise InputError(f"{spec}: expected random:N:SEED with integers N and SEED") from None
    if not 1 <= count <= MAX_RANDOM or seed < 0:
        raise InputError(f"{spec}: N must be in [1, {MAX_RANDOM}] and SEED >= 0")
    width = max(3, len(str(count - 1)))
    entries = []
    for k in range(count):
        name = f"rand{seed}_{k:0{width}d}"
        vertices, _ = acceptable_polygon(np.random.default_rng((seed, k)), 4 + k % 3)
        if vertices is None:
            entries.append(Entry(name, None, "no acceptable random polygon in 10000 draws"))
            continue
        entries.append(
            Entry(name, object_from_polygon(np.round(vertices, 7), name, source=f"{spec}#{k}"))
        )
    return entries


def plan_file_name(name: str) -> str:
    """A file name for an object's plan: the name with anything but [A-Za-z0-9._-] as '_'."""
    return (_SAFE.sub("_", name).strip(".") or "object") + ".json"


def _directory(path: Path) -> list[Entry]:
    from certgrasp_ros.geometry.objects import load_object

    files = sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in OBJECT_SUFFIXES)
    if not files:
        raise InputError(f"{path}: no object files (*.yaml, *.yml, *.json) in this directory")
    stems = [p.stem for p in files]
    entries = []
    for p in files:
        name = p.stem if stems.count(p.stem) == 1 else p.name  # a.yaml and a.json: both named
        try:
            obj = load_object(p)
        except InputError as exc:
            entries.append(Entry(name, None, str(exc)))
            continue
        entries.append(Entry(name, _renamed(obj, name)))
    return _unique_plan_files(entries)


def _yaml_catalogue(path: Path) -> list[Entry]:
    """`NAME: {polygon|pieces: ...}` at the top level, or under `objects:` as in
    config/objects.yaml."""
    from certgrasp_ros.geometry.objects import object_from_dict

    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not UTF-8 text") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise InputError(f"{path}: malformed YAML{where}") from None
    if isinstance(data, Mapping) and isinstance(data.get("objects"), Mapping):
        data = data["objects"]
    if not isinstance(data, Mapping) or not data:
        raise InputError(
            f"{path}: a catalogue maps object names to {{polygon: ...}} or "
            "{pieces: ...} (at the top level or under 'objects:')"
        )
    entries = []
    for key, value in data.items():
        name = str(key)
        try:
            if not isinstance(value, Mapping):
                raise InputError(
                    f"object '{name}': expected a mapping with 'polygon' or "
                    f"'pieces', got {type(value).__name__}"
                )
            obj = object_from_dict({**value, "name": name}, source=f"{path}#{name}")
        except InputError as exc:
            entries.append(Entry(name, None, str(exc)))
            continue
        entries.append(Entry(name, obj))
    return _unique_plan_files(entries)


def _renamed(obj, name: str):
    from dataclasses import replace

    return obj if obj.name == name else replace(obj, name=name)


def _unique_plan_files(entries: list[Entry]) -> list[Entry]:
    """Two names that map to one plan file ('a b' and 'a_b') would overwrite each other's
    plan: the later ones get a failure entry instead."""
    seen: dict[str, str] = {}
    for entry in entries:
        file_name = plan_file_name(entry.name).lower()
        if file_name in seen and entry.obj is not None:
            entry.obj, entry.error = (
                None,
                (
                    f"plan file name {plan_file_name(entry.name)} "
                    f"clashes with object '{seen[file_name]}'; rename it"
                ),
            )
        seen.setdefault(file_name, entry.name)
    return entries
