"""A stamp from another clock (sim time vs wall time), far in the future or late is
reported and treated as stale, not as fresh forever."""

from __future__ import annotations

import numpy as np
import pytest
from fault_support import CommandLog, Feeder, StatusLog, mapper_overrides
from ros_graph import RosGraph
from sensor_msgs.msg import Joy

from actionmap_teleop.nodes.mapper import MapperNode
from actionmap_teleop.nodes.mode_switch import ModeSwitchNode
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.status import StatusCode


def sim_time_offset(node) -> float:
    """The offset that turns this node's wall-clock stamps into sim time near 100 s."""
    return 100.0 - node.get_clock().now().nanoseconds * 1e-9


@pytest.mark.parametrize(("offset", "words"), [("sim", "another clock"), (3600.0, "another clock"),
                                               (0.8, "in the future"), (-0.8, "old")])
def test_mapper_halts_on_a_stamp_from_another_clock(tmp_path, offset, words) -> None:
    with RosGraph() as g:
        g.add(MapperNode(context=g.context, overrides=mapper_overrides(tmp_path)))
        node = g.node("clock_test")
        log, cmds, feed = StatusLog(node, "/mapper/status"), CommandLog(node), Feeder(node)
        assert g.spin_until(cmds.moving, 5.0), "never moved with good stamps"
        feed.action_offset = sim_time_offset(node) if offset == "sim" else offset
        assert g.spin_until(lambda: log.last() == StatusCode.STALE_INPUT, 3.0)
        g.spin_for(1.0)  # and it stays stale: the stamp never becomes fresh
        assert log.last() == StatusCode.STALE_INPUT and words in log.entries[-1][2], log.entries[-1]
        assert not np.any(cmds.commands[-1][1])


def test_mapper_joint_state_from_sim_time_is_stale(tmp_path) -> None:
    from sensor_msgs.msg import JointState

    from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE

    with RosGraph() as g:
        g.add(MapperNode(context=g.context, overrides=mapper_overrides(tmp_path)))
        node = g.node("clock_test")
        log, feed = StatusLog(node, "/mapper/status"), Feeder(node)
        feed.send_state = False
        pub = node.create_publisher(JointState, topics.JOINT_STATES, topics.CONTROL_QOS)

        def sim_state() -> None:
            msg = JointState(name=list(ARM_JOINTS), position=READY_POSE.tolist())
            msg.header.stamp.sec = 100  # sim time
            pub.publish(msg)

        node.create_timer(0.01, sim_state)

        def stale_from_another_clock() -> bool:
            # Before the first state arrives (DDS matching) the mapper is stale with
            # "no joint state received yet"; the sim-stamped states must then read "another clock".
            return log.last() == StatusCode.STALE_STATE and "another clock" in log.entries[-1][2]

        assert g.spin_until(stale_from_another_clock, 5.0), log.entries[-3:]


def test_mode_switch_treats_joy_from_another_clock_as_stale() -> None:
    from test_mode_switch_bad_input import Arm

    with RosGraph() as g:
        g.add(ModeSwitchNode(context=g.context))
        node = g.node("clock_test")
        log, cmds, _arm = StatusLog(node, "/mode_switch/status"), CommandLog(node), Arm(node)
        pub = node.create_publisher(Joy, topics.JOY, topics.JOY_QOS)
        offset = [0.0]

        def joy() -> None:
            msg = Joy(axes=[0.0, 1.0], buttons=[0] * 12)
            ns = node.get_clock().now().nanoseconds + int(offset[0] * 1e9)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            pub.publish(msg)

        node.create_timer(0.02, joy)
        assert g.spin_until(cmds.moving, 5.0)
        offset[0] = sim_time_offset(node)
        assert g.spin_until(lambda: log.last() == StatusCode.STALE_INPUT, 3.0)
        g.spin_for(0.8)
        assert log.last() == StatusCode.STALE_INPUT and "another clock" in log.entries[-1][2]
        assert not np.any(cmds.commands[-1][1])
