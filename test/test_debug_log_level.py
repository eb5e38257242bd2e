"""`--ros-args --log-level debug` adds the package's own debug lines: what each node decided and
why (its parameters and where they came from, the model chosen, halt reasons, mode changes),
throttled where they repeat each tick; at the default level there are none."""

from __future__ import annotations

import re
from pathlib import Path

from fault_support import trusted_manifest
from ros2_cli import NodeProcess
from ros_graph import RosGraph
from sensor_msgs.msg import Joy
from std_msgs.msg import Header

from actionmap_teleop.ros import topics

STARTUP_S = 90.0  # torch + the model on a busy 2-core machine
WATCH_S = 3.0


def debug_lines(node: NodeProcess, name: str) -> list[str]:
    return [line for line in node.lines if line.startswith("[DEBUG]") and f"[{name}]:" in line]


def test_the_mapper_says_what_it_decided_at_debug_and_nothing_at_the_default_level(tmp_path: Path) -> None:
    manifest = f"model_manifest:={trusted_manifest(tmp_path)}"
    with RosGraph() as g:
        debug = NodeProcess("mapper", g.domain_id, "-p", manifest, "--log-level", "debug")
        quiet = NodeProcess("mapper", g.domain_id, "-r", "__node:=quiet_mapper", "-p", manifest)
        try:
            assert g.spin_until(lambda: debug.has("loaded SCN map") and quiet.has("loaded SCN map"),
                                STARTUP_S), debug.output[-3000:] + quiet.output
            g.spin_for(WATCH_S)  # halted: waiting for input, 100 ticks a second
        finally:
            debug.stop()
            quiet.stop()
    lines = debug_lines(debug, "mapper")
    assert any("parameter speed_scale = 1.0 (from the config/mapper.yaml)" in line for line in lines), lines
    assert any("parameter model_manifest = " in line and "command line" in line for line in lines), lines
    assert any("`model` is empty, so the bundled default_model scn.pt" in line for line in lines), lines
    halts = [line for line in lines if "halted (STALE_INPUT): no action received yet" in line]
    assert 1 <= len(halts) <= WATCH_S + 3, halts  # about one a second, not one a tick
    assert not [line for line in quiet.lines if "[DEBUG]" in line], quiet.output


def test_mode_switch_says_why_its_mode_changed_at_debug() -> None:
    buttons = [0] * 12
    buttons[1] = 1  # next_mode_button (config/mode_switch.yaml)
    with RosGraph() as g:
        probe = g.node("stick")
        pub = probe.create_publisher(Joy, topics.JOY, topics.JOY_QOS)
        node = NodeProcess("mode_switch", g.domain_id, "--log-level", "debug")
        try:
            assert g.spin_until(lambda: node.has("mode xy;") and pub.get_subscription_count() > 0,
                                STARTUP_S), node.output[-3000:]
            probe.create_timer(0.05, lambda: pub.publish(Joy(
                header=Header(stamp=probe.get_clock().now().to_msg()), axes=[0.0] * 6, buttons=buttons)))
            assert g.spin_until(lambda: node.has("next_mode_button pressed"), 10.0), node.output[-3000:]
            g.spin_for(1.0)
        finally:
            node.stop()
    lines = debug_lines(node, "mode_switch")
    assert any(re.search(r"mode xy -> xz: next_mode_button pressed", line) for line in lines), lines
    assert any("halted (STALE_STATE): no joint state yet" in line for line in lines), lines
