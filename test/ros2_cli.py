"""Shared test helper: the package as a ROS 2 user meets it: built with colcon, driven by the real `ros2` CLI.

The README's ROS-native path, literally: a colcon workspace in a temporary folder with this
checkout in `src/`, `colcon build` with the venv's own colcon (so the executables' shebang
is the venv's Python), `source install/setup.bash`, then `ros2 run`, `ros2 topic`,
`ros2 service`, `ros2 param`. ROS comes from the wheels in the venv, so AMENT_PREFIX_PATH
points at the venv (it stands in for sourcing /opt/ros/jazzy/setup.bash).

The `ros2` CLI is not on PyPI: `make` installs it from ../shared/tools/ros2cli when that
folder is there. Without it the tests that need it are skipped, with that reason.
"""

from __future__ import annotations

import ast
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent
ROS2 = VENV_BIN / "ros2"
COLCON = VENV_BIN / "colcon"
DISCOVERY_S = 3.0  # a ros2 CLI call without the daemon waits this long to find the nodes
STARTUP_S = 90.0  # torch, MuJoCo and Pinocchio imports and DDS discovery on a busy 2-core machine
SKIP_COPY = {".venv", ".git", "build", "install", "log", "out", "__pycache__", ".pytest_cache",
             ".ruff_cache", "actionmap_teleop.egg-info"}


def executables() -> dict[str, str]:
    """setup.py's EXECUTABLES (name -> entry point), read without running setup()."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    node = next(n for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == "EXECUTABLES")
    return ast.literal_eval(node.value)


def require_cli() -> None:
    if not ROS2.is_file():
        pytest.skip(f"the ros2 CLI is not installed in {VENV_BIN.parent} "
                    "(make installs it from ../shared/tools/ros2cli when that folder exists)")
    if not COLCON.is_file():
        pytest.skip(f"colcon is not installed in {VENV_BIN.parent} (requirements-dev.txt)")


def base_env(domain: int) -> dict[str, str]:
    venv = str(VENV_BIN.parent)
    return dict(os.environ, AMENT_PREFIX_PATH=venv, PATH=f"{VENV_BIN}:{os.environ.get('PATH', '')}",
                ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                PYTHONUNBUFFERED="1")


class Workspace:
    """A colcon workspace holding a copy of this checkout, built once."""

    def __init__(self, root: Path, domain: int) -> None:
        self.root, self.domain = root, domain
        self.env = base_env(domain)
        src = root / "src" / "actionmap_teleop"
        shutil.copytree(ROOT, src, ignore=lambda d, names: [n for n in names if n in SKIP_COPY])
        build = subprocess.run([str(COLCON), "build", "--packages-select", "actionmap_teleop"], cwd=root,
                               env=self.env, capture_output=True, text=True, timeout=300)
        assert build.returncode == 0, build.stdout + build.stderr

    def shell(self, command: str) -> str:
        """`command` in bash after `source install/setup.bash`, as a user types it."""
        return f"source install/setup.bash && {command}"

    def run(self, command: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
        return subprocess.run(["bash", "-c", self.shell(command)], cwd=self.root, env=self.env,
                              capture_output=True, text=True, timeout=timeout)

    def executable(self, name: str) -> Path:
        """Where colcon installed an executable (what `ros2 run actionmap_teleop NAME` starts)."""
        return self.root / "install" / "actionmap_teleop" / "lib" / "actionmap_teleop" / name

    def param(self, verb: str, *args: str) -> subprocess.CompletedProcess:
        """`ros2 param VERB ARGS` without the daemon, given time to discover the node."""
        return self.run(f"ros2 param {verb} --no-daemon --spin-time {DISCOVERY_S} {quote(*args)}")

    def start(self, command: str, log: Path) -> subprocess.Popen:
        """A long-running command (e.g. `ros2 run ...`) in its own process group, output to `log`."""
        out = log.open("w")
        return subprocess.Popen(["bash", "-c", self.shell("exec " + command)],
                                cwd=self.root, env=self.env, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)


def interrupt(proc: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 15.0) -> int:
    """Send `sig` to the process group (as Ctrl-C in its terminal would) and wait; kill if it hangs."""
    if proc.poll() is None:
        os.killpg(proc.pid, sig)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5.0)
    return proc.returncode


def wait_for_log(log: Path, text: str, timeout: float = STARTUP_S,
                 proc: subprocess.Popen | None = None) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if text in log.read_text():
            return True
        if proc is not None and proc.poll() is not None:
            return text in log.read_text()
        time.sleep(0.2)
    return False


def quote(*words: str) -> str:
    return shlex.join(words)
