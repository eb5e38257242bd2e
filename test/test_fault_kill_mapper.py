"""The mapper process is killed (SIGKILL) while the sim runs: the sim halts by its own
command timeout; a restarted mapper resumes cleanly. Mapper in its own process; real DDS."""

from __future__ import annotations

import os
import signal
from functools import partial

import numpy as np
from fault_support import RECORD_QOS, CommandLog, StatusLog, arm_moving, scn_loop, spawn, stamp_s
from mode_switch_support import Joystick
from ros_graph import RosGraph, next_domain_id, stop_process
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from actionmap_teleop.ros import topics
from actionmap_teleop.ros.status import StatusCode

COMMAND_TIMEOUT, PERIOD = 0.2, 0.01  # config/sim_robot.yaml
SLACK = 0.15
STARTUP_S = 90.0  # torch + the model on a busy 2-core machine


def test_sim_halts_when_the_mapper_dies_and_resumes_with_a_new_one(tmp_path, capsys, record_property) -> None:
    domain = next_domain_id()
    loop = scn_loop(tmp_path)
    mapper_cmd = next(spec for spec in loop if spec.name == "mapper").command()  # its own process
    with RosGraph([spec for spec in loop if spec.name != "mapper"], domain_id=domain) as g:
        node = g.node("kill_mapper_test")
        joy = Joystick(node)
        joy.stick(0.0, 1.0)
        states: list[JointState] = []
        node.create_subscription(JointState, topics.JOINT_STATES, states.append, RECORD_QOS)
        cmds = CommandLog(node)
        # When each command was sent: its DDS source timestamp (the mapper's wall clock, the clock
        # the sim ages commands by and stamps its states with; the time this process heard it
        # lags by this process's own delay, up to 100 ms on a loaded machine).
        heard: list[float] = []
        node.create_subscription(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND,
                                 lambda m, info: heard.append(info["source_timestamp"] * 1e-9), RECORD_QOS)
        sim_status = StatusLog(node, "/sim_robot/status")
        mapper_status = StatusLog(node, "/mapper/status")

        moving = partial(arm_moving, states)

        mapper = spawn(mapper_cmd, domain, tmp_path / "mapper1.log")
        try:
            assert g.spin_until(moving, STARTUP_S), (tmp_path / "mapper1.log").read_text()[-3000:]
            g.spin_for(0.3)
            os.kill(mapper.pid, signal.SIGKILL)
            mapper.wait(timeout=5.0)
            g.spin_for(COMMAND_TIMEOUT + 0.6)
            assert np.any(cmds.commands[-1][1]), "the killed mapper had no chance to send a zero"
            assert not np.any(states[-1].velocity[:7]), "the sim kept moving without commands"
            assert sim_status.last() == StatusCode.COMMAND_TIMEOUT
            # Halting latency: from the mapper's last command (as sent, on the same clock as the
            # sim's stamps) to the sim's first zero-velocity state after it.
            last_command = heard[-1]
            halt = next(m for m in states if stamp_s(m) > last_command and not np.any(m.velocity[:7]))
            latency = stamp_s(halt) - last_command
            observed = (f"sim stopped {latency * 1e3:.0f} ms after the last command "
                        f"(command_timeout {COMMAND_TIMEOUT * 1e3:.0f} ms + one period)")
            record_property("observed", observed + "; a restarted mapper resumes (status OK)")
            with capsys.disabled():
                print(f"\n[kill mapper] {observed}")
            assert COMMAND_TIMEOUT - 0.05 < latency <= COMMAND_TIMEOUT + PERIOD + SLACK, latency
            assert all(not np.any(m.velocity[:7]) for m in states if stamp_s(m) >= stamp_s(halt))

            quiet_from = stamp_s(states[-1])
            mapper = spawn(mapper_cmd, domain, tmp_path / "mapper2.log")
            assert g.spin_until(moving, STARTUP_S), (tmp_path / "mapper2.log").read_text()[-3000:]
            assert g.spin_until(lambda: mapper_status.last() == StatusCode.OK, 5.0)
            resumed = [m for m in states if stamp_s(m) > quiet_from]
            assert any(np.any(m.velocity[:7]) for m in resumed)
            assert all(np.all(np.isfinite(c)) for _, c in cmds.commands)
        finally:
            stop_process(mapper)
