"""The sim_user node ignores bad observations (NaN joints, broken cup state) and never publishes NaN."""

from __future__ import annotations

import math

from ros_graph import RosGraph
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import String

from actionmap_teleop.nodes.sim_user import SimUserNode
from actionmap_teleop.robot.panda import ARM_JOINTS, FINGER_JOINTS, READY_POSE
from actionmap_teleop.ros import topics


def test_bad_observations_are_ignored():
    with RosGraph() as g:
        user = g.add(SimUserNode(context=g.context, overrides={"strategy": "mode_switching"}))
        probe = g.node("probe")
        joys: list[Joy] = []
        probe.create_subscription(Joy, "/joy", joys.append, topics.JOY_QOS)
        states = probe.create_publisher(JointState, "/joint_states", topics.CONTROL_QOS)
        cup = probe.create_publisher(String, "/cup_state", topics.STATUS_QOS)
        mode = probe.create_publisher(String, "/mode_switch/mode", topics.MODE_QOS)
        mode.publish(String(data="xy"))

        def publish(q):
            msg = JointState(name=list(ARM_JOINTS + FINGER_JOINTS), position=[*q, 0.04, 0.04])
            msg.header.stamp = probe.get_clock().now().to_msg()
            states.publish(msg)

        g.spin_until(lambda: len(joys) > 5, 5.0)
        for _ in range(30):  # only bad input: NaN joints, a broken cup state
            publish([math.nan] * 7)
            cup.publish(String(data='{"t": "soon"}'))
            g.spin_for(0.02)
        assert user.user.seen.q is None and user.user.seen.cup is None
        assert joys and all(a == 0.0 for j in joys for a in j.axes)  # nothing seen: stick centred
        for _ in range(40):  # good joints: the user acts (the plan's first target is away from home)
            publish(READY_POSE)
            g.spin_for(0.02)
        assert user.user.seen.q is not None and user.user.stats.decisions > 0
        assert all(math.isfinite(a) and -1.0 <= a <= 1.0 for j in joys for a in j.axes)
        assert any(a != 0.0 for j in joys[-10:] for a in j.axes)
