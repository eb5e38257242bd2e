"""Two nodes publishing joint velocity commands fight over the arm: sim_robot WARNs naming
both, once per change of the set of publishers (checked at ~1 Hz, not per tick)."""

from __future__ import annotations

from fault_support import RosoutLog
from ros_graph import RosGraph
from std_msgs.msg import Float64MultiArray

from actionmap_teleop.nodes.sim_robot import SimRobotNode
from actionmap_teleop.ros import topics


def test_a_second_commander_is_warned_about_by_name(record_property):
    with RosGraph() as g:
        log = RosoutLog(g.node("log_probe"))
        g.add(SimRobotNode(context=g.context))
        first = g.node("first_commander").create_publisher(
            Float64MultiArray, topics.JOINT_VELOCITY_COMMAND, topics.CONTROL_QOS)
        g.spin_for(2.5)
        assert log.warnings("sim_robot", "publishers on") == []  # one commander is the normal case
        second_node = g.node("second_commander")
        second_node.create_publisher(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND, topics.CONTROL_QOS)
        assert g.spin_until(lambda: log.warnings("sim_robot", "publishers on"), 5.0), log.lines("sim_robot")
        g.spin_for(2.5)
        warned = log.warnings("sim_robot", "publishers on")
        assert len(warned) == 1, warned  # once, not every check
        assert "/first_commander" in warned[0] and "/second_commander" in warned[0], warned[0]
        assert topics.JOINT_VELOCITY_COMMAND in warned[0]
        record_property("observed", warned[0])
        assert first is not None
