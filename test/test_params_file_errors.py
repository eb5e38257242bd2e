"""A `--params-file` the node cannot read as ROS parameters (garbage YAML, a binary file, one that
cannot be read, a plain string, a value where a node section belongs) stops the node with one
FATAL line naming the file and the parser's reason, and a non-zero exit: no traceback (it used
to be rclpy's RCLError traceback). A good file still starts the node."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from ros2_cli import NodeProcess
from ros_graph import next_domain_id

STARTUP_S = 60.0


def garbage(tmp: Path) -> Path:
    (tmp / "garbage.yaml").write_text("joy_input: [\n  ros__parameters: {deadzone: 0.1\n")
    return tmp / "garbage.yaml"


def binary(tmp: Path) -> Path:
    (tmp / "binary.yaml").write_bytes(bytes(range(256)) * 8)
    return tmp / "binary.yaml"


def directory(tmp: Path) -> Path:
    (tmp / "params").mkdir()
    return tmp / "params"


def missing(tmp: Path) -> Path:
    return tmp / "nowhere.yaml"


def scalar(tmp: Path) -> Path:
    (tmp / "scalar.yaml").write_text("deadzone 0.1\n")  # rcl accepted it and ignored it
    return tmp / "scalar.yaml"


def misplaced(tmp: Path) -> Path:
    (tmp / "flat.yaml").write_text("joy_input:\n  deadzone: 0.1\n")  # ros__parameters left out
    return tmp / "flat.yaml"


CASES = {
    "garbage": (garbage, "not YAML: expected ',' or '}'"),
    "binary": (binary, "not text (a binary file?): byte 0x80 at offset 128"),
    "directory": (directory, "cannot read it: Is a directory"),
    "missing": (missing, "cannot read it: No such file or directory"),
    "scalar": (scalar, "its top level is a str"),
    "no-ros__parameters": (misplaced, "joy_input/deadzone holds 0.1, not a node section"),
}


def fatal_of(path: Path) -> tuple[int, NodeProcess]:
    node = NodeProcess("joy_input", next_domain_id(), "--params-file", str(path))
    try:
        rc = node.finish(timeout=STARTUP_S)
    finally:
        node.stop()
    return rc, node


@pytest.mark.parametrize("case", CASES)
def test_unusable_params_file_is_one_fatal_line(tmp_path: Path, case: str, record_property) -> None:
    make, reason = CASES[case]
    path = make(tmp_path)
    rc, node = fatal_of(path)
    assert rc != 0 and "Traceback" not in node.output and "RCLError" not in node.output, node.output
    fatal = [line for line in node.lines if "FATAL" in line]
    assert len(fatal) == 1 and len(node.lines) == 1, node.output
    assert "[joy_input]" in fatal[0] and f"params file {path}: " in fatal[0] and reason in fatal[0], fatal[0]
    record_property("observed", f"{case}: exit {rc}, '{reason}'")


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads a file of mode 000")
def test_unreadable_file_is_one_fatal_line(tmp_path: Path) -> None:
    path = tmp_path / "secret.yaml"
    path.write_text("/**:\n  ros__parameters: {deadzone: 0.1}\n")
    path.chmod(0)
    rc, node = fatal_of(path)
    fatal = [line for line in node.lines if "FATAL" in line]
    assert rc != 0 and len(fatal) == 1 and "Permission denied" in fatal[0], node.output


def test_a_good_params_file_is_applied(tmp_path: Path) -> None:
    path = tmp_path / "good.yaml"
    path.write_text("/**:\n  ros__parameters:\n    deadzone: 0.125\n")
    node = NodeProcess("joy_input", next_domain_id(), "--params-file", str(path))
    try:
        assert node.wait_for("deadzone 0.125", STARTUP_S), node.output
    finally:
        node.stop()
    assert "FATAL" not in node.output and "Traceback" not in node.output, node.output
