"""Shared test helper: several real nodes on one executor, in a private context and domain."""

from __future__ import annotations

import itertools
import os
import subprocess
import time
from collections.abc import Callable

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

_domains = itertools.count((os.getpid() * 7) % 90 + 1)


def next_domain_id() -> int:
    """A DDS domain no other test of this run uses (1..100)."""
    return next(_domains) % 100 + 1


class RosGraph:
    """`with RosGraph() as g: node = g.add(SomeNode(context=g.context)); g.spin_until(...)`."""

    def __init__(self, domain_id: int | None = None) -> None:
        self.domain_id = domain_id if domain_id is not None else next_domain_id()
        self.context = Context()
        self.nodes: list[Node] = []

    def __enter__(self) -> RosGraph:
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        return self

    def __exit__(self, *exc) -> None:
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        rclpy.shutdown(context=self.context)

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name: str) -> Node:
        """A plain helper node (publishers/subscribers of the test itself)."""
        return self.add(Node(name, context=self.context))

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(end - time.monotonic(), 0.0)))

    def spin_until(self, condition: Callable[[], bool], timeout: float = 5.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return condition()

    def call(self, client, request=None, timeout: float = 5.0, settle: float = 0.0):
        """Call a service and spin until it answers; fails with the service's name if it does not.

        settle: seconds to keep spinning once the service is ready, before the request. Across
        processes service_is_ready() can turn true before the server has matched the client's
        reply reader (DDS discovery is not symmetric), and a reply sent then is lost: once,
        under CI load, the first call to another process's service got no answer in 5 s.
        """
        assert self.spin_until(client.service_is_ready, timeout), f"{client.srv_name} is not available"
        self.spin_for(settle)
        future = client.call_async(request if request is not None else client.srv_type.Request())
        assert self.spin_until(future.done, timeout), f"no answer from {client.srv_name}"
        return future.result()


def stop_process(proc: subprocess.Popen) -> None:
    """Terminate a node process, killing it if it does not exit within 5 s."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5.0)
