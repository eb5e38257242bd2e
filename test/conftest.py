import os
import signal

# A test run started in the background of a non-interactive shell inherits SIGINT ignored, and
# so would every node, `study` or `record_demo` process the tests start: those that test Ctrl-C
# (the pty study, the SIGINT saves) then hang. Give them what a terminal gives.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# Keep test traffic on this machine, and each test in its own DDS domain (see ros_graph). A
# process a test starts without naming a domain gets this run's own (this worker's, under
# pytest-xdist), not the machine's default 0.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
if "ROS_DOMAIN_ID" not in os.environ:
    from ros_graph import DEFAULT_DOMAIN

    os.environ["ROS_DOMAIN_ID"] = str(DEFAULT_DOMAIN)

# Every rclpy node a test left behind in a shut-down context is destroyed when the test ends.
# rcl keeps one /rosout publisher per node name in the process: such a node, finalised by the
# garbage collector during a later test, unregisters its name, and that test's node of the same
# name ('mapper', 'joy_input') then logs to the console only. Seen in full-suite runs as /rosout
# lines that never came; ros.node.PackageNode does the same for the package's own nodes whose
# constructor fails.
import contextlib  # noqa: E402
import weakref  # noqa: E402

import pytest  # noqa: E402
from rclpy.node import Node  # noqa: E402

_made: list[weakref.ref] = []
_node_init = Node.__init__


def _tracked_init(self, *args, **kwargs) -> None:
    _node_init(self, *args, **kwargs)
    _made.append(weakref.ref(self))


Node.__init__ = _tracked_init


@pytest.fixture(autouse=True)
def _destroy_nodes_left_alive():
    """After each test, destroy the nodes whose context is shut down (their graph is gone);
    nodes in a live context belong to a fixture that outlives the test and stay."""
    yield
    alive = []
    for ref in _made:
        node = ref()
        if node is None or getattr(node, "_destroyed", False):
            continue
        if node.context.ok():
            alive.append(ref)
            continue
        with contextlib.suppress(Exception):  # destroyed by its owner already: nothing left
            node.destroy_node()
    _made[:] = alive


@pytest.fixture(scope="session")
def quick_generated(tmp_path_factory) -> tuple:
    """`evaluate all --quick --data none`, run once: (its --out folder, its settings.json).

    test_eval_all_quick_shared starts from a copy of its runs/ (the cache), so the 18 maps of
    the generated sets are trained once per session rather than twice (about 30 s)."""
    from eval_quick_support import run_quick

    out = tmp_path_factory.mktemp("quick_generated")
    return out, run_quick(out, "none")


def pytest_xdist_auto_num_workers(config) -> int:
    """`-n auto`: a worker per core this process may use, at most 4. Half the suite's time is
    waiting (real-time trials, DDS discovery, child processes starting): two workers on two
    cores took 490 s where one took 909. The tests' timing margins hold with a busy process
    beside each (the study trials, the fault tests); more workers than cores would not."""
    return max(1, min(len(os.sched_getaffinity(0)), 4))
