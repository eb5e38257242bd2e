"""The sim's cup state comes at most `cup_state_rate_hz`: every tick at 100 Hz, every 5th at
500 Hz (stamped like that tick's joint state), and at once after a reset."""

from __future__ import annotations

import json

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_graph import RosGraph
from sim_probe import SimProbe, stamp_s
from std_msgs.msg import String

RECORD_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def record(rate_hz: float, seconds: float = 1.0) -> tuple[list[float], list[float], float, list[float]]:
    """(joint-state stamps, cup-state stamps, the reset's time, cup stamps after it)."""
    with RosGraph() as graph:
        probe = SimProbe(graph, rate_hz=rate_hz)
        cups: list[float] = []
        probe.node.create_subscription(String, "/cup_state", lambda m: cups.append(json.loads(m.data)["t"]),
                                       RECORD_QOS)
        graph.spin_for(0.3)  # matched
        start = probe.now()
        probe.stream([0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], seconds)
        graph.spin_for(0.05)
        states = [stamp_s(m) for m in probe.states if start <= stamp_s(m) < start + seconds]
        in_window = [t for t in cups if start <= t < start + seconds]
        before_reset = probe.now()
        assert probe.reset().success
        graph.spin_for(0.05)
        return states, in_window, before_reset, [t for t in cups if t > before_reset]


@pytest.mark.parametrize(("rate_hz", "every"), [(100.0, 1), (500.0, 5)])
def test_cup_state_at_most_its_rate_and_after_a_reset(rate_hz: float, every: int) -> None:
    states, cups, reset_at, after_reset = record(rate_hz)
    assert len(states) > 0.5 * rate_hz, len(states)
    assert set(cups) <= set(states), "a cup state carries its tick's joint-state stamp"
    assert abs(len(cups) - len(states) / every) <= 2, (len(cups), len(states))
    assert after_reset and after_reset[0] - reset_at < 0.05, "no cup state right after the reset"
