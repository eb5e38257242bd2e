"""The README's `ros2 topic echo ... /robot_description --once`, run with the real ros2 CLI
against a sim_robot process, prints the latched URDF (on Jazzy, echo subscribes best effort
unless told `--qos-reliability reliable`, and then printed nothing)."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

from ros2_cli import NodeProcess, requires_ros2, ros2
from ros_graph import RosGraph

ROOT = Path(__file__).resolve().parents[1]
STARTUP_S = 90.0  # MuJoCo and Pinocchio imports and DDS discovery on a busy 2-core machine


def readme_echo_command() -> list[str]:
    """The README's echo of /robot_description (in a table cell), as words."""
    found = re.findall(r"`(ros2 topic echo [^`]*/robot_description[^`]*)`", (ROOT / "README.md").read_text())
    assert len(found) == 1, found
    return shlex.split(found[0])


@requires_ros2
def test_the_readme_echo_prints_the_urdf() -> None:
    command = readme_echo_command()
    with RosGraph() as g:
        probe = g.node("probe")
        sim = NodeProcess("sim_robot", g.domain_id)
        try:
            def advertised() -> bool:
                return any(name == "/robot_description" for name, _ in probe.get_topic_names_and_types())

            assert g.spin_until(advertised, STARTUP_S), sim.output
            out = ros2(g, *command[1:], timeout=60.0)  # ros2() adds --no-daemon: no daemon outlives the test
        finally:
            sim.stop()
    assert "<robot" in out and "panda_joint1" in out, out[-2000:]
