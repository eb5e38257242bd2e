"""Only robot/ (and config/, YAML) knows the Panda: no other module names its joints, links,
frames or home pose.

The package works for any arm through robot profiles (robot/profile.py, config/robots/);
code outside robot/ reads joint names, frames and the home pose from a profile
(`default_profile()` for the Panda as the default arm, `bundled_profile("panda")` where the
data are inherently the Panda's). The scan reads every line of every .py file under
actionmap_teleop/ except robot/, comments and docstrings included, for

- a joint or link name of the Panda's URDF (read from the profile's URDF: panda_joint1,
  panda_link0, panda_hand, panda_hand_tcp, panda_leftfinger, ...), and the Panda-only names
  issue 25 lists (any `panda_joint|link|hand|finger...`, `hand_tcp`);
- robot/panda.py's constants (ARM_JOINTS, FINGER_JOINTS, HAND_FRAME, READY_POSE) and any
  import of robot/panda.py;
- the home pose as numbers: a list or tuple holding two or more of its non-zero joint
  values (0.785398, -2.35619, 1.5707, ...; one such number alone may be any angle).
"""

from __future__ import annotations

import ast
import re
import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path

import pytest

from actionmap_teleop.robot.profile import load_profile

PACKAGE = Path(__file__).resolve().parents[1] / "actionmap_teleop"
ALLOWED = ("robot",)  # the folders under actionmap_teleop/ that may name the Panda's parts

# Issue 25's list, and robot/panda.py's constants and module.
PANDA_PATTERN = (r"\bpanda_(?:joint|link|hand|finger|leftfinger|rightfinger)\w*|hand_tcp"
                 r"|\b(?:READY_POSE|HAND_FRAME|ARM_JOINTS|FINGER_JOINTS)\b|\brobot\.panda\b")


@lru_cache(maxsize=1)
def panda_words() -> re.Pattern:
    """PANDA_PATTERN and every link and joint name of the Panda profile's URDF, as words."""
    root = ET.parse(load_profile("panda").urdf_path()).getroot()
    names = {e.get("name") for e in root.iter() if e.tag in ("link", "joint") and e.get("name")}
    assert len(names) >= 20, names  # 12 links, 11 joints: the URDF was read
    urdf = "|".join(re.escape(n) for n in sorted(names, key=len, reverse=True))
    return re.compile(rf"{PANDA_PATTERN}|\b(?:{urdf})\b")


@lru_cache(maxsize=1)
def home_values() -> tuple[float, ...]:
    """The Panda's home pose, its non-zero joint values (0 is no one's in particular)."""
    return tuple(v for v in load_profile("panda").home if v != 0.0)


def _number(node: ast.AST) -> float | None:
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        value = _number(node.operand)
        return None if value is None else (-value if isinstance(node.op, ast.USub) else value)
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return float(node.value)
    return None


def home_pose_lists(text: str) -> list[tuple[int, str]]:
    """(line, what) for each list or tuple literal holding two or more of the home's values."""
    home = home_values()
    found = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.List, ast.Tuple)):
            values = [_number(e) for e in node.elts]
            hits = sorted({v for v in values if v is not None and v in home})
            if len(hits) >= 2:
                found.append((node.lineno, f"the Panda's home pose values {hits}"))
    return found


def panda_names(text: str) -> list[tuple[int, str]]:
    """(line, what) for every Panda name, import of robot/panda.py or home pose in a module's text."""
    words = panda_words()
    lines = enumerate(text.splitlines(), 1)
    found = [(i, repr(m.group(0))) for i, line in lines for m in words.finditer(line)]
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[-1] == "robot":
            found += [(node.lineno, "import of robot/panda.py") for a in node.names if a.name == "panda"]
    return sorted(found + home_pose_lists(text))


def scan(root: Path = PACKAGE) -> list[str]:
    """'path:line: what' for every Panda name in the .py files under root, but for ALLOWED."""
    problems = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        if rel.parts[0] in ALLOWED:
            continue
        problems += [f"{PACKAGE.name}/{rel}:{line}: {what}" for line, what in panda_names(path.read_text())]
    return problems


def test_no_module_outside_robot_names_the_panda() -> None:
    problems = scan()
    assert not problems, (
        f"{len(problems)} Panda name(s) outside robot/ (read them from a robot profile: "
        "robot/profile.py default_profile(), profile.arm_joints, .hand_frame, .grasp.frame, .home):\n"
        + "\n".join(problems)
    )


@pytest.mark.parametrize(("snippet", "expected"), [
    ('JOINTS = ["panda_joint1", "panda_joint2"]\n', ["'panda_joint1'", "'panda_joint2'"]),
    ('frame = "panda_hand_tcp"  # the grip point\n', ["'panda_hand_tcp'"]),
    ('"""The base frame, panda_link0."""\n', ["'panda_link0'"]),
    ('body = "panda_leftfinger"\n', ["'panda_leftfinger'"]),
    ("from actionmap_teleop.robot.panda import JointLimits\n", ["'robot.panda'"]),
    ("from ..robot import panda\n", ["import of robot/panda.py"]),
    ("def f():\n    from ...robot.kinematics import x\n    return READY_POSE\n", ["'READY_POSE'"]),
    ("HOME = [\n    0.0, -0.785398, 0.0,\n    -2.35619, 0.0, 1.5707, 0.785398,\n]\n",
     ["the Panda's home pose values [-2.35619, -0.785398, 0.785398, 1.5707]"]),
    ("q = np.array((0.0, -0.785398, 0.0, -2.35619))\n",
     ["the Panda's home pose values [-2.35619, -0.785398]"]),
])
def test_the_scan_sees_a_panda_name(snippet: str, expected: list[str]) -> None:
    assert [what for _, what in panda_names(snippet)] == expected


@pytest.mark.parametrize("snippet", [
    'robot = "panda"  # a robot profile by name\n',
    "from actionmap_teleop.sim.panda_sim import PandaSim\n",
    "from actionmap_teleop.robot.profile import default_profile\njoints = default_profile().arm_joints\n",
    'material = "panda_white"\n',
    "quarter_turn = 0.785398  # one such number alone is any 45 degrees\n",
    "limits = [-2.8973, 2.8973, 1.5708]\n",
])
def test_the_scan_passes_profile_reads(snippet: str) -> None:
    assert panda_names(snippet) == []


def test_the_scan_names_file_and_line(tmp_path: Path) -> None:
    root = tmp_path / PACKAGE.name
    (root / "robot").mkdir(parents=True)
    (root / "sim").mkdir()
    (root / "robot" / "panda.py").write_text('ARM_JOINTS = ("panda_joint1",)\n')  # robot/ may
    (root / "sim" / "probe.py").write_text('"""A probe."""\n\nHAND = "panda_hand"\n')
    assert scan(root) == [f"{PACKAGE.name}/sim/probe.py:3: 'panda_hand'"]
