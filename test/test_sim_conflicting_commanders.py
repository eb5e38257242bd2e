"""One commander at a time: sim_robot tells commanders apart by the publisher GID of each
command, refuses all but the first (status CONFLICTING_COMMANDERS naming the ignored node) and
hands the arm over once the first has been silent for `arbitration_timeout`."""

from __future__ import annotations

from functools import partial

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from fault_support import arm_moving, scn_loop, spawn
from mode_switch_support import Joystick
from ros_graph import RosGraph, next_domain_id, stop_process
from sensor_msgs.msg import JointState
from sim_probe import RECORD_QOS, SimProbe, stamp_s
from std_msgs.msg import Float64MultiArray

from actionmap_teleop.ros import topics
from actionmap_teleop.ros.status import LEVELS, StatusCode, read_status
from actionmap_teleop.safety.arbiter import CommandArbiter

FIRST = [0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
SECOND = [-0.3, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0]
FIGHT_S = 1.5


class Commander:
    """A node of its own publishing joint velocities on the sim's command topic."""

    def __init__(self, graph, name: str, values: list[float]) -> None:
        self.node = graph.node(name)
        self.pub = self.node.create_publisher(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND,
                                              topics.CONTROL_QOS)
        self.msg = Float64MultiArray(data=values)

    def send(self) -> None:
        self.pub.publish(self.msg)


def _fight(graph, probe: SimProbe, commanders: list[Commander], seconds: float) -> tuple[float, float]:
    """Each commander sends every 10 ms, interleaved; (start, end) in node-clock seconds."""
    start = probe.now()
    while probe.now() < start + seconds:
        for c in commanders:
            c.send()
            graph.spin_for(0.005)
    return start, probe.now()


def _velocities(probe: SimProbe, start: float, end: float) -> np.ndarray:
    return np.array([m.velocity[:7] for m in probe.states if start < stamp_s(m) <= end])


def _largest_jump(v: np.ndarray) -> float:
    return float(np.max(np.abs(np.diff(v, axis=0)))) if len(v) > 1 else 0.0


def _run(arbitration_timeout: float):
    with RosGraph() as graph:
        probe = SimProbe(graph, arbitration_timeout=arbitration_timeout)
        statuses: list[DiagnosticStatus] = []
        probe.node.create_subscription(DiagnosticStatus, "/sim_robot/status", statuses.append, RECORD_QOS)
        first, second = Commander(graph, "first_commander", FIRST), Commander(graph, "intruder", SECOND)
        assert graph.spin_until(lambda: first.pub.get_subscription_count() > 0
                                and second.pub.get_subscription_count() > 0, 10.0)
        for _ in range(20):  # the first is first: it alone commands for 0.2 s
            first.send()
            graph.spin_for(0.01)
        fight = _fight(graph, probe, [first, second], FIGHT_S)
        alone = _fight(graph, probe, [second], 1.5)  # the first has stopped
        graph.spin_for(0.1)
    return probe, statuses, fight, alone


def test_the_first_commander_keeps_the_arm_and_the_second_takes_over_after_the_timeout(
        record_property) -> None:
    probe, statuses, (f0, f1), (a0, a1) = _run(0.5)
    during = _velocities(probe, f0 + 0.05, f1)
    assert len(during) > 50
    jump = _largest_jump(during)
    print(f"arbitration on: largest per-tick velocity jump with two commanders {jump:.3g} rad/s "
          f"over {len(during)} ticks")
    np.testing.assert_allclose(during, np.tile(FIRST, (len(during), 1)), atol=1e-9)  # the first only
    conflicts = [m for m in statuses if read_status(m)[0] == StatusCode.CONFLICTING_COMMANDERS]
    assert conflicts, [m.message for m in statuses]
    values = {kv.key: kv.value for kv in conflicts[-1].values}
    assert values["ignored"] == "/intruder" and values["commander"] == "/first_commander", values
    assert "/intruder" in conflicts[-1].message
    assert conflicts[-1].level == LEVELS[StatusCode.CONFLICTING_COMMANDERS] == DiagnosticStatus.WARN
    warned = [line for line in probe.logs if line.startswith("conflicting commanders")]
    assert len(warned) == 1 and "/intruder" in warned[0], probe.logs  # once per change
    # The first silent for arbitration_timeout (0.5 s; its last command expired after 0.2 s):
    # the second's commands move the arm.
    after = _velocities(probe, a0 + 0.7, a1)
    assert len(after) > 30
    np.testing.assert_allclose(after, np.tile(SECOND, (len(after), 1)), atol=1e-9)
    assert any(line.startswith("no conflicting commander") for line in probe.logs), probe.logs
    record_property("observed", f"two commanders, arbitration on: largest per-tick jump {jump:.3g} rad/s "
                                f"over {len(during)} ticks (the first's command only), "
                                "CONFLICTING_COMMANDERS (WARN) naming /intruder, 1 log line; the second "
                                "takes over after the timeout")


def test_without_arbitration_the_commanders_fight(record_property) -> None:
    """The baseline (`arbitration_timeout: 0`, the old behaviour): the newest command wins each tick."""
    probe, statuses, (f0, f1), _ = _run(0.0)
    during = _velocities(probe, f0 + 0.05, f1)
    jumps = np.max(np.abs(np.diff(during, axis=0)), axis=1)
    print(f"arbitration off: largest per-tick velocity jump {jumps.max():.3g} rad/s; "
          f"{int(np.sum(jumps > 0.05))} of {len(jumps)} ticks jumped by more than 0.05 rad/s")
    assert jumps.max() > 0.5  # between FIRST and SECOND
    record_property("observed", f"baseline, arbitration off: largest jump {jumps.max():.3g} rad/s, "
                                f"{int(np.sum(jumps > 0.05))} of {len(jumps)} ticks jumped > 0.05 rad/s")
    assert not any(read_status(m)[0] == StatusCode.CONFLICTING_COMMANDERS for m in statuses)


INTRUDER = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.5]  # unmistakable: the mapper never turns joint 7 so fast
STARTUP_S = 90.0  # torch + the model on a busy 2-core machine


def test_a_second_publisher_cannot_take_the_arm_from_a_running_mapper(tmp_path) -> None:
    """The live loop with the mapper in its own process; a second node then commands too."""
    domain = next_domain_id()
    loop = scn_loop(tmp_path)
    mapper_cmd = next(spec for spec in loop if spec.name == "mapper").command()
    with RosGraph([spec for spec in loop if spec.name != "mapper"], domain_id=domain) as g:
        node = g.node("commanders_test")
        Joystick(node).stick(0.0, 1.0)
        states: list = []
        node.create_subscription(JointState, topics.JOINT_STATES, states.append, RECORD_QOS)
        statuses: list[DiagnosticStatus] = []
        node.create_subscription(DiagnosticStatus, "/sim_robot/status", statuses.append, RECORD_QOS)
        intruder = Commander(g, "intruder", INTRUDER)
        mapper = spawn(mapper_cmd, domain, tmp_path / "mapper.log")
        try:
            assert g.spin_until(partial(arm_moving, states), STARTUP_S), \
                (tmp_path / "mapper.log").read_text()[-3000:]
            g.spin_for(0.3)
            start = node.get_clock().now().nanoseconds * 1e-9
            for _ in range(150):
                intruder.send()
                g.spin_for(0.01)
            end = node.get_clock().now().nanoseconds * 1e-9
        finally:
            stop_process(mapper)
    v = np.array([m.velocity[:7] for m in states if start < stamp_s(m) <= end])
    assert len(v) > 50 and np.any(v)
    # Reported, not bounded: the mapper's own stream has jumps of its own (the sim's position
    # limits, a halt to zero when a loaded machine starves it past command_timeout).
    print(f"mapper + intruder, arbitration on: largest per-tick velocity jump {_largest_jump(v):.3g} rad/s "
          f"over {len(v)} ticks; joint 7 at most {np.max(np.abs(v[:, 6])):.3g} rad/s (intruder: 1.5)")
    assert np.min(np.linalg.norm(v - INTRUDER, axis=1)) > 0.5  # never the intruder's command
    conflicts = [m for m in statuses if read_status(m)[0] == StatusCode.CONFLICTING_COMMANDERS]
    assert conflicts, [m.message for m in statuses][-20:]
    values = {kv.key: kv.value for kv in conflicts[-1].values}
    assert values["ignored"] == "/intruder" and values["commander"] == "/mapper", values


def test_the_arbiter_rules() -> None:
    ms = 1_000_000
    arbiter = CommandArbiter(500 * ms)
    assert arbiter.admit(b"A", 0) and not arbiter.admit(b"B", 10 * ms)
    assert arbiter.ignored(20 * ms) == (b"B",)
    assert arbiter.admit(b"A", 400 * ms) and not arbiter.admit(b"B", 600 * ms)  # A heard 200 ms ago
    assert arbiter.admit(b"B", 1000 * ms)  # A silent for 600 ms > 500: B takes over
    assert not arbiter.admit(b"A", 1010 * ms) and arbiter.ignored(1020 * ms) == (b"A",)
    assert arbiter.ignored(1600 * ms) == ()  # A gave up
    off = CommandArbiter(0)
    assert off.admit(b"A", 0) and off.admit(b"B", 1) and off.admit(b"A", 2)
    assert CommandArbiter(500 * ms).admit(None, 0)  # an unknown sender is not refused
