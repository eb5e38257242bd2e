"""Every topic's QoS is the documented one (topics.QOS_TABLE, README's Topics section),
and a peer with an incompatible profile produces a clear warning, not silence."""

from __future__ import annotations

from fault_support import mapper_overrides
from rcl_interfaces.msg import Log
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_graph import RosGraph
from sensor_msgs.msg import JointState, Joy

from actionmap_teleop.nodes.cmd_guard import CmdGuardNode
from actionmap_teleop.nodes.joy_input import JoyInputNode
from actionmap_teleop.nodes.mapper import MapperNode
from actionmap_teleop.nodes.mode_switch import ModeSwitchNode
from actionmap_teleop.nodes.sim_robot import SimRobotNode
from actionmap_teleop.ros import topics

INFRASTRUCTURE = {"/rosout", "/parameter_events"}


def key(qos: QoSProfile) -> tuple:
    return (qos.reliability, qos.durability, qos.history, qos.depth)


def test_every_topic_has_its_documented_profile(tmp_path) -> None:
    table = {topics.root_name(row.topic): row for row in topics.QOS_TABLE}  # the rows are relative
    with RosGraph() as g:
        nodes = [g.add(SimRobotNode(context=g.context)), g.add(JoyInputNode(context=g.context)),
                 g.add(MapperNode(context=g.context, overrides=mapper_overrides(tmp_path))),
                 g.add(ModeSwitchNode(context=g.context)), g.add(CmdGuardNode(context=g.context))]
        checked = 0
        for node in nodes:
            name = node.get_name()
            for pub in node.publishers:
                if pub.topic_name in INFRASTRUCTURE:
                    continue
                row = table.get(pub.topic_name)
                assert row is not None, f"{name} publishes {pub.topic_name}, which is not in QOS_TABLE"
                assert name in row.publishers, f"{name} is not listed as a publisher of {pub.topic_name}"
                assert key(pub.qos_profile) == key(row.publisher_qos), (name, pub.topic_name)
                checked += 1
            for sub in node.subscriptions:
                if sub.topic_name in INFRASTRUCTURE:
                    continue
                row = table.get(sub.topic_name)
                assert row is not None, f"{name} subscribes {sub.topic_name}, which is not in QOS_TABLE"
                assert name in row.subscriber_qos, f"{name} is not listed as a subscriber of {sub.topic_name}"
                assert key(sub.qos_profile) == key(row.subscriber_qos[name]), (name, sub.topic_name)
                checked += 1
        assert checked >= 16
        # Each documented pair is compatible: a reliable subscriber never faces a best-effort
        # publisher, and a transient-local subscriber never faces a volatile one.
        for row in topics.QOS_TABLE:
            for sub_qos in row.subscriber_qos.values():
                assert not (sub_qos.reliability == ReliabilityPolicy.RELIABLE
                            and row.publisher_qos.reliability == ReliabilityPolicy.BEST_EFFORT), row.topic
                assert not (sub_qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
                            and row.publisher_qos.durability == DurabilityPolicy.VOLATILE), row.topic


def test_incompatible_peers_are_reported(tmp_path) -> None:
    with RosGraph() as g:
        g.add(SimRobotNode(context=g.context))
        g.add(MapperNode(context=g.context, overrides=mapper_overrides(tmp_path)))
        test = g.node("qos_test")
        logs: list[Log] = []
        test.create_subscription(Log, "/rosout", logs.append, 1000)
        best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        test.create_publisher(Joy, topics.ACTION, best_effort)  # mapper's subscription is reliable
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        test.create_subscription(JointState, topics.JOINT_STATES, lambda m: None, latched)  # sim is volatile

        def warned(node: str, topic: str, policy: str) -> bool:
            return any(m.name == node and m.level == Log.WARN
                       and f"incompatible QoS on {topics.root_name(topic)}:" in m.msg
                       and policy in m.msg and "NO messages" in m.msg for m in logs)

        assert g.spin_until(lambda: warned("mapper", topics.ACTION, "RELIABILITY"), 5.0), \
            [m.msg for m in logs if "QoS" in m.msg]
        assert g.spin_until(lambda: warned("sim_robot", topics.JOINT_STATES, "DURABILITY"), 5.0), \
            [m.msg for m in logs if "QoS" in m.msg]
