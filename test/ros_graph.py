"""Shared test helper: the package's live graph (actionmap_teleop.graph) and the test's own nodes on one
executor, in a private context and DDS domain."""

from __future__ import annotations

import itertools
import os
import subprocess
from collections.abc import Iterable

from rclpy.node import Node

from actionmap_teleop.graph import LiveGraph, NodeSpec


def worker_domains() -> range:
    """The DDS domains this test process may use: its share of 1..100 when pytest-xdist runs the
    suite in several workers (they must never meet in one domain); without xdist (one file run
    by hand, maybe beside a suite or another such run) ten of 101..230, picked by process id."""
    if "PYTEST_XDIST_WORKER" not in os.environ:
        first = 101 + (os.getpid() % 13) * 10
        return range(first, first + 10)
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    index = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw"))
    size = 100 // count
    return range(index * size + 1, (index + 1) * size + 1)


# The first is the default of the processes a test starts without naming one (conftest); the
# rest are drawn in turn, one per graph.
DEFAULT_DOMAIN, *_drawn = worker_domains()
_domains = itertools.count(os.getpid() * 7)


def next_domain_id() -> int:
    """A DDS domain no other test of this run uses now (one of worker_domains())."""
    return _drawn[next(_domains) % len(_drawn)]


class RosGraph(LiveGraph):
    """`with RosGraph(specs) as g: probe = g.node("probe"); g.spin_until(...)`.

    The package's LiveGraph (the nodes of `specs`, e.g. graph.live_loop(...)) in a domain of
    its own, plus the test's helper nodes.
    """

    def __init__(self, specs: Iterable[NodeSpec] = (), domain_id: int | None = None) -> None:
        super().__init__(specs, domain_id=domain_id if domain_id is not None else next_domain_id())

    def node(self, name: str) -> Node:
        """A plain helper node (publishers/subscribers of the test itself)."""
        return self.add(Node(name, context=self.context))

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
