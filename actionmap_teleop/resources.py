"""Finding the package's installed files: config YAML and bundled models.

One lookup for every install: colcon/ament (share/actionmap_teleop via the ament
index), a pip install (sys.prefix/share/actionmap_teleop) and a source checkout.
"""

from __future__ import annotations

import sys
from pathlib import Path

PACKAGE = "actionmap_teleop"
_SOURCE_ROOT = Path(__file__).resolve().parents[1]


def _share_dirs() -> list[Path]:
    dirs: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory

        dirs.append(Path(get_package_share_directory(PACKAGE)))
    except Exception:  # noqa: BLE001 - no ament index, or the package is not in it
        pass
    dirs += [Path(sys.prefix) / "share" / PACKAGE, _SOURCE_ROOT]
    return dirs


def package_file(kind: str, name: str) -> Path:
    """Path of an installed `config/` or `models/` file; raises naming where it looked."""
    candidates = [d / kind / name for d in _share_dirs()]
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(f"{kind}/{name} not found; looked in " + ", ".join(map(str, candidates)))


def package_dir(kind: str, name: str) -> Path:
    """Path of an installed folder such as `bags/demo_joy` (a rosbag2 bag is a directory)."""
    candidates = [d / kind / name for d in _share_dirs()]
    for path in candidates:
        if path.is_dir():
            return path
    raise FileNotFoundError(f"{kind}/{name}/ not found; looked in " + ", ".join(map(str, candidates)))


def config_file(name: str) -> Path:
    return package_file("config", name)


def model_file(name: str) -> Path:
    return package_file("models", name)
