"""A node on an rclpy that LeanExecutor was not tested on, or that lacks a private attribute it
reads, spins rclpy's SingleThreadedExecutor instead: one WARN naming the reason, and the node
works as before (joy_input as a process: Joy in, actions out, exit 0 on SIGINT)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest
from rclpy.qos import QoSProfile
from ros_graph import RosGraph, stop_process
from sensor_msgs.msg import Joy
from std_msgs.msg import Header

from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.lean_executor import TESTED_RCLPY

WARN = "LeanExecutor off:"
# A later rclpy that renamed a private attribute, consistently: rclpy.executors loaded from its
# own source with `_sigint_gc` renamed, before anything imports it. rclpy's executor still
# works; LeanExecutor, which reads `_sigint_gc`, must not run.
RENAMED = """
import importlib.util, sys
import rclpy
spec = importlib.util.find_spec("rclpy.executors")
source = open(spec.origin).read()
assert "rclpy.executors" not in sys.modules and "self._sigint_gc" in source
module = importlib.util.module_from_spec(spec)
sys.modules[spec.name] = module
exec(compile(source.replace("_sigint_gc", "_sigint_guard"), spec.origin, "exec"), module.__dict__)
rclpy.executors = module
"""
# An rclpy release nobody ran LeanExecutor on.
UNTESTED = """
import importlib.metadata
real_version = importlib.metadata.version
importlib.metadata.version = lambda name: "99.0.0" if "rclpy" in name else real_version(name)
"""
RUN_JOY_INPUT = """
import runpy
runpy.run_module("actionmap_teleop.nodes.joy_input", run_name="__main__")
"""


def run_joy_input(prelude: str, domain_id: int) -> subprocess.Popen:
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain_id)}
    env.pop("ACTIONMAP_TELEOP_EXECUTOR", None)
    return subprocess.Popen([sys.executable, "-c", prelude + RUN_JOY_INPUT, "--ros-args"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stick_up(actions: list[Joy]) -> list[Joy]:
    return [m for m in actions if m.axes[1] > 0.9]


def actions_through(proc: subprocess.Popen, g: RosGraph) -> list[Joy]:
    """Stick up into the process's joy topic until its actions come back (or 20 s pass)."""
    probe = g.node("probe")
    got: list[Joy] = []
    probe.create_subscription(Joy, topics.ACTION, got.append, QoSProfile(depth=100))
    stick = probe.create_publisher(Joy, topics.JOY, JOY_QOS)

    def push() -> None:
        now = probe.get_clock().now().to_msg()
        stick.publish(Joy(header=Header(stamp=now), axes=[0.0, 1.0], buttons=[0]))

    probe.create_timer(0.05, push)
    g.spin_until(lambda: len(stick_up(got)) >= 10 or proc.poll() is not None, timeout=20.0)
    return got


@pytest.mark.parametrize(("prelude", "reason"), [
    (RENAMED, "rclpy has no Executor._sigint_gc"),
    (UNTESTED, f"rclpy 99.0.0 is untested (tested: {', '.join(TESTED_RCLPY)})"),
    ("", None),  # the installed rclpy: LeanExecutor, no warning
], ids=["private_attribute_missing", "untested_version", "as_installed"])
def test_node_falls_back_to_rclpy_executor_with_one_warning(prelude: str, reason: str | None) -> None:
    with RosGraph() as g:
        proc = run_joy_input(prelude, g.domain_id)
        try:
            got = actions_through(proc, g)
            assert proc.poll() is None, proc.communicate()[0]
            proc.send_signal(signal.SIGINT)
            out = proc.communicate(timeout=15)[0]
        finally:
            stop_process(proc)
    assert proc.returncode == 0, out
    assert len(stick_up(got)) >= 10, (len(got), out)
    warnings = [line for line in out.splitlines() if WARN in line]
    if reason is None:
        assert not warnings, out
        return
    assert len(warnings) == 1, out
    assert "WARN" in warnings[0] and reason in warnings[0] and "SingleThreadedExecutor" in warnings[0], out
    assert "Traceback" not in out, out
