"""A context shut down while a callback runs (a SIGTERM landing mid-publish: rclpy's signal
handler shuts it down from its own thread) ends the spin as a shutdown, on either executor,
so a node process exits 0 instead of with an RCLError traceback (seen once from sim_robot in
CI)."""

from __future__ import annotations

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from ros_graph import next_domain_id
from std_msgs.msg import String

from actionmap_teleop.ros.lean_executor import EXECUTOR_ENV
from actionmap_teleop.ros.runner import spin


@pytest.mark.parametrize("kind", ["lean", "rclpy"])
def test_a_publish_on_a_context_shut_down_mid_callback_is_a_shutdown(kind: str, monkeypatch) -> None:
    monkeypatch.setenv(EXECUTOR_ENV, kind)
    context = Context()
    rclpy.init(args=[], context=context, domain_id=next_domain_id())
    node = Node("dying_publisher", context=context)
    pub = node.create_publisher(String, "chatter", 10)
    published = []

    def tick() -> None:
        published.append(True)
        if len(published) == 3:
            context.shutdown()  # what the signal handler's thread does between two lines here
        pub.publish(String(data="x"))

    node.create_timer(0.01, tick)
    try:
        with pytest.raises(ExternalShutdownException) as caught:
            spin(node)
        assert "context is invalid" in str(caught.value.__cause__)
        assert len(published) == 3
    finally:
        node.destroy_node()
        if context.ok():
            context.shutdown()


def test_other_errors_still_propagate() -> None:
    context = Context()
    rclpy.init(args=[], context=context, domain_id=next_domain_id())
    node = Node("failing_callback", context=context)

    def tick() -> None:
        raise RuntimeError("a real bug")

    node.create_timer(0.01, tick)
    try:
        with pytest.raises(RuntimeError, match="a real bug"):
            spin(node)
    finally:
        node.destroy_node()
        context.shutdown()
