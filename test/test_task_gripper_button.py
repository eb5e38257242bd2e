"""gripper_button: one gripper command per press of its button, closing an open gripper and opening a
closed one as the fingers report it (so a robot reset, which opens them, leaves it in step)."""

from rclpy.qos import qos_profile_sensor_data
from ros_graph import RosGraph
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Bool

from actionmap_teleop.nodes.gripper_button import GripperButtonNode
from actionmap_teleop.robot.panda import ARM_JOINTS, FINGER_JOINTS
from actionmap_teleop.ros import topics


def test_presses_toggle_by_the_fingers():
    with RosGraph() as graph:
        graph.add(GripperButtonNode(context=graph.context, overrides={"button": 3}))
        probe = graph.node("button_probe")
        sent: list[bool] = []
        probe.create_subscription(Bool, topics.GRIPPER_COMMAND, lambda m: sent.append(m.data), 10)
        joy = probe.create_publisher(Joy, topics.JOY, 10)
        states = probe.create_publisher(JointState, topics.JOINT_STATES, qos_profile_sensor_data)
        assert graph.spin_until(lambda: joy.get_subscription_count() and states.get_subscription_count(), 5.0)
        graph.spin_for(0.2)

        def fingers(value: float) -> None:
            states.publish(
                JointState(name=list(ARM_JOINTS + FINGER_JOINTS), position=[0.0] * 7 + [value] * 2)
            )
            graph.spin_for(0.05)

        def buttons(*held: int) -> None:
            joy.publish(Joy(axes=[0.0, 0.0], buttons=[int(i in held) for i in range(6)]))
            graph.spin_for(0.05)

        fingers(0.04)
        buttons(3)
        buttons(3)  # still held: no second command
        buttons()
        assert graph.spin_until(lambda: sent == [True], 2.0), sent
        fingers(0.035)  # closed on the cup
        buttons(3)
        buttons()
        assert graph.spin_until(lambda: sent == [True, False], 2.0), sent
        fingers(0.04)  # e.g. a reset opened them
        buttons(1, 2)  # other buttons do nothing
        buttons(3)
        assert graph.spin_until(lambda: sent == [True, False, True], 2.0), sent
        buttons()
        fingers(0.04)  # ... then a reset opens them again: the next press closes, not opens
        buttons(3)
        assert graph.spin_until(lambda: sent == [True, False, True, True], 2.0), sent
