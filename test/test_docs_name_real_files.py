"""Every file and module the README and docs/ name in backticks exists: after a module moves or
splits, a document that still sends the reader to the old place fails here, not in a newcomer's
hands. Files: `nodes/mapper.py`, `config/mapper.yaml`; modules: `train.fused`,
`study.session.run_trial` (a module of the package, then maybe a name in it)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "actionmap_teleop"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
# `some/path.py` or `path.yaml` in backticks (a command line with spaces is not a file name)
NAMED = re.compile(r"`([A-Za-z0-9_./-]+\.(?:py|yaml|cpp))`")
NOT_OURS = ("~", "/tmp", "/opt", "my_", "pilot.yaml", "params.yaml")
DOTTED = re.compile(r"`(?:actionmap_teleop\.)?([a-z_]+(?:\.[A-Za-z_][A-Za-z0-9_]*)+)`")
SUBPACKAGES = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
TOP_MODULES = {p.stem for p in PACKAGE.glob("*.py")}
FILE_SUFFIXES = {"log", "json", "csv", "md", "png", "yaml", "txt", "db3", "mp4", "pt"}
REPORT_FIELDS = {"data.gamma"}  # a training report's JSON fields, not modules
GONE_ON_PURPOSE = ("deleted", "removed")  # a line that says a module is gone may name it


def named_files(text: str) -> set[str]:
    return {m for m in NAMED.findall(text) if not m.startswith(NOT_OURS)}


def named_modules(text: str) -> set[str]:
    """Dotted names that start at one of the package's subpackages or top-level modules."""
    return {m for line in text.splitlines() if not any(w in line for w in GONE_ON_PURPOSE)
            for m in DOTTED.findall(line) if m.split(".")[0] in SUBPACKAGES | TOP_MODULES
            and m.rsplit(".", 1)[1] not in FILE_SUFFIXES and m not in REPORT_FIELDS}


def module_exists(dotted: str) -> bool:
    """A module (file or package) for the name or one of its prefixes: `train.loop.train_map` is
    train/loop.py's train_map; `graph.live_loop` is graph.py's."""
    parts = dotted.split(".")
    if parts[0] in TOP_MODULES:
        return True
    for n in range(len(parts), 1, -1):
        path = PACKAGE.joinpath(*parts[:n])
        if path.with_suffix(".py").is_file() or (path / "__init__.py").is_file():
            return True
    return False


def exists(name: str) -> bool:
    """A path from the repository root, from the package, or a file name found anywhere in them."""
    if (ROOT / name).exists() or (PACKAGE / name).exists():
        return True
    return "/" not in name and any(ROOT.glob(f"**/{name}"))


def test_every_named_file_and_module_exists() -> None:
    missing = {}
    for doc in DOCS:
        text = doc.read_text()
        gone = [n for n in named_files(text) if not exists(n)]
        gone += [m for m in named_modules(text) if not module_exists(m)]
        if gone:
            missing[doc.relative_to(ROOT).as_posix()] = sorted(gone)
    assert not missing, missing


def test_a_file_that_is_gone_is_caught() -> None:
    assert named_files("see `nodes/mapper.py` and `config/mapper.yaml`") == {"nodes/mapper.py",
                                                                              "config/mapper.yaml"}
    assert exists("nodes/mapper.py") and exists("config/mapper.yaml")
    assert not exists("nodes/no_such_node.py") and not exists("train/batched.py")
    assert named_modules("`train.fused` and `actionmap_teleop.ros.bag`, not `numpy.linalg` or `ros.log`") == {
        "train.fused", "ros.bag"}
    assert named_modules("`train.batched` (deleted)") == set()
    assert module_exists("train.loop.train_map") and module_exists("graph.live_loop")
    assert not module_exists("train.batched") and not module_exists("train.batched.train_maps_batched")
