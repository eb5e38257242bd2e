"""A parameter the node cannot use stops it with one FATAL line of its own logger naming
the parameter, the value and what is allowed, and a non-zero exit: no traceback. An
integer for a float parameter is fine; an override the node does not declare is warned
about by name."""

from __future__ import annotations

import pytest
from ros2_cli import NodeProcess
from ros_graph import next_domain_id

STARTUP_S = 90.0  # torch + the model on a busy 2-core machine


def fatal_lines(proc: NodeProcess) -> list[str]:
    return [line for line in proc.lines if "FATAL" in line]


@pytest.mark.parametrize(("override", "expected"), [
    ("speed_scale:=7.0", ["speed_scale", "7.0", "out of range", "from 0 to 2"]),
    ("input_timeout:=fast", ["input_timeout", "'fast'", "wrong type", "a number"]),
    ("rate_hz:=0", ["rate_hz", ":= 0 ", "out of range", "from 1 to 1000"]),
])
def test_bad_mapper_parameter_is_one_fatal_line(override: str, expected: list[str]) -> None:
    mapper = NodeProcess("mapper", next_domain_id(), "-p", override)
    try:
        rc = mapper.finish(timeout=STARTUP_S)
    finally:
        mapper.stop()
    assert rc != 0, mapper.output
    assert "Traceback" not in mapper.output, mapper.output
    fatal = fatal_lines(mapper)
    assert len(fatal) == 1, mapper.output
    assert "[mapper]" in fatal[0], fatal[0]  # the node's logger, not [actionmap_teleop]
    for word in expected:
        assert word in fatal[0], (word, fatal[0])


def test_fatal_line_carries_the_remapped_name() -> None:
    joy_input = NodeProcess("joy_input", next_domain_id(), "-r", "__ns:=/arm", "-r", "__node:=stick",
                            "-p", "deadzone:=2.0")
    try:
        rc = joy_input.finish(timeout=STARTUP_S)
    finally:
        joy_input.stop()
    assert rc != 0 and "Traceback" not in joy_input.output, joy_input.output
    fatal = fatal_lines(joy_input)
    assert len(fatal) == 1 and "[arm.stick]" in fatal[0] and "deadzone" in fatal[0], joy_input.output


def test_integer_for_float_is_accepted_and_unknown_parameter_warned() -> None:
    mapper = NodeProcess("mapper", next_domain_id(), "-p", "rate_hz:=500", "-p", "foo_bar:=1")
    try:
        assert mapper.wait_for("at 500 Hz", STARTUP_S), mapper.output
        assert mapper.proc.poll() is None, mapper.output
    finally:
        mapper.stop()
    warnings = [line for line in mapper.lines if "WARN" in line and "foo_bar" in line]
    assert len(warnings) == 1 and "[mapper]" in warnings[0] and "unknown" in warnings[0], mapper.output
    assert "FATAL" not in mapper.output and "Traceback" not in mapper.output, mapper.output
