"""sim_robot and mode_switch as separate processes, talking over DDS in their own domain,
driven by Joy from this test process: stick up moves the hand forward."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from mode_switch_support import Hand, Joystick, Recorder
from ros_graph import RosGraph, next_domain_id, stop_process

STARTUP_S = 60.0  # imports (MuJoCo, Pinocchio) and discovery on a busy 2-core machine


def sim_robot_command() -> list[str]:
    script = Path(sys.executable).with_name("sim_robot")
    if script.is_file():
        return [str(script)]
    found = shutil.which("sim_robot")
    if found:
        return [found]
    code = "import sys; from actionmap_teleop.nodes.sim_robot import main; sys.exit(main())"
    return [sys.executable, "-c", code]


def test_stick_up_moves_the_hand_across_processes(tmp_path: Path) -> None:
    domain = next_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    commands = {
        "sim_robot": sim_robot_command(),
        "mode_switch": [sys.executable, "-m", "actionmap_teleop.nodes.mode_switch"],
    }
    procs: dict[str, subprocess.Popen] = {}
    logs = {name: tmp_path / f"{name}.log" for name in commands}

    def output() -> str:
        return "\n".join(f"--- {n} (rc {procs[n].poll()}):\n{logs[n].read_text()[-2000:]}" for n in procs)

    try:
        for name, cmd in commands.items():
            with logs[name].open("w") as log:
                procs[name] = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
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
