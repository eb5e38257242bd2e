"""mapper, mode_switch and sim_robot publish `~/status` (diagnostic_msgs/DiagnosticStatus,
"CODE: reason") every period; each fault shows its own code."""

from __future__ import annotations

import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from fault_support import CommandLog, Feeder, StatusLog, mapper_overrides
from mode_switch_support import Joystick
from ros_graph import RosGraph
from sim_probe import SimProbe

from actionmap_teleop.nodes.mapper import MapperNode
from actionmap_teleop.nodes.mode_switch import ModeSwitchNode
from actionmap_teleop.robot.panda import PandaKinematics
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.status import StatusCode, status_message

C = StatusCode


def wait_code(g: RosGraph, log: StatusLog, code: StatusCode, timeout: float = 3.0) -> str:
    assert g.spin_until(lambda: log.last() == code, timeout), f"no {code.name}; last codes {log.codes()[-5:]}"
    return log.entries[-1][2]


def test_mapper_reports_every_halt_reason(tmp_path) -> None:
    with RosGraph() as g:
        g.add(MapperNode(context=g.context, overrides=mapper_overrides(tmp_path)))
        node = g.node("status_test")
        log, cmds, feed = StatusLog(node, "/mapper/status"), CommandLog(node), Feeder(node)
        wait_code(g, log, C.OK)
        t0 = time.monotonic()
        g.spin_for(1.0)
        rate = len(log.codes(t0)) / 1.0
        assert rate > 30, f"status at {rate:.0f} Hz, the mapper runs at 100 Hz"

        msg: DiagnosticStatus = log.messages[-1]
        assert msg.name == "/mapper" and msg.level == DiagnosticStatus.OK and msg.message.startswith("OK: ")
        values = {kv.key: kv.value for kv in msg.values}
        assert values["halted"] == "false"
        # The control loop's own count of its cycles rides along (ros/realtime.py).
        assert int(values["cycles"]) >= 100 and 0 <= int(values["late_cycles"]) <= int(values["cycles"])

        feed.send_action = False
        assert "old" in wait_code(g, log, C.STALE_INPUT)
        assert log.messages[-1].level == DiagnosticStatus.STALE
        feed.send_action = True
        wait_code(g, log, C.OK)
        feed.buttons = [0]
        wait_code(g, log, C.DEADMAN_RELEASED)
        feed.buttons = [1]
        feed.axes = [math.nan, 0.0]
        wait_code(g, log, C.NONFINITE_INPUT)
        feed.axes = [0.0, 1.0, 0.0]
        assert "3 axes" in wait_code(g, log, C.INVALID_INPUT)
        feed.axes = [0.0, 1.0]
        wait_code(g, log, C.OK)
        feed.position[2] = math.inf
        assert "panda_joint3" in wait_code(g, log, C.NONFINITE_INPUT)
        feed.position[2] = 0.0
        feed.names[4] = "elbow"
        assert "panda_joint5" in wait_code(g, log, C.INVALID_INPUT)
        feed.names[4] = "panda_joint5"
        wait_code(g, log, C.OK)
        feed.send_state = False
        wait_code(g, log, C.STALE_STATE)
        feed.send_state = True
        wait_code(g, log, C.OK)

        # The sim's COLLISION_REFUSED is relayed while the mapper commands motion.
        robot = node.create_publisher(DiagnosticStatus, topics.ROBOT_STATUS, topics.STATUS_QOS)
        refused = status_message("/sim_robot", C.COLLISION_REFUSED, "panda_hand touches table", False)
        end = time.monotonic() + 3.0
        while log.last() != C.COLLISION_REFUSED and time.monotonic() < end:
            robot.publish(refused)
            g.spin_for(0.02)
        assert "panda_hand touches table" in log.entries[-1][2]
        assert all(np.all(np.isfinite(c)) for _, c in cmds.commands)


def test_mode_switch_reports_deadman_singularity_and_stale_input() -> None:
    from test_mode_switch_bad_input import Arm

    with RosGraph() as g:
        g.add(ModeSwitchNode(context=g.context, overrides={"enable_button": 11}))
        node = g.node("status_test")
        log, joy, arm = StatusLog(node, "/mode_switch/status"), Joystick(node), Arm(node)
        joy.stick(0.0, 1.0)
        wait_code(g, log, C.DEADMAN_RELEASED)
        joy.buttons[11] = 1
        assert "mode xy" in wait_code(g, log, C.OK)
        kin = PandaKinematics()
        singular = [0.0, 0.0, 0.0, -0.3, 0.0, 0.3, 0.785]  # arm almost straight up
        assert kin.manipulability(np.array(singular)) < 0.02
        arm.position = singular
        assert "manipulability" in wait_code(g, log, C.SINGULARITY_SLOWDOWN)
        joy.axes[1] = math.nan
        wait_code(g, log, C.NONFINITE_INPUT)
        joy.axes[1] = 1.0
        wait_code(g, log, C.SINGULARITY_SLOWDOWN)
        joy.active = False
        wait_code(g, log, C.STALE_INPUT)


def test_mode_switch_reports_resetting_until_the_stick_is_centred() -> None:
    from mode_switch_support import press, sim_teleop

    with sim_teleop() as (g, node, joy, rec):
        log = StatusLog(g.node("status_test"), "/mode_switch/status")
        joy.stick(0.0, 1.0)
        wait_code(g, log, C.OK)
        press(g, joy, 6)  # reset button, stick still deflected
        wait_code(g, log, C.RESETTING)
        g.spin_for(0.3)
        assert log.last() == C.RESETTING, "moved again before the stick was centred"
        joy.stick(0.0, 0.0)
        wait_code(g, log, C.OK)


def test_sim_reports_timeout_rejection_joint_limit_and_ok() -> None:
    with RosGraph() as g:
        probe = SimProbe(g)
        log = StatusLog(probe.node, "/sim_robot/status")
        assert "holding" in wait_code(g, log, C.COMMAND_TIMEOUT)
        probe.stream([0.1, 0, 0, 0, 0, 0, 0], 0.2)
        assert log.last() == C.OK
        probe.stream([0.1, math.nan, 0, 0, 0, 0, 0], 0.2)
        assert "panda_joint2" in log.reason_of(C.NONFINITE_INPUT)
        probe.stream([0.1, 0, 0], 0.2)
        assert log.reason_of(C.INVALID_INPUT)
        probe.stream([0, 0, 0, 0, 0, 0, 2.5], 1.5)  # the wrist turns to its bound (2.8973 rad)
        assert "panda_joint7" in log.reason_of(C.JOINT_LIMIT)
        assert log.last() == C.JOINT_LIMIT
        probe.stream([0, 0, 0, 0, 0, 0, 20.0], 0.1)  # over the velocity limit, away from the bound
        probe.stream([0, 0, 0, 0, 0, 0, -20.0], 0.1)
        assert log.reason_of(C.VELOCITY_SCALED)
        g.spin_for(0.4)
        assert log.last() == C.COMMAND_TIMEOUT
