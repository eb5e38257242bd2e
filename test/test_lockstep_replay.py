"""Lockstep (graph.live_loop(lockstep=True)): the sim steps once per command, the mapper commands
once per action, joy_player sends one Joy per joint state. A bag then replays to the same run
every time, here checked joint state by joint state, whatever the machine's load."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from ros_graph import RosGraph
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Float64MultiArray

from actionmap_teleop.graph import Interface, JoySource, NodeSpec, live_loop
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.bag import write_joy_bag

N_SAMPLES = 150


def stick_bag(path: Path) -> Path:
    """A stick that sweeps round (a run that turns, so any lost or extra step shows)."""
    samples = [(1_000_000_000 + k * 10_000_000, [0.8 * math.cos(k / 20), 0.8 * math.sin(k / 20)], [])
               for k in range(N_SAMPLES)]
    write_joy_bag(path, samples)
    return path


def lockstep_run(bag: Path) -> np.ndarray:
    """The arm's joint positions, one row per joint state, of one lockstep replay of `bag`."""
    specs = live_loop(Interface("scn"), JoySource("bag", str(bag), wait_for_subscribers=1), lockstep=True)
    with RosGraph(specs) as g:
        states: list[list[float]] = []
        g.node("probe").create_subscription(JointState, topics.JOINT_STATES,
                                            lambda m: states.append(list(m.position[:7])), 1000)
        player = g["joy_player"]
        assert g.spin_until(lambda: player.finished, 60.0), f"the replay stalled after {len(states)} states"
        g.spin_for(0.3)  # the final zero Joy's step
    return np.array(states)


def test_a_bag_replays_to_the_same_run_every_time(tmp_path: Path) -> None:
    bag = stick_bag(tmp_path / "sweep")
    first, second = lockstep_run(bag), lockstep_run(bag)
    # One state per message and one for the final zero Joy (the start-up state came before the probe).
    assert len(first) == N_SAMPLES + 1, len(first)
    assert np.linalg.norm(first[-1] - first[0]) > 0.05, "the sweep did not move the arm"
    assert first.shape == second.shape and np.array_equal(first, second), \
        np.abs(first - second).max(axis=1)


def test_the_sim_moves_once_per_command_and_never_without(tmp_path: Path) -> None:
    with RosGraph([NodeSpec("sim_robot", {"lockstep": True})]) as g:
        probe = g.node("probe")
        states: list[JointState] = []
        probe.create_subscription(JointState, topics.JOINT_STATES, states.append, 1000)
        pub = probe.create_publisher(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND, topics.CONTROL_QOS)
        assert g.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
        g.spin_for(0.5)
        assert states == [], "a lockstep sim stepped without a command"  # (start-up state: before the probe)
        for _ in range(5):
            pub.publish(Float64MultiArray(data=[0.1] * 7))
            g.spin_for(0.05)
        pub.publish(Float64MultiArray(data=[float("nan")] * 7))  # rejected: a step at zero
        assert g.spin_until(lambda: len(states) == 6, 5.0), len(states)
        g.spin_for(0.3)
        assert len(states) == 6
        q = np.array([s.position[:7] for s in states])
        np.testing.assert_allclose(q[4] - q[0], 4 * 0.1 * 0.01, atol=1e-9)  # steps of dt = 0.01
        np.testing.assert_array_equal(q[5], q[4])


@pytest.mark.parametrize("node, topic", [("mapper", topics.ACTION), ("mode_switch", topics.JOY)])
def test_the_interface_answers_every_input_once_halts_included(node: str, topic: str) -> None:
    # Lockstep runs go without the shaper (graph.live_loop): each input's answer is the interface's own.
    with RosGraph([NodeSpec(node, {"lockstep": True, "shaper": False})]) as g:
        probe = g.node("probe")
        commands: list[list[float]] = []
        probe.create_subscription(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND,
                                  lambda m: commands.append(list(m.data)), 1000)
        action = probe.create_publisher(Joy, topic, topics.CONTROL_QOS)
        state = probe.create_publisher(JointState, topics.JOINT_STATES, topics.CONTROL_QOS)
        from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE

        def send(axes: list[float]) -> None:
            now = probe.get_clock().now().to_msg()
            js = JointState(name=list(ARM_JOINTS), position=list(READY_POSE))
            js.header.stamp = now
            state.publish(js)
            g.spin_for(0.02)
            msg = Joy(axes=axes)
            msg.header.stamp = now
            action.publish(msg)
            g.spin_for(0.05)

        assert g.spin_until(lambda: action.get_subscription_count() > 0, 5.0)
        g.spin_for(0.5)
        assert commands == [], f"a lockstep {node} commanded without input"
        for axes in ([0.5, 0.0], [0.0, 0.5], [float("nan"), 0.0], [0.5, 0.0]):
            send(axes)
        assert g.spin_until(lambda: len(commands) == 4, 5.0), len(commands)
        g.spin_for(0.3)
        assert len(commands) == 4
        assert np.any(np.abs(commands[0]) > 1e-3) and np.any(np.abs(commands[1]) > 1e-3)
        assert commands[2] == [0.0] * 7  # the NaN action: one zero, not a skipped step
        assert np.all(np.isfinite(commands))
