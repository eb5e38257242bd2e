"""mapper and sim_robot, as colcon installs them, stopped by Ctrl-C (`ros2 run`), a double Ctrl-C or
`kill` (SIGTERM) of the node's process: exit code 0 and no traceback. Skipped, with the reason, where
the ros2 CLI is not installed.

A double Ctrl-C and SIGTERM go to the node's own executable (install/<pkg>/lib/<pkg>/<node>, what
`ros2 run` starts): `ros2 run` itself answers a second Ctrl-C with exit 254 ("[ros2run]: Interrupt")
and does not handle SIGTERM, which is the CLI's behaviour, not the node's."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
from ros2_cli import STARTUP_S, Workspace, interrupt, require_cli, wait_for_log
from ros_graph import next_domain_id

READY = {"mapper": "trusted by", "sim_robot": "sim_robot"}  # a line each logs once it runs


@pytest.fixture(scope="module")
def ws(tmp_path_factory) -> Workspace:
    require_cli()
    return Workspace(tmp_path_factory.mktemp("ws"), next_domain_id())


@pytest.mark.parametrize("node", ["mapper", "sim_robot"])
@pytest.mark.parametrize("how", ["sigint", "double-sigint", "sigterm"])
def test_stops_with_exit_0_and_no_traceback(ws: Workspace, tmp_path: Path, node: str, how: str) -> None:
    log = tmp_path / f"{node}.log"
    command = f"ros2 run actionmap_teleop {node}" if how == "sigint" else f"{ws.executable(node)}"
    proc = ws.start(command, log)
    try:
        assert wait_for_log(log, READY[node], STARTUP_S, proc), log.read_text()
        time.sleep(1.0)  # running its control loop
        if how == "double-sigint":
            os.killpg(proc.pid, signal.SIGINT)
            time.sleep(0.05)
        code = interrupt(proc, signal.SIGTERM if how == "sigterm" else signal.SIGINT)
    finally:
        interrupt(proc, signal.SIGKILL)
    text = log.read_text()
    assert code == 0, f"exit code {code}:\n{text[-2000:]}"
    assert "Traceback" not in text and "RCLError" not in text, text[-3000:]
