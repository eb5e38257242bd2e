"""The package's layers: a module imports only from its own folder or from a layer below it.

LAYERS lists the top-level modules and folders of actionmap_teleop from the top down
(docs/ARCHITECTURE.md draws the same picture). Folders in one layer do not import each
other. Every import counts, also those inside functions: a lazy import was how the old
maps <-> train cycle was dodged, and it is still a dependency.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "actionmap_teleop"

LAYERS: list[set[str]] = [
    {"cli"},  # command-line tools: thin mains
    {"study"},  # the user study: protocol, sessions on the live graph, analysis
    {"graph"},  # the live graph: which nodes, wired how (launch's stand-in)
    {"nodes"},  # ROS nodes, thin shells over the cores below
    {"eval", "sim_user"},  # experiments and metrics; the simulated user
    {"control", "train"},  # the mapper's step; all of training
    {"cartesian", "maps"},  # Cartesian velocity control; what a map is
    {"data"},  # demonstrations: loading and preprocessing
    {"sim"},  # the MuJoCo sim; its run log is a rosbag2 bag (ros.bag)
    {"ros"},  # the ROS toolkit (params, topics, status, messages, bag I/O)
    {"joy", "safety", "task"},  # joystick mapping; limits and checks; the cup task
    {"robot", "status_codes", "jobs"},  # robot profiles and kinematics; status codes; job runs, atomic writes
    {"resources"},  # package files (the robot profiles' YAML among them)
]
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def top_level(module: str) -> str | None:
    """'actionmap_teleop.maps.models' -> 'maps'; None for modules outside the package."""
    parts = module.split(".")
    if parts[0] != PACKAGE.name:
        return None
    return parts[1] if len(parts) > 1 else ""


def imported_modules(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, absolute module) for every import in the file, relative ones resolved."""
    package = path.relative_to(root.parent).parts[:-1]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            names = [f"{module}.{alias.name}" for alias in node.names] if node.module is None else [module]
            found += [(node.lineno, name) for name in names]
    return found


def _is_module(root: Path, name: str) -> bool:
    return (root / name / "__init__.py").is_file() or (root / f"{name}.py").is_file()


def layer_violations(root: Path = PACKAGE) -> list[str]:
    problems = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        src = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        if src == "__init__":
            continue
        for line, module in imported_modules(path, root):
            dst = top_level(module)
            if dst in (None, "", src) or not _is_module(root, dst):  # e.g. `from .. import __version__`
                continue
            if src not in RANK or dst not in RANK:
                problems.append(f"{rel}:{line}: {src} or {dst} is in no layer (add it to LAYERS)")
            elif RANK[dst] <= RANK[src]:
                problems.append(f"{rel}:{line}: {src} imports {module}, which is not below it")
    return problems


def test_every_folder_has_a_layer() -> None:
    folders = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    modules = {p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    assert folders | modules == set(RANK), "LAYERS must list every folder and module of the package"


def test_imports_point_down_the_layers() -> None:
    problems = layer_violations()
    assert not problems, "imports against the layer order:\n" + "\n".join(problems)


@pytest.mark.parametrize(("src", "statement"), [("maps", "import actionmap_teleop.train.fused"),
                                                ("nodes", "from .. import graph"),
                                                ("ros", "from ..sim.run_log import load_run")])
def test_the_check_sees_an_upward_import(tmp_path: Path, src: str, statement: str) -> None:
    root = tmp_path / PACKAGE.name  # the package's layout, empty but for the probe
    for name in RANK:
        (root / name).mkdir(parents=True)
        (root / name / "__init__.py").touch()
    probe = root / src / "probe.py"
    probe.write_text(f"def f():\n    {statement}\n")
    assert [p.split(": ", 1)[0] for p in layer_violations(root)] == [f"{src}/probe.py:2"]
