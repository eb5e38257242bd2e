"""The mode-switching simulated user completes the cup task on the other arms of the profiles.

sim_user -> /joy -> mode_switch -> sim_robot (+ gripper_button, task_monitor, the recorder), all on
the arm of TrialSpec.robot (graph.live_loop's `robot`), one trial with a fixed seed in lockstep, as
test_sim_user_completes_mode_switching.py does for the Panda: the task monitor's outcome decides,
and no motion node may have held a joint-limit or collision status. One arm per test (each ~30 s
on a free 2-core machine; the UR5 by default, see TRIAL_ARMS). The fast tests first:
the plan and the mode-switching policy of each arm use its grip point and home, live_loop puts
every node with a `robot` parameter on the arm, and gripper_button reads the generic fingers.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from rclpy.qos import qos_profile_sensor_data
from ros_graph import RosGraph, next_domain_id
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Bool

from actionmap_teleop.graph import ROBOT_NODES, Interface, JoySource, live_loop
from actionmap_teleop.nodes.gripper_button import GripperButtonNode
from actionmap_teleop.robot.profile import load_profile
from actionmap_teleop.ros import topics
from actionmap_teleop.sim.scene import load_scene_for
from actionmap_teleop.sim_user.plan import Target, cup_task_plan, grip_kinematics
from actionmap_teleop.sim_user.policies import ModeSwitchingPolicy
from actionmap_teleop.study.simulated import TrialSpec, run_trial

ARMS = ("ur5", "ur10", "xarm7")

SAFETY_CODES = ("JOINT_LIMIT", "COLLISION_REFUSED")
# A lockstep trial's wall time grows with the machine's load: 92 s for the UR5 beside a test
# suite on 2 cores, over 300 s (the suite's default timeout) with two more trials beside it.
TIMEOUT_S = 900


@pytest.mark.parametrize("robot", ARMS)
def test_plan_and_mode_policy_use_the_arms_grip_point(robot):
    profile = load_profile(robot)
    scene = load_scene_for(profile)
    plan = cup_task_plan(scene, profile=profile)
    home = profile.home_pose()
    p, r = grip_kinematics(profile).forward(home)
    assert [t.name for t in plan][:2] == ["pre_grasp", "grasp"]
    np.testing.assert_allclose(plan[0].rotation, r)  # the grip point's orientation at home: down
    cup = scene.object("cup")
    np.testing.assert_allclose(plan[1].position[:2], cup.position[:2])  # placed for the arm (xarm7: 0.9)
    policy = ModeSwitchingPolicy(profile=profile)
    np.testing.assert_allclose(policy.error(home, Target("home", p, r, 0.01, 0.1, 10.0)), 0.0, atol=1e-9)


def test_live_loop_puts_every_robot_node_on_the_arm():
    specs = live_loop(Interface("mode_switching"), JoySource("sim_user"), gripper=True, task_monitor=True,
                      robot="ur5")
    robots = {s.name: s.overrides.get("robot") for s in specs}
    assert {n: r for n, r in robots.items() if n in ROBOT_NODES} == {
        "sim_robot": "ur5", "mode_switch": "ur5", "gripper_button": "ur5", "sim_user": "ur5"}
    assert robots["task_monitor"] is None
    panda = live_loop(Interface("scn"), JoySource("sim_user"), gripper=True)
    assert all("robot" not in s.overrides for s in panda)  # the Panda's graph is as it always was


def test_gripper_button_reads_the_generic_fingers():
    with RosGraph() as graph:
        graph.add(GripperButtonNode(context=graph.context, overrides={"robot": "ur5"}))
        probe = graph.node("button_probe")
        sent: list[bool] = []
        probe.create_subscription(Bool, topics.GRIPPER_COMMAND, lambda m: sent.append(m.data), 10)
        joy = probe.create_publisher(Joy, topics.JOY, 10)
        states = probe.create_publisher(JointState, topics.JOINT_STATES, qos_profile_sensor_data)
        assert graph.spin_until(lambda: joy.get_subscription_count() and states.get_subscription_count(), 5.0)
        graph.spin_for(0.2)
        names = [*load_profile("ur5").arm_joints, "ur5_finger_joint1", "ur5_finger_joint2"]

        def press(fingers: float) -> None:
            states.publish(JointState(name=names, position=[0.0] * 6 + [fingers] * 2))
            graph.spin_for(0.05)
            for held in (1, 0):
                joy.publish(Joy(axes=[0.0, 0.0], buttons=[held]))
                graph.spin_for(0.05)

        press(0.04)  # open: close
        press(0.035)  # closed on the cup: open
        assert graph.spin_until(lambda: sent == [True, False], 2.0), sent


def _safety_tally(status: dict) -> dict[str, dict]:
    """{node: {code: {"s", "n"}}} of the safety codes any node held."""
    return {node: {code: v for code, v in codes.items() if code in SAFETY_CODES}
            for node, codes in status.items() if any(code in SAFETY_CODES for code in codes)}


# Every seed of 0-2 on every arm (and the Panda) pours 90 % into the container and spills none
# since the user lines the cup up before it tips it (it used to tip first and pour 70-75 %).
SEEDS = {"ur5": 0, "ur10": 1, "xarm7": 0}
# The whole trial runs on the UR5 only (xArm7: test_sim_user_completes_scn_any_arm.py; the UR10's
# bundled recording: test_teleop_arm_demo.py). `ARMS=ur5,ur10,xarm7` runs all three, for a change
# to the mode-switching user or to an arm's profile.
TRIAL_ARMS = os.environ.get("ARMS", "ur5").split(",")


def _completes(robot: str, tmp_path) -> None:
    start = time.monotonic()
    record = run_trial(TrialSpec("mode_switching", seed=SEEDS[robot], time_limit=60.0,
                                 domain_id=next_domain_id(), lockstep=True, robot=robot),
                       tmp_path / "bag")
    wall = time.monotonic() - start
    log = record.progress.get("log")
    outcome = record.outcome
    done = log[-1][0] if log else float("nan")  # the user's clock is the sim's in lockstep
    print(f"{robot}: mode switching {outcome and outcome['outcome']}, user done at {done:.1f} s of sim time, "
          f"{wall:.1f} s wall (ended by {record.ended_by}); user log {log}")
    assert outcome is not None, f"no outcome; user log {log}"
    assert outcome["subtasks"] == {"picked": True, "poured": True, "in_bin": True}, (outcome, log)
    assert outcome["outcome"] == "full", (outcome, log)
    assert _safety_tally(record.status) == {}, record.status
    assert record.progress["gripper_presses"] == 2, log
    assert record.messages > 0 and (tmp_path / "bag" / "metadata.yaml").exists()


@pytest.mark.timeout(TIMEOUT_S)
@pytest.mark.parametrize("robot", TRIAL_ARMS)
def test_mode_switching_user_completes_the_task_on(robot, tmp_path):
    _completes(robot, tmp_path)
