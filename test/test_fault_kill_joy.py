"""The joy source is killed (SIGKILL) mid-motion: the robot's joint velocity is zero within
input_timeout + one period of the last input; restarted, motion resumes only after a
fresh command, never from the old one. The source is its own process; real DDS."""

from __future__ import annotations

import os
import signal
from functools import partial

import numpy as np
from fault_support import RECORD_QOS, arm_moving, halt_after, scn_loop, spawn, stamp_s
from ros_graph import RosGraph, next_domain_id, stop_process
from sensor_msgs.msg import JointState, Joy

from actionmap_teleop.ros import topics

INPUT_TIMEOUT, PERIOD = 0.2, 0.01  # config/mapper.yaml; the mapper's and the sim's period
SLACK = 0.15  # DDS + executor latency on a loaded 2-core machine (the sim tick, the mapper tick)
STARTUP_S = 60.0


def test_killed_joy_source_halts_and_never_resumes_from_old_input(tmp_path, capsys, record_property) -> None:
    domain = next_domain_id()
    with RosGraph(scn_loop(tmp_path), domain_id=domain) as g:
        node = g.node("kill_joy_test")
        states: list[JointState] = []
        actions: list[Joy] = []
        node.create_subscription(JointState, topics.JOINT_STATES, states.append, RECORD_QOS)
        node.create_subscription(Joy, topics.ACTION, actions.append, RECORD_QOS)

        moving = partial(arm_moving, states)

        source = spawn(["joy", "--rate", "50"], domain, tmp_path / "joy1.log")
        try:
            assert g.spin_until(moving, STARTUP_S), (tmp_path / "joy1.log").read_text()
            g.spin_for(0.3)
            os.kill(source.pid, signal.SIGKILL)
            source.wait(timeout=5.0)
            kill_time = node.get_clock().now().nanoseconds * 1e-9
            g.spin_for(INPUT_TIMEOUT + 0.8)
            last_input = stamp_s(actions[-1])
            halt = halt_after(states, last_input)
            assert halt, "the arm never stopped"
            latency, _ = halt
            observed = (f"halted {latency * 1e3:.0f} ms after the last input "
                        f"({(last_input + latency - kill_time) * 1e3:.0f} ms after SIGKILL); "
                        f"bound {(INPUT_TIMEOUT + PERIOD) * 1e3:.0f} ms + {SLACK * 1e3:.0f} ms slack")
            record_property("observed", observed + "; a restarted source moves it only with fresh input")
            with capsys.disabled():
                print(f"\n[kill joy] {observed}")
            assert latency <= INPUT_TIMEOUT + PERIOD + SLACK, f"halted {latency:.3f} s after the last input"

            # Dead source: nothing moves, however long (the held action only gets older).
            quiet_from = stamp_s(states[-1])
            g.spin_for(1.0)
            assert all(not np.any(m.velocity[:7]) for m in states if stamp_s(m) > quiet_from)

            old_actions = len(actions)
            source = spawn(["joy", "--rate", "50"], domain, tmp_path / "joy2.log")
            assert g.spin_until(moving, STARTUP_S), (tmp_path / "joy2.log").read_text()
            fresh = actions[old_actions:]
            assert fresh and fresh[0].header.frame_id == f"pid{source.pid}"
            first_moving = next(m for m in states if stamp_s(m) > quiet_from and np.any(m.velocity[:7]))
            assert stamp_s(first_moving) >= stamp_s(fresh[0]), "moved before the new source sent anything"
        finally:
            stop_process(source)
