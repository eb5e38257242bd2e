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


DEFAULT_ROBOT = "panda"  # its maps sit in models/ itself (they came first); another arm's in models/<robot>/


def bundled_map_file(name: str, robot: str = DEFAULT_ROBOT) -> Path:
    """The bundled map `name` (e.g. scn.pt) for `robot`; raises naming the arm and the way out."""
    if robot == DEFAULT_ROBOT:
        return model_file(name)
    try:
        return model_file(f"{robot}/{name}")
    except FileNotFoundError as err:
        raise FileNotFoundError(
            f"no bundled map {name} for robot {robot} ({err}); train one (train --robot {robot} "
            f"--data scripted-cup:20:0 --map KIND --out my_map.pt) and give it as `model`, "
            "with its digest in `model_allow_list`") from None


DEMO_BAG = "demo_joy"  # the bundled joystick recording, bags/demo_joy (scripts/record_demo_joy_bag.py)


def bundled_demo_bag_name(robot: str = DEFAULT_ROBOT) -> str:
    """bags/demo_joy is the Panda's recording; another arm's is bags/demo_joy_<robot>."""
    return DEMO_BAG if robot == DEFAULT_ROBOT else f"{DEMO_BAG}_{robot}"


def bundled_demo_bag(robot: str = DEFAULT_ROBOT) -> Path:
    """The bundled joystick recording made on `robot`; raises naming the way out."""
    try:
        return package_dir("bags", bundled_demo_bag_name(robot))
    except FileNotFoundError as err:
        raise FileNotFoundError(f"no bundled joystick recording for robot {robot} ({err}); use --user sim, "
                                "or --bag DIR with a recording made on that arm") from None
