"""Over DDS: sim_robot + gripper_button + task_monitor. A joystick press grasps the cup, lifting it
is a cup_picked event, mode changes and a robot reset are counted, end_trial publishes the outcome
and reset_trial starts the next trial."""

import json

import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_graph import RosGraph
from sensor_msgs.msg import Joy
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from actionmap_teleop.nodes.gripper_button import GripperButtonNode
from actionmap_teleop.nodes.sim_robot import SimRobotNode
from actionmap_teleop.nodes.task_monitor import TaskMonitorNode
from actionmap_teleop.robot.panda import READY_POSE, PandaKinematics
from actionmap_teleop.ros import topics
from actionmap_teleop.sim.scene import load_scene

RECORD = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def test_grasp_reset_and_mode_events_flow_to_the_outcome():
    kin = PandaKinematics()
    cup = load_scene().object("cup")
    _, down = kin.forward(READY_POSE)
    q_grasp, err = kin.ik(np.array(cup.position) + [0, 0, 0.1034 + 0.03], down, READY_POSE)
    assert err < 1e-5
    with RosGraph() as graph:
        graph.add(SimRobotNode(context=graph.context, overrides={"home_pose": q_grasp.tolist()}))
        graph.add(GripperButtonNode(context=graph.context))
        graph.add(TaskMonitorNode(context=graph.context, overrides={"start_grace": 0.0}))
        probe = graph.node("task_probe")
        events, outcomes, states = [], [], []
        probe.create_subscription(String, "/task/events", lambda m: events.append(json.loads(m.data)), RECORD)
        probe.create_subscription(
            String, "/task/outcome", lambda m: outcomes.append(json.loads(m.data)), LATCHED
        )
        probe.create_subscription(String, "/cup_state", lambda m: states.append(json.loads(m.data)), RECORD)
        joy = probe.create_publisher(Joy, topics.JOY, 10)
        command = probe.create_publisher(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND, topics.CONTROL_QOS)
        mode = probe.create_publisher(String, topics.MODE, LATCHED)
        reset = probe.create_client(Trigger, topics.RESET_SERVICE)
        end = probe.create_client(Trigger, "/task/end_trial")
        new_trial = probe.create_client(Trigger, "/task_monitor/reset_trial")
        assert graph.spin_until(
            lambda: (
                joy.get_subscription_count() > 0
                and command.get_subscription_count() > 0
                and mode.get_subscription_count() > 0
                and end.service_is_ready()
                and new_trial.service_is_ready()
                and reset.service_is_ready()
                and len(states) > 2
            ),
            timeout=10.0,
        ), "the graph did not connect"
        assert states[-1]["location"] == "blue_box" and not states[-1]["held"]

        for pressed in (1, 0):  # one press of the trigger: close
            joy.publish(Joy(axes=[0.0, 0.0], buttons=[pressed] + [0] * 11))
            graph.spin_for(0.05)
        assert graph.spin_until(lambda: states[-1]["held"], timeout=3.0), "the cup was not grasped"
        for _ in range(40):  # lift at 0.2 m/s, closed loop on the sim's joint state
            q = np.array(graph.nodes[0].sim.q)
            command.publish(
                Float64MultiArray(data=(np.linalg.pinv(kin.jacobian(q)) @ [0, 0, 0.2, 0, 0, 0]).tolist())
            )
            graph.spin_for(0.01)
        assert graph.spin_until(lambda: any(e["event"] == "cup_picked" for e in events), timeout=3.0)

        mode.publish(String(data="xy"))
        graph.spin_for(0.1)
        mode.publish(String(data="xz"))
        assert graph.spin_until(lambda: any(e["event"] == "mode_switch" for e in events), timeout=3.0)
        assert graph.call(reset).success
        assert graph.spin_until(lambda: any(e["event"] == "reset" for e in events), timeout=3.0)
        assert not states[-1]["held"] and states[-1]["location"] == "blue_box"

        response = graph.call(end)
        assert graph.spin_until(lambda: outcomes, timeout=3.0), "no outcome published"
        outcome = outcomes[-1]
        assert response.success and json.loads(response.message) == outcome
        # The reset put the cup back: the attempt after it picked nothing.
        assert outcome["outcome"] == "failure" and outcome["resets"] == 1 and outcome["mode_switches"] == 1
        assert outcome["subtasks"] == {"picked": False, "poured": False, "in_bin": False}
        assert outcome["reason"] == "end_trial"

        assert graph.call(new_trial).success
        assert graph.spin_until(
            lambda: any(e["event"] == "trial_started" and e["trial"] == 2 for e in events), timeout=3.0
        )
    names = [e["event"] for e in events]
    assert (
        names.index("cup_picked")
        < names.index("mode_switch")
        < names.index("reset")
        < names.index("trial_ended")
    )
    assert [e["count"] for e in events if e["event"] == "reset"] == [1]
