"""A renamed or namespaced node starts with the package's defaults (config/<node>.yaml is
read by file, not by the node's run-time name), and a params file keyed by the new name
or by `/**` overrides them, as rcl matches it."""

from __future__ import annotations

from pathlib import Path

from fault_support import trusted_manifest
from ros2_cli import NodeProcess, requires_ros2, ros2
from ros_graph import RosGraph

STARTUP_S = 90.0  # torch + the model on a busy 2-core machine


@requires_ros2
def test_renamed_mapper_starts_with_defaults_and_its_params_file(tmp_path: Path) -> None:
    params = tmp_path / "mapper2.yaml"
    params.write_text(f"mapper2:\n  ros__parameters:\n    speed_scale: 0.5\n    model_manifest: "
                      f"{trusted_manifest(tmp_path)}\n    not_a_parameter: 3\n")
    with RosGraph() as g:
        mapper = NodeProcess("mapper", g.domain_id, "-r", "__node:=mapper2", "--params-file", str(params))
        try:
            assert g.spin_until(lambda: mapper.has("loaded SCN map"), STARTUP_S), mapper.output
            assert "Double value is: 0.5" in ros2(g, "param", "get", "/mapper2", "speed_scale")
            assert "Double value is: 0.2" in ros2(g, "param", "get", "/mapper2", "input_timeout")  # default
            assert mapper.proc.poll() is None, mapper.output
        finally:
            mapper.stop()
    assert all("[mapper2]" in line for line in mapper.lines if line.startswith("[")), mapper.output
    assert mapper.has("unknown parameter(s) not_a_parameter"), mapper.output


@requires_ros2
def test_namespaced_renamed_joy_input_takes_a_wildcard_params_file(tmp_path: Path) -> None:
    params = tmp_path / "all.yaml"
    params.write_text("/**:\n  ros__parameters:\n    deadzone: 0.2\n")
    with RosGraph() as g:
        joy_input = NodeProcess("joy_input", g.domain_id, "-r", "__ns:=/arm", "-r", "__node:=stick",
                                "--params-file", str(params))
        try:
            assert g.spin_until(lambda: joy_input.has("deadzone 0.2"), 30.0), joy_input.output
            assert "Double value is: 0.2" in ros2(g, "param", "get", "/arm/stick", "deadzone")
            assert "Double value is: 1.0" in ros2(g, "param", "get", "/arm/stick", "max_action_norm")
        finally:
            joy_input.stop()
    assert not joy_input.has("unknown parameter"), joy_input.output
