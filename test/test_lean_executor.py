"""LeanExecutor does what rclpy's SingleThreadedExecutor does with the same nodes: timers,
subscriptions (with and without MessageInfo), services and clients, guard conditions,
coroutine callbacks, entities added and destroyed while it spins; ACTIONMAP_TELEOP_EXECUTOR
picks rclpy's instead."""

from __future__ import annotations

import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from ros_graph import next_domain_id
from std_msgs.msg import String
from std_srvs.srv import Trigger

from actionmap_teleop.ros.lean_executor import EXECUTOR_ENV, LeanExecutor, make_executor


def exercise(executor_kind: type) -> dict[str, int]:
    """What a small node saw in 2 s of spinning on this executor kind."""
    context = Context()
    rclpy.init(args=[], context=context, domain_id=next_domain_id())
    seen = {"timer": 0, "plain": 0, "with_info": 0, "served": 0, "answered": 0, "guard": 0, "coroutine": 0,
            "late_sub": 0}
    try:
        executor = executor_kind(context=context)
        node = Node("lean_probe", context=context)
        pub = node.create_publisher(String, "chatter", 10)
        node.create_timer(0.01, lambda: (seen.__setitem__("timer", seen["timer"] + 1),
                                         pub.publish(String(data="x"))))
        node.create_subscription(String, "chatter", lambda m: seen.__setitem__("plain", seen["plain"] + 1),
                                 10)

        def with_info(msg: String, info: dict) -> None:
            assert info["source_timestamp"] > 0
            seen["with_info"] += 1

        node.create_subscription(String, "chatter", with_info, 10)

        def serve(request, response):
            seen["served"] += 1
            response.success = True
            return response

        node.create_service(Trigger, "poke", serve)
        client = node.create_client(Trigger, "poke")
        guard = node.create_guard_condition(lambda: seen.__setitem__("guard", seen["guard"] + 1))

        async def coroutine(msg: String) -> None:
            seen["coroutine"] += 1

        node.create_subscription(String, "chatter", coroutine, 10)
        executor.add_node(node)
        futures, added, triggers = [], False, [0.5, 1.0, 1.5]
        start = time.monotonic()
        end = start + 2.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            if client.service_is_ready() and len(futures) < 3:
                futures.append(client.call_async(Trigger.Request()))
                futures[-1].add_done_callback(lambda f: seen.__setitem__("answered", seen["answered"] + 1))
            if triggers and time.monotonic() - start > triggers[0]:
                triggers.pop(0)
                guard.trigger()
            if not added and time.monotonic() > end - 1.0:  # an entity added while spinning
                node.create_subscription(String, "chatter", lambda m: seen.__setitem__(
                    "late_sub", seen["late_sub"] + 1), 10)
                added = True
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    return seen


@pytest.mark.parametrize("kind", [LeanExecutor, SingleThreadedExecutor])
def test_every_kind_of_callback_runs(kind: type) -> None:
    seen = exercise(kind)
    assert min(seen["timer"], seen["plain"], seen["with_info"], seen["coroutine"]) > 50, seen
    assert seen["served"] == 3 and seen["answered"] == 3 and seen["guard"] == 3, seen
    assert seen["late_sub"] > 10, seen


def test_the_environment_picks_the_executor(monkeypatch) -> None:
    context = Context()
    rclpy.init(args=[], context=context, domain_id=next_domain_id())
    try:
        monkeypatch.delenv(EXECUTOR_ENV, raising=False)
        assert type(make_executor(context)) is LeanExecutor
        monkeypatch.setenv(EXECUTOR_ENV, "rclpy")
        assert type(make_executor(context)) is SingleThreadedExecutor
        monkeypatch.setenv(EXECUTOR_ENV, "fast")
        with pytest.raises(ValueError, match="lean or rclpy"):
            make_executor(context)
    finally:
        rclpy.shutdown(context=context)


@pytest.mark.parametrize("kind", [LeanExecutor, SingleThreadedExecutor])
def test_an_entity_replaced_inside_a_callback_is_picked_up(kind: type) -> None:
    """A timer that destroys itself and creates its successor (the node's entity count stays
    the same): the old one never fires again and the new one does, on the next waits."""
    context = Context()
    rclpy.init(args=[], context=context, domain_id=next_domain_id())
    fired = {"old": 0, "new": 0, "old_after": 0}
    try:
        executor = kind(context=context)
        node = Node("lean_replace_probe", context=context)
        replaced = []

        def new() -> None:
            fired["new"] += 1

        def old() -> None:
            if replaced:
                fired["old_after"] += 1
                return
            fired["old"] += 1
            node.destroy_timer(timers[0])
            replaced.append(node.create_timer(0.005, new))

        timers = [node.create_timer(0.005, old)]
        executor.add_node(node)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    assert fired["old"] == 1 and fired["old_after"] == 0, fired
    assert fired["new"] > 20, fired
