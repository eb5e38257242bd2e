"""package.xml declares what the code imports at run time, and nothing stale.

Every import of every module of actionmap_teleop counts, also those inside functions (a
lazy import is still a run-time dependency). The first component of the imported name is
the package; relative imports and the package itself are ignored.

ROS packages. A name is a ROS package when it is registered in an ament index (the
`share/ament_index/resource_index/packages` folder of sys.prefix, where the ROS 2 wheels
install theirs, or of any prefix on AMENT_PREFIX_PATH: a system install), or when its name
says so: it ends in _msgs, _srvs or _interfaces, or it is one of ROS_LIBRARIES. Each one the
code imports must be an <exec_depend>, and each <exec_depend> that is a ROS package must be
imported somewhere, unless NOT_IMPORTED names it with the reason.

Python packages. Every other import that is not in the standard library needs a rosdep key
in PYTHON_KEYS, and that key must be an <exec_depend>; OPTIONAL lists the imports that are
not declared on purpose (with why).

The checks are functions of the XML text and the imports (`dependency_problems`), so the
tests can show that dropping a dependency from a copy of package.xml is caught.
"""

from __future__ import annotations

import ast
import os
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "actionmap_teleop"
PACKAGE_XML = ROOT / "package.xml"

# ROS client libraries and tools whose names do not end in _msgs/_srvs/_interfaces.
ROS_LIBRARIES = frozenset({
    "rclpy", "ament_index_python", "rosidl_runtime_py", "rosidl_parser", "rosbag2_py", "launch",
    "launch_ros", "tf2_ros", "tf2_py", "message_filters", "ros2cli",
})
ROS_NAME = re.compile(r"_(msgs|srvs|interfaces)$")

# Declared ROS packages that no module imports, and why they are declared all the same.
NOT_IMPORTED: dict[str, str] = {
    # A system install (ros-jazzy-example-robot-data) registers it in the ament index.
    "example-robot-data": "data only: robot/urdf.py reads the Panda URDF and meshes from its share folder",
}

# Import name -> the rosdep key package.xml declares for it.
PYTHON_KEYS: dict[str, str] = {
    "numpy": "python3-numpy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "scipy": "python3-scipy",
    "PIL": "python3-pil",
    "imageio": "python3-imageio",
    "pinocchio": "pinocchio",
    "torch": "python3-torch-pip",
    "mujoco": "python3-mujoco-pip",
    "rosbags": "python3-rosbags-pip",  # rosbag2 files without ROS: not a ROS package
}

# Imports package.xml leaves out on purpose.
OPTIONAL: dict[str, str] = {
    "ray": "only for `evaluate --ray`, imported on demand (jobs/scheduler.py; requirements-ray.txt)",
    "glfw": "comes with mujoco (a requirement of its PyPI wheel, python3-mujoco-pip); only the "
            "participant view imports it, on demand (nodes/participant_view.py)",
}


def exec_depends(xml_text: str) -> set[str]:
    """The <exec_depend> and <depend> names of a package.xml (format 3)."""
    root = ET.fromstring(xml_text)
    return {(e.text or "").strip() for tag in ("exec_depend", "depend") for e in root.iter(tag)}


def imported_packages(package_dir: Path = PACKAGE) -> dict[str, set[str]]:
    """Top-level package name -> the modules (paths relative to package_dir's parent) importing it."""
    found: dict[str, set[str]] = {}
    for path in sorted(package_dir.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top != package_dir.name:
                    found.setdefault(top, set()).add(str(path.relative_to(package_dir.parent)))
    return found


def ament_index(prefixes: list[str] | None = None) -> set[str]:
    """Packages registered in the ament index of sys.prefix and of AMENT_PREFIX_PATH's prefixes."""
    if prefixes is None:
        prefixes = [sys.prefix, *filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep))]
    names: set[str] = set()
    for prefix in prefixes:
        folder = Path(prefix) / "share" / "ament_index" / "resource_index" / "packages"
        if folder.is_dir():
            names.update(p.name for p in folder.iterdir())
    return names


def is_ros_package(name: str, index: set[str]) -> bool:
    return name in index or name in ROS_LIBRARIES or bool(ROS_NAME.search(name))


def dependency_problems(xml_text: str, imports: dict[str, set[str]], index: set[str]) -> list[str]:
    """What package.xml gets wrong about `imports`: missing and stale dependencies, one line each."""
    declared = exec_depends(xml_text)
    problems = []
    for name in sorted(imports):
        where = ", ".join(sorted(imports[name])[:3])
        if is_ros_package(name, index):
            if name not in declared:
                problems.append(f"ROS package {name} is imported ({where}) but not an <exec_depend>")
        elif name in sys.stdlib_module_names or name in OPTIONAL:
            continue
        elif name not in PYTHON_KEYS:
            problems.append(f"{name} is imported ({where}) but has no rosdep key in PYTHON_KEYS "
                            "(add it there and to package.xml, or to OPTIONAL with the reason)")
        elif PYTHON_KEYS[name] not in declared:
            problems.append(f"{name} is imported ({where}) but its key {PYTHON_KEYS[name]} is not an "
                            "<exec_depend>")
    for name in sorted(declared):
        if is_ros_package(name, index) and name not in imports and name not in NOT_IMPORTED:
            problems.append(f"<exec_depend>{name}</exec_depend> is a ROS package no module imports (stale)")
    return problems


def without(xml_text: str, name: str) -> str:
    """The XML text with the <exec_depend> of `name` removed."""
    line = f"<exec_depend>{name}</exec_depend>"
    assert line in xml_text, f"{line} not in package.xml"
    return xml_text.replace(line, "")


@pytest.fixture(scope="module")
def xml_text() -> str:
    return PACKAGE_XML.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def imports() -> dict[str, set[str]]:
    return imported_packages()


@pytest.fixture(scope="module")
def index() -> set[str]:
    return ament_index()


def test_package_xml_matches_the_imports(xml_text, imports, index) -> None:
    problems = dependency_problems(xml_text, imports, index)
    assert not problems, "package.xml and the imports disagree:\n" + "\n".join(problems)


def test_the_rule_sees_the_ros_imports(imports, index) -> None:
    """The ROS packages the code is known to use are found and classified as ROS."""
    ros = {name for name in imports if is_ros_package(name, index)}
    assert {"rclpy", "std_msgs", "sensor_msgs", "builtin_interfaces", "rcl_interfaces"} <= ros
    assert "rosbags" not in ros and "numpy" not in ros


def test_every_ros_dependency_removed_is_caught(xml_text, imports, index) -> None:
    declared = exec_depends(xml_text)
    ros = sorted(name for name in declared if is_ros_package(name, index) and name not in NOT_IMPORTED)
    assert "rclpy" in ros and "visualization_msgs" in ros
    for name in ros:
        problems = dependency_problems(without(xml_text, name), imports, index)
        assert any(f"ROS package {name} is imported" in p for p in problems), (name, problems)


def test_a_python_dependency_removed_is_caught(xml_text, imports, index) -> None:
    for name in ("python3-numpy", "python3-torch-pip", "python3-scipy"):
        problems = dependency_problems(without(xml_text, name), imports, index)
        assert any(f"its key {name} is not" in p for p in problems), (name, problems)


def test_a_stale_or_unknown_dependency_is_caught(xml_text, imports, index) -> None:
    stale = xml_text.replace("</package>", "  <exec_depend>nav_msgs</exec_depend>\n</package>")
    assert any("nav_msgs" in p and "stale" in p for p in dependency_problems(stale, imports, index))
    unknown = dict(imports, some_new_wheel={"actionmap_teleop/x.py"})
    assert any("some_new_wheel" in p for p in dependency_problems(xml_text, unknown, index))
