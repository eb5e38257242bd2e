"""sim_robot and mode_switch as separate processes, talking over DDS in their own domain,
driven by Joy from this test process: stick up moves the hand forward."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from mode_switch_support import Hand, Joystick, Recorder
from ros_graph import RosGraph, next_domain_id, stop_process

from actionmap_teleop.graph import Interface, JoySource, live_loop, start_processes

STARTUP_S = 60.0  # imports (MuJoCo, Pinocchio) and discovery on a busy 2-core machine


def test_stick_up_moves_the_hand_across_processes(tmp_path: Path) -> None:
    domain = next_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    specs = live_loop(Interface("mode_switching"), JoySource("none"))  # sim_robot, mode_switch
    procs: dict[str, subprocess.Popen] = {}
    logs = {spec.name: tmp_path / f"{spec.name}.log" for spec in specs}

    def output() -> str:
        return "\n".join(f"--- {n} (rc {procs[n].poll()}):\n{logs[n].read_text()[-2000:]}" for n in procs)

    try:
        procs.update(start_processes(specs, env, {name: path.open("w") for name, path in logs.items()}))
        with RosGraph(domain_id=domain) as g:
            test = g.node("mode_switch_process_test")
            joy, rec = Joystick(test), Recorder(test)
            alive = lambda: all(p.poll() is None for p in procs.values())  # noqa: E731
            up = g.spin_until(lambda: not alive() or (rec.arm_q() is not None and bool(rec.modes)), STARTUP_S)
            assert up and alive(), "the nodes did not come up\n" + output()
            assert rec.modes[-1] == "xy"

            hand = Hand(rec)
            start = hand.pose()
            joy.stick(0.0, 1.0)
            moved = g.spin_until(lambda: hand.motion_from(start)[0] > 0.03, timeout=20.0)
            assert moved, f"hand moved {hand.motion_from(start)}\n" + output()
            assert any(any(c) for _, c in rec.commands), "no non-zero command seen on the topic"
            motion = hand.motion_from(start)
            assert abs(motion[1]) < 5e-3 and abs(motion[2]) < 5e-3, motion
    finally:
        for proc in procs.values():
            stop_process(proc)
    assert all(p.returncode is not None for p in procs.values())
