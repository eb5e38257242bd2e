"""Two arms side by side on one ROS domain: sim_robot, joy_input and mapper in /left and again in
/right (six processes, `-r __ns:=`), as the README's "Two arms side by side" runs them. A stick
on /left/joy moves the left arm only; neither sim warns of a second commander; the real
`ros2 topic list` and `ros2 service list` show each graph's names under its namespace and none
at the root. The in-process graph (teleop's LiveGraph) takes a namespace the same way."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fault_support import process_env
from ros2_cli import DISCOVERY_TRIES, ROS2, SPIN_S, STARTUP_S, NodeProcess, requires_ros2, ros2
from ros_graph import RosGraph, next_domain_id, stop_process
from sensor_msgs.msg import JointState

from actionmap_teleop.cli.teleop import parse_args
from actionmap_teleop.graph import LiveGraph, NodeSpec
from actionmap_teleop.robot.panda import READY_POSE
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.bag import bag_topics
from actionmap_teleop.sim.run_log import load_run

ARMS = ("/left", "/right")
STICK = "{header: {stamp: now}, axes: [0.0, 0.8]}"
NODES = ("sim_robot", "joy_input", "mapper")


def ready_line(ns: str, name: str) -> str:
    """What each node's start-up line says once it runs, with its topics resolved in `ns`."""
    return {"sim_robot": f"{ns}/forward_velocity_controller/commands -> {ns}/joint_states",
            "joy_input": f"{ns}/joy -> {ns}/action",
            "mapper": f"{ns}/action + {ns}/joint_states -> {ns}/forward_velocity_controller/commands"}[name]


COMMANDER_WARNINGS = ("publishers on", "fight", "conflicting commander")
# What each graph must show under its namespace (and must not show at the root).
GRAPH_TOPICS = ("joy", "action", "joint_states", "forward_velocity_controller/commands", "hand_pose",
                "robot_description", "sim_robot/status", "mapper/status")


class Arm:
    """The test's view of one arm: the latest joint states on <ns>/joint_states."""

    def __init__(self, node, namespace: str) -> None:
        self.states: list[JointState] = []
        node.create_subscription(JointState, f"{namespace}/{topics.JOINT_STATES}", self.states.append,
                                 topics.CONTROL_QOS)

    def q(self) -> np.ndarray | None:
        return np.array(self.states[-1].position[:7]) if self.states else None

    def moved(self) -> float:
        return float(np.linalg.norm(self.q() - READY_POSE)) if self.states else 0.0


@pytest.fixture
def two_graphs():
    domain = next_domain_id()
    procs = {(ns, name): NodeProcess(name, domain, "-r", f"__ns:={ns}") for ns in ARMS for name in NODES}
    try:
        yield domain, procs
    finally:
        for proc in procs.values():
            proc.stop()


def output(procs) -> str:
    return "\n".join(f"--- {ns} {name} (rc {p.proc.poll()}):\n{p.output[-1500:]}"
                     for (ns, name), p in procs.items())


def ros2_list(g: RosGraph, kind: str, wanted: set[str]) -> set[str]:
    """`ros2 topic|service list`, tried again while a wanted name is missing: a fresh CLI node
    that has not discovered all twelve nodes within its spin time is no failure of the names."""
    for _ in range(DISCOVERY_TRIES):
        names = set(ros2(g, kind, "list", "--spin-time", str(SPIN_S)).split())
        if wanted <= names:
            break
    return names


@requires_ros2
def test_a_stick_on_left_joy_moves_only_the_left_arm(two_graphs) -> None:
    domain, procs = two_graphs
    for (ns, name), proc in procs.items():
        assert proc.wait_for(ready_line(ns, name), STARTUP_S), f"{ns}/{name} did not start\n" + output(procs)
    with RosGraph(domain_id=domain) as g:
        probe = g.node("two_arms_test")
        left, right = Arm(probe, "/left"), Arm(probe, "/right")
        assert g.spin_until(lambda: left.q() is not None and right.q() is not None, 30.0), output(procs)
        np.testing.assert_allclose(left.q(), READY_POSE, atol=1e-6)
        np.testing.assert_allclose(right.q(), READY_POSE, atol=1e-6)

        # The README's stick, with the real CLI: 3 s at 20 Hz once joy_input matched (-w 1).
        pub = subprocess.Popen([str(ROS2), "topic", "pub", "-w", "1", "-r", "20", "-t", "60", "/left/joy",
                                "sensor_msgs/msg/Joy", STICK], env=process_env(domain),
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            moved = g.spin_until(lambda: left.moved() > 0.05, 60.0)
            g.spin_until(lambda: pub.poll() is not None, 30.0)
        finally:
            stop_process(pub)
        assert moved, f"the left arm did not move ({left.moved():.4f} rad)\n{pub.stdout.read()}\n" \
            + output(procs)
        g.spin_for(1.0)  # the right arm has had time to move, were it listening to /left/joy
        assert right.moved() < 1e-6, f"the right arm moved {right.moved():.4f} rad\n" + output(procs)

        names = ros2_list(g, "topic", {f"{ns}/{t}" for ns in ARMS for t in GRAPH_TOPICS})
        services = ros2_list(g, "service", {f"{ns}/{topics.RESET_SERVICE}" for ns in ARMS})
    for ns in ARMS:
        missing = [f"{ns}/{t}" for t in GRAPH_TOPICS if f"{ns}/{t}" not in names]
        assert not missing, f"ros2 topic list lacks {missing}: {sorted(names)}"
        assert f"{ns}/{topics.RESET_SERVICE}" in services, sorted(services)
    at_root = [f"/{t}" for t in GRAPH_TOPICS if f"/{t}" in names]
    assert not at_root, f"topics left at the root, shared by both arms: {at_root}"
    assert topics.DIAGNOSTICS in names  # one system-wide topic, by convention (see ros.topics)
    for (ns, name), proc in procs.items():
        warned = [line for line in proc.lines if any(w in line for w in COMMANDER_WARNINGS)]
        assert not warned, f"{ns}/{name} warned of a second commander: {warned}"


def test_the_in_process_graph_takes_a_namespace() -> None:
    with LiveGraph([NodeSpec("sim_robot")], domain_id=next_domain_id(), namespace="/left") as g:
        sim = g["sim_robot"]
        assert sim.get_fully_qualified_name() == "/left/sim_robot"
        published = {pub.topic_name for pub in sim.publishers}
        assert {"/left/joint_states", "/left/sim_robot/status", "/left/robot_description"} <= published
        assert topics.DIAGNOSTICS in published and "/joint_states" not in published
    assert parse_args(["--namespace", "/left"]).namespace == "/left"
    with pytest.raises(SystemExit):
        parse_args(["--namespace", "left"])  # not absolute: refused in one line by argparse


def test_two_teleops_run_side_by_side(tmp_path: Path) -> None:
    """The README's `teleop --namespace /left` and `--namespace /right`, at once on one domain: each
    drives its own arm, neither sim sees a second commander, and the left run's bag keeps the
    root names render reads (/joint_states), its namespace in /run_info."""
    domain, bag = next_domain_id(), tmp_path / "left_bag"
    more = {"/left": ["--map", "scn", "--record", str(bag)], "/right": ["--map", "mode_switching"]}
    logs = {ns: tmp_path / f"teleop_{ns.strip('/')}.log" for ns in ARMS}
    teleop, procs = str(Path(sys.executable).parent / "teleop"), {}
    for ns, log in logs.items():
        with log.open("w") as out:
            procs[ns] = subprocess.Popen(
                [teleop, "--namespace", ns, "--user", "sim", "--seed", "3", "--duration", "6", *more[ns]],
                env=process_env(domain), stdout=out, stderr=subprocess.STDOUT)
    try:
        codes = {ns: proc.wait(timeout=300) for ns, proc in procs.items()}
    finally:
        for proc in procs.values():
            stop_process(proc)
    texts = {ns: log.read_text() for ns, log in logs.items()}
    for ns, text in texts.items():
        assert codes[ns] == 0, f"teleop --namespace {ns}:\n{text[-3000:]}"
        assert float(text.split("hand travelled: ")[1].split(" m")[0]) > 0.02, text[-3000:]
        warned = [line for line in text.splitlines() if any(w in line for w in COMMANDER_WARNINGS)]
        assert not warned, f"{ns}: {warned}"
        other = "/right" if ns == "/left" else "/left"
        assert other not in text, f"{ns}'s run names the other arm's nodes:\n{text[-3000:]}"
    recorded = bag_topics(bag)
    assert {"/joint_states", "/joy", "/cup_state", "/run_info"} <= set(recorded), recorded
    assert not any(t.startswith("/left") for t in recorded), recorded
    assert load_run(bag).info.get("namespace") == "/left"
