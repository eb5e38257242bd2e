"""After Ctrl-C a node process tears down only once rclpy's signal thread is done (it shuts the
context down last), so the teardown cannot race that thread (record_demo died by SIGSEGV at
SIGINT in 3 of 70 runs of its shutdown test before, 0 of 60 after):
- a real SIGINT: rclpy shuts the context down (what the wait relies on), and the
  KeyboardInterrupt leaves `ros.runner.spin` with it shut down;
- a signal thread that is late (a thread shutting the context down 0.1 s after the
  KeyboardInterrupt): spin waits for it;
- a KeyboardInterrupt that no signal sent: the wait gives up after its bound."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from ros_graph import next_domain_id

from actionmap_teleop.ros.runner import await_signal_shutdown, spin

ROOT = Path(__file__).resolve().parents[1]
LATE_S = 0.1
SCRIPT = """
import os, signal
import rclpy
from rclpy.node import Node
from actionmap_teleop.ros.runner import spin
rclpy.init()
node = Node("ctrl_c_probe")
node.create_timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
try:
    spin(node)
except KeyboardInterrupt:
    print("context ok after spin:", node.context.ok(), flush=True)
"""


def test_ctrl_c_leaves_spin_with_the_context_shut_down() -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ROS_DOMAIN_ID": str(next_domain_id())}
    done = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=60)
    assert "context ok after spin: False" in done.stdout, done.stdout + done.stderr


def test_spin_waits_for_a_late_signal_thread() -> None:
    context = Context()
    rclpy.init(args=[], context=context, domain_id=next_domain_id())
    node = Node("late_signal_probe", context=context)

    def interrupted() -> None:
        threading.Timer(LATE_S, context.shutdown).start()
        raise KeyboardInterrupt

    node.create_timer(0.05, interrupted)
    try:
        start = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            spin(node)
        assert not context.ok() and time.monotonic() - start >= LATE_S
    finally:
        node.destroy_node()


def test_a_keyboard_interrupt_of_no_signal_waits_only_the_bound() -> None:
    context = Context()
    rclpy.init(args=[], context=context, domain_id=next_domain_id())
    try:
        start = time.monotonic()
        await_signal_shutdown(context, timeout=0.2)
        assert 0.2 <= time.monotonic() - start < 1.0 and context.ok()
    finally:
        context.shutdown()
