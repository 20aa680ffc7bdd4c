"""Where the package's shipped config and URDF live, installed (share/) or in a source tree."""

from __future__ import annotations

import sys
from pathlib import Path

_SOURCE_ROOT = Path(__file__).resolve().parent.parent


def share_dir() -> Path:
    """The directory holding `config/` and `urdf/`: the source tree first, then `share/`.

    A source checkout (pip -e, tests) must see edits immediately; an installed package
    (colcon or pip) finds them under `<prefix>/share/certgrasp_ros`.
    """
    if (_SOURCE_ROOT / "config").is_dir() and (_SOURCE_ROOT / "package.xml").is_file():
        return _SOURCE_ROOT
    for prefix in (Path(sys.prefix), *map(Path, _ament_prefixes())):
        candidate = prefix / "share" / "certgrasp_ros"
        if (candidate / "config").is_dir():
            return candidate
    raise FileNotFoundError("certgrasp_ros share directory (config/, urdf/) not found")


def _ament_prefixes() -> list[str]:
    import os

    return [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]


def config_path(name: str) -> Path:
    return share_dir() / "config" / name


def urdf_path(name: str) -> Path:
    return share_dir() / "urdf" / name
