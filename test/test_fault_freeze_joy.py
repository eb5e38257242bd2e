"""The joy source freezes (SIGSTOP: alive to DDS, silent) mid-motion: the arm stops within
input_timeout + one period of the last input, stays still however long the freeze lasts,
and after SIGCONT moves again only on input sent after the freeze. Real processes and DDS."""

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
SLACK = 0.15  # DDS + executor latency on a loaded 2-core machine
FREEZE_S = 1.5
STARTUP_S = 60.0


def test_frozen_joy_source_halts_and_resumes_only_on_fresh_input(tmp_path, capsys, record_property) -> None:
    domain = next_domain_id()
    with RosGraph(scn_loop(tmp_path), domain_id=domain) as g:
        node = g.node("freeze_joy_test")
        states: list[JointState] = []
        actions: list[Joy] = []
        node.create_subscription(JointState, topics.JOINT_STATES, states.append, RECORD_QOS)
        node.create_subscription(Joy, topics.ACTION, actions.append, RECORD_QOS)

        moving = partial(arm_moving, states)

        source = spawn(["joy", "--rate", "50"], domain, tmp_path / "joy.log")
        try:
            assert g.spin_until(moving, STARTUP_S), (tmp_path / "joy.log").read_text()
            g.spin_for(0.3)
            os.kill(source.pid, signal.SIGSTOP)
            stop_time = node.get_clock().now().nanoseconds * 1e-9
            g.spin_for(FREEZE_S)
            assert source.poll() is None  # frozen, not dead
            last_input = stamp_s(actions[-1])
            halt = halt_after(states, last_input)
            assert halt, "the arm never stopped, or moved again while frozen"
            latency, frozen_states = halt
            old_actions = len(actions)
            os.kill(source.pid, signal.SIGCONT)
            assert g.spin_until(moving, 10.0), "did not resume after SIGCONT"
            # Actions after SIGCONT from input sampled after the freeze (a sample queued before
            # it may still arrive: it is old by then, and must not move the arm).
            fresh = [m for m in actions[old_actions:] if stamp_s(m) > stop_time]
            resumed = stop_time + FREEZE_S
            first_moving = next(m for m in states if stamp_s(m) > resumed and np.any(m.velocity[:7]))
            observed = (f"halted {latency * 1e3:.0f} ms after the last input (bound "
                        f"{(INPUT_TIMEOUT + PERIOD) * 1e3:.0f} + {SLACK * 1e3:.0f} ms), {frozen_states} "
                        f"still states over the {FREEZE_S:g} s freeze, resumed on fresh input after SIGCONT")
            record_property("observed", observed)
            with capsys.disabled():
                print(f"\n[freeze joy] {observed}")
            assert latency <= INPUT_TIMEOUT + PERIOD + SLACK, f"halted {latency:.3f} s after the last input"
            assert fresh, "no fresh input after SIGCONT"
            assert stamp_s(first_moving) >= stamp_s(fresh[0]), "moved before fresh input arrived"
        finally:
            if source.poll() is None:
                os.kill(source.pid, signal.SIGCONT)
            stop_process(source)
