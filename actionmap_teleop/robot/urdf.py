"""Finding a robot's URDF and making its `package://` mesh paths usable without ROS.

example-robot-data (the PyPI wheel, or apt's ros-jazzy-example-robot-data) installs its
URDFs under a `share` directory; their meshes are `package://example-robot-data/...`
URIs. With the wheels there is no ament package to look such a URI up in, so every
reader of a URDF here (MuJoCo, robot_state_publisher, RViz) gets it with the URIs made
paths under the directory the package lives in.
"""

from __future__ import annotations

import os
import re
import site
import sys
import sysconfig
from pathlib import Path
from urllib.parse import unquote, urlparse

_PACKAGE_URI = re.compile(r"package://([^/\"'<>\s]+)/")
_VISUAL = re.compile(r"<visual\b[^>]*>.*?</visual>", flags=re.DOTALL)
_ROBOT_TAG = re.compile(r"(<robot\b[^>]*>)")
# Keep the fixed links (tool frames, TCPs) as bodies so their poses can be read directly,
# and mesh paths as written (they are absolute once resolved).
_MUJOCO_EXTENSION = '<mujoco><compiler fusestatic="false" strippath="false"/></mujoco>'
_MESH_FILENAME = re.compile(r'<mesh\b[^>]*\bfilename="([^"]+)"')


def candidate_share_dirs() -> list[Path]:
    """Share directories that may hold example-robot-data, most specific first."""
    prefixes = [sys.prefix, sysconfig.get_paths()["purelib"], *site.getsitepackages()]
    dirs = [Path(p) / "cmeel.prefix" / "share" for p in prefixes]
    dirs += [Path(p) / "share" for p in prefixes]
    # A ROS install (apt's ros-jazzy-example-robot-data) puts it under each prefix's share.
    for var in ("AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH"):
        dirs += [Path(p) / "share" for p in os.environ.get(var, "").split(os.pathsep) if p]
    seen: list[Path] = []
    for d in dirs:
        if d not in seen:
            seen.append(d)
    return seen


def find_in_share(relative: Path, what: str) -> Path:
    """The first `<share>/<relative>` that is a file; raises naming every place searched."""
    searched = candidate_share_dirs()
    for share in searched:
        path = share / relative
        if path.is_file():
            return path
    raise FileNotFoundError(
        f"{what} not found; searched "
        + ", ".join(str(d / relative) for d in searched)
        + ". Install it with `pip install example-robot-data`."
    )


def share_dir_of(urdf: Path) -> Path:
    """The `share` directory of an example-robot-data URDF (share/example-robot-data/robots/X/urdf/)."""
    return urdf.parents[4]


def package_root(package: str, urdf: Path) -> Path:
    """The directory that holds the folder of `package` for the `package://` URIs of `urdf`.

    The URDF's own ancestors first (a URDF inside its package, as example-robot-data's
    are), then the share directories an install puts packages in.
    """
    for parent in urdf.parents:
        if parent.name == package:
            return parent.parent
    for share in candidate_share_dirs():
        if (share / package).is_dir():
            return share
    raise FileNotFoundError(
        f"{urdf}: package://{package}/ is neither an ancestor folder of the URDF nor under a share "
        f"directory ({', '.join(map(str, candidate_share_dirs()))})"
    )


def resolve_package_uris(text: str, urdf: Path, as_uri: bool) -> str:
    """`text` with every `package://PKG/` made `<root>/PKG/` (a `file://` URI when `as_uri`)."""
    roots: dict[str, str] = {}
    for package in sorted(set(_PACKAGE_URI.findall(text))):
        root = package_root(package, urdf)
        roots[package] = (root.as_uri() if as_uri else str(root)) + f"/{package}/"
    return _PACKAGE_URI.sub(lambda match: roots[match.group(1)], text)


def robot_description(urdf: Path) -> str:
    """The URDF as robot_state_publisher, RViz and Foxglove read it: visuals and collisions
    kept, every `package://` mesh path an absolute `file://` URI."""
    return resolve_package_uris(urdf.read_text(), urdf, as_uri=True)


def mjcf_urdf(urdf: Path) -> str:
    """The URDF as MuJoCo can compile it: absolute mesh paths, no visuals (MuJoCo reads no
    DAE, and the collision meshes are what the sim draws), fixed links kept as bodies."""
    text = _VISUAL.sub("", urdf.read_text())
    text = resolve_package_uris(text, urdf, as_uri=False)
    return _ROBOT_TAG.sub(r"\1" + _MUJOCO_EXTENSION, text, count=1)


def mesh_uris(description: str) -> list[str]:
    """Every mesh filename in a URDF's text, in document order."""
    return _MESH_FILENAME.findall(description)


def missing_meshes(description: str) -> list[str]:
    """The mesh URIs of a URDF that are not `file://` paths of existing files."""
    missing = []
    for uri in mesh_uris(description):
        parsed = urlparse(uri)
        if parsed.scheme != "file" or not Path(unquote(parsed.path)).is_file():
            missing.append(uri)
    return missing
