"""An `axes` index beyond the axes the joystick reports gets one WARN when the first Joy
arrives, naming the index and the Joy's axis count (not one per message); the action is
zero, as for any Joy too short for the mapping."""

from __future__ import annotations

from fault_support import RosoutLog
from rclpy.qos import QoSProfile
from ros_graph import RosGraph
from sensor_msgs.msg import Joy

from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.nodes.joy_input import JoyInputNode
from actionmap_teleop.ros import topics


def warnings(log: RosoutLog, capfd) -> list[str]:
    """joy_input's "beyond" WARNs, from /rosout or else from the console (stderr of this process).

    In the full suite (two fresh-clone CI runs) /rosout did not carry them, alone it does: rcl's
    rosout publisher is keyed by node name, and earlier tests make (and fail to make) other
    nodes named joy_input in the same process. The console line is the node's own output."""
    on_rosout = log.warnings("joy_input", "beyond")
    if on_rosout:
        return on_rosout
    console = capfd.readouterr().err
    warnings.console += console
    return [line for line in warnings.console.splitlines()
            if "[WARN]" in line and "[joy_input]" in line and "beyond" in line]


warnings.console = ""


def test_axis_index_beyond_the_joystick_warns_once(record_property, capfd):
    with RosGraph() as g:
        probe = g.node("driver")
        log = RosoutLog(probe)
        node = g.add(JoyInputNode(context=g.context, overrides={"axes": [0, 99]}))
        pub = probe.create_publisher(Joy, topics.JOY, JOY_QOS)
        got: list[Joy] = []
        probe.create_subscription(Joy, topics.ACTION, got.append, QoSProfile(depth=100))
        assert g.spin_until(lambda: pub.get_subscription_count() > 0
                            and node.pub.get_subscription_count() > 0)
        g.spin_for(0.3)
        assert warnings(log, capfd) == []  # nothing known about the joystick yet
        for _ in range(20):
            pub.publish(Joy(axes=[0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
            g.spin_for(0.02)
        assert g.spin_until(lambda: len(got) >= 20, 5.0)
        g.spin_until(lambda: warnings(log, capfd), 5.0)
        g.spin_for(0.3)
        beyond = warnings(log, capfd)
        assert len(beyond) == 1, beyond
        assert "axis index 99" in beyond[0] and "8 axes" in beyond[0], beyond[0]
        assert all(list(m.axes) == [0.0, 0.0] for m in got)
        record_property("observed", f"{len(got)} Joy of 8 axes: 1 WARN ({beyond[0][:70]}...), zero actions")
