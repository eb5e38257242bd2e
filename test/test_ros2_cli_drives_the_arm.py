"""The README's ROS-native path through the real `ros2` CLI: colcon build, `ros2 pkg executables`,
`ros2 run` of sim_robot, joy_input and mapper (and mode_switch), `ros2 topic pub /joy` moves the
arm (stamped now, and unstamped with one warning) and stopping halts it, `ros2 topic echo` reads a
control stream without losses, `ros2 service call /reset`, `ros2 param list/get/describe`, a clean
Ctrl-C exit; a renamed, namespaced, remapped node with a params file; a bad parameter's one FATAL line.
Skipped, with the reason, where the ros2 CLI is not installed."""

from __future__ import annotations

import re
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from ros2_cli import STARTUP_S, Workspace, executables, interrupt, require_cli, wait_for_log
from ros_graph import RosGraph, next_domain_id
from sensor_msgs.msg import JointState

from actionmap_teleop.robot.panda import READY_POSE
from actionmap_teleop.ros import topics

JOY_UP_NOW = '{header: {stamp: now}, axes: [0.0, 0.5]}'


@pytest.fixture(scope="module")
def ws(tmp_path_factory) -> Workspace:
    require_cli()
    return Workspace(tmp_path_factory.mktemp("ws"), next_domain_id())


class Arm:
    """The test's own view of the arm: the latest /joint_states."""

    def __init__(self, graph: RosGraph) -> None:
        self.states: list[JointState] = []
        graph.node("cli_test").create_subscription(JointState, topics.JOINT_STATES, self.states.append, 10)

    def q(self) -> np.ndarray | None:
        return np.array(self.states[-1].position[:7]) if self.states else None

    def moving(self) -> bool:
        return bool(self.states) and bool(np.any(np.abs(self.states[-1].velocity[:7]) > 1e-6))


def test_ros2_pkg_executables_lists_every_executable(ws: Workspace) -> None:
    out = ws.run("ros2 pkg executables actionmap_teleop")
    assert out.returncode == 0, out.stderr
    listed = {line.split()[1] for line in out.stdout.splitlines() if line.startswith("actionmap_teleop ")}
    assert listed == set(executables())


def test_ros2_run_topic_pub_service_call_and_params(ws: Workspace, tmp_path: Path) -> None:
    logs = {name: tmp_path / f"{name}.log" for name in ("sim_robot", "joy_input", "mapper")}
    procs = {name: ws.start(f"ros2 run actionmap_teleop {name}", log) for name, log in logs.items()}

    def output() -> str:
        return "\n".join(f"--- {n} (rc {p.poll()}):\n{logs[n].read_text()[-1500:]}" for n, p in procs.items())

    try:
        with RosGraph(domain_id=ws.domain) as g:
            arm = Arm(g)
            up = g.spin_until(lambda: arm.q() is not None and "trusted by" in logs["mapper"].read_text(),
                              STARTUP_S)
            assert up, "the nodes did not come up\n" + output()
            np.testing.assert_allclose(arm.q(), READY_POSE, atol=1e-6)

            # `ros2 topic pub` with a stamp of now, 20 Hz for 2 s: the arm moves, then halts.
            pub = ws.start(f"ros2 topic pub -r 20 -t 40 /joy sensor_msgs/msg/Joy '{JOY_UP_NOW}'",
                           tmp_path / "pub.log")
            assert g.spin_until(arm.moving, 30.0), "ros2 topic pub did not move the arm\n" + output()
            moved_from = arm.q()
            assert pub.wait(timeout=30.0) == 0, (tmp_path / "pub.log").read_text()
            assert g.spin_until(lambda: not arm.moving(), 5.0), "the arm kept moving after the input stopped"
            assert np.linalg.norm(arm.q() - READY_POSE) > 1e-3 and np.linalg.norm(arm.q() - moved_from) > 0

            # `ros2 topic echo` of a control stream reads it without "A message was lost".
            echo = ws.start("ros2 topic echo --no-daemon --spin-time 3 /joint_states "
                            "sensor_msgs/msg/JointState", tmp_path / "echo.log")
            g.spin_until(lambda: (tmp_path / "echo.log").read_text().count("header:") > 100, 20.0)
            interrupt(echo)
            echoed = (tmp_path / "echo.log").read_text()
            assert echoed.count("header:") > 50 and "lost" not in echoed, echoed[-1500:]

            # Without `stamp: now` (stamp 0): the arm moves all the same, joy_input warns once.
            pub = ws.start("ros2 topic pub -r 20 -t 30 /joy sensor_msgs/msg/Joy '{axes: [0.0, -0.5]}'",
                           tmp_path / "pub0.log")
            before = arm.q()
            moved = g.spin_until(arm.moving, 30.0)
            assert moved, "an unstamped ros2 topic pub did not move the arm\n" + output()
            assert pub.wait(timeout=30.0) == 0
            assert g.spin_until(lambda: not arm.moving(), 5.0)
            assert np.linalg.norm(arm.q() - before) > 1e-3
            assert logs["joy_input"].read_text().count("not stamped (stamp 0)") == 1, output()

            reset = ws.run("ros2 service call /reset std_srvs/srv/Trigger")
            assert reset.returncode == 0 and "success=True" in reset.stdout, reset.stdout + reset.stderr
            assert g.spin_until(lambda: np.linalg.norm(arm.q() - READY_POSE) < 1e-6, 5.0)

        with ThreadPoolExecutor(3) as pool:  # three terminals at once: each call is mostly start-up
            listed, got, described = pool.map(lambda args: ws.param(*args), [
                ("list", "/mapper"), ("get", "/mapper", "input_timeout"),
                ("describe", "/mapper", "speed_scale")])
        assert listed.returncode == 0, listed.stderr
        for name in ("speed_scale", "input_timeout", "rate_hz", "model", "default_model"):
            assert re.search(rf"^\s+{name}$", listed.stdout, re.M), f"{name} not listed:\n{listed.stdout}"
        assert got.returncode == 0 and "0.2" in got.stdout, got.stdout + got.stderr
        assert described.returncode == 0 and "Min value" in described.stdout, described.stdout
    finally:
        codes = {name: interrupt(proc) for name, proc in procs.items()}
    assert codes == dict.fromkeys(procs, 0), output()
    for name, log in logs.items():
        assert "Traceback" not in log.read_text(), f"{name} printed a traceback on Ctrl-C:\n{output()}"


def test_ros2_run_mode_switch_moves_the_hand(ws: Workspace, tmp_path: Path) -> None:
    logs = {name: tmp_path / f"{name}.log" for name in ("sim_robot", "mode_switch")}
    procs = {name: ws.start(f"ros2 run actionmap_teleop {name}", log) for name, log in logs.items()}
    try:
        with RosGraph(domain_id=ws.domain) as g:
            arm = Arm(g)
            assert g.spin_until(lambda: arm.q() is not None, STARTUP_S), logs["sim_robot"].read_text()
            time.sleep(2.0)  # mode_switch imports Pinocchio
            pub = ws.start(f"ros2 topic pub -r 20 -t 60 /joy sensor_msgs/msg/Joy '{JOY_UP_NOW}'",
                           tmp_path / "pub.log")
            moved = g.spin_until(lambda: np.linalg.norm(arm.q() - READY_POSE) > 1e-2, 40.0)
            assert moved, "\n".join(log.read_text()[-1500:] for log in logs.values())
            interrupt(pub)
    finally:
        codes = {name: interrupt(proc) for name, proc in procs.items()}
    assert codes == dict.fromkeys(procs, 0), {n: logs[n].read_text()[-1500:] for n in logs}


def test_ros2_run_renamed_namespaced_remapped_with_a_params_file(ws: Workspace, tmp_path: Path) -> None:
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    speed_scale: 0.5\n")
    log = tmp_path / "mapper.log"
    proc = ws.start("ros2 run actionmap_teleop mapper --ros-args -r __node:=mapper2 -r __ns:=/arm "
                    f"-r action:=/stick --params-file {params}", log)
    try:
        assert wait_for_log(log, "loaded SCN map", STARTUP_S, proc), log.read_text()
        # The namespace moves the relative names; the remapped one goes where the rule says.
        assert "/stick + /arm/joint_states -> /arm/forward_velocity_controller/commands" in log.read_text()
        got = ws.param("get", "/arm/mapper2", "speed_scale")
        assert got.returncode == 0 and "0.5" in got.stdout, got.stdout + got.stderr
    finally:
        code = interrupt(proc)
    assert code == 0, log.read_text()


def test_ros2_run_with_a_bad_parameter_gives_one_fatal_line(ws: Workspace) -> None:
    out = ws.run("ros2 run actionmap_teleop mapper --ros-args -p speed_scale:=7.0", timeout=STARTUP_S)
    text = out.stdout + out.stderr
    assert out.returncode != 0, text
    fatal = [line for line in text.splitlines() if "[FATAL]" in line]
    assert len(fatal) == 1, text
    assert "[mapper]" in fatal[0] and "speed_scale" in fatal[0] and "7.0" in fatal[0], text
    assert "Traceback" not in text, text
