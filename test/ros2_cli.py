"""Shared test helper: the package as a ROS 2 user meets it, through the real `ros2` CLI.

Two ways in:
- `Workspace`: the README's ROS-native path, literally: a colcon workspace in a temporary
  folder with this checkout in `src/`, `colcon build` with the venv's own colcon (so the
  executables' shebang is the venv's Python), `source install/setup.bash`, then `ros2 run`,
  `ros2 topic`, `ros2 service`, `ros2 param`.
- `NodeProcess` and `ros2()`: a node process (`python -m actionmap_teleop.nodes.<node>`)
  whose output the test reads line by line, and `ros2 <verb>` against it while a RosGraph
  of the test keeps spinning.
ROS comes from the wheels in the venv, so AMENT_PREFIX_PATH points at the venv (it stands
in for sourcing /opt/ros/jazzy/setup.bash). The `ros2` CLI is not on PyPI: `make` installs
it from ../shared/tools/ros2cli when that folder is there; without it the tests that need
it skip, saying so.
"""

from __future__ import annotations

import ast
import os
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from fault_support import process_env
from ros_graph import RosGraph, stop_process

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent
ROS2 = VENV_BIN / "ros2"
COLCON = VENV_BIN / "colcon"
SPIN_S = 3.0  # a ros2 CLI call without the daemon spins this long to find the nodes
DISCOVERY_TRIES = 3
STARTUP_S = 90.0  # torch, MuJoCo and Pinocchio imports and DDS discovery on a busy 2-core machine
NO_CLI = (f"the ros2 CLI is not installed in {VENV_BIN.parent} "
          "(make installs it from ../shared/tools/ros2cli when that folder exists)")
SKIP_COPY = {".venv", ".git", "build", "install", "log", "out", "__pycache__", ".pytest_cache",
             ".ruff_cache", "actionmap_teleop.egg-info"}


def executables() -> dict[str, str]:
    """setup.py's EXECUTABLES (name -> entry point), read without running setup()."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    node = next(n for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == "EXECUTABLES")
    return ast.literal_eval(node.value)


def require_cli() -> None:
    if not ROS2.is_file():
        pytest.skip(NO_CLI)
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
        """`ros2 param VERB ARGS` without the daemon, given time to discover the node.

        Tried again (up to DISCOVERY_TRIES) when the CLI's fresh node did not discover the target
        within its spin time ("Node not found": seen once in a full run on 2 busy cores): the
        tests are about the parameters, not about how fast DDS discovery is under load.
        """
        for _ in range(DISCOVERY_TRIES):
            done = self.run(f"ros2 param {verb} --no-daemon --spin-time {SPIN_S} {quote(*args)}")
            if "Node not found" not in done.stderr + done.stdout:
                break
        return done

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


PARAM_TIMEOUT_S = 15  # `ros2 param` waits this long for the node (its default, 1 s, is too short here)
requires_ros2 = pytest.mark.skipif(not ROS2.is_file(), reason=NO_CLI)


def ros2(g: RosGraph, *args: str, timeout: float = 60.0) -> str:
    """Run `ros2 <args> --no-daemon` in g's domain while g keeps spinning; its output.

    `ros2 param` verbs wait up to PARAM_TIMEOUT_S for the node.
    """
    return ros2_at_once(g, args, timeout=timeout)[0]


def ros2_at_once(g: RosGraph, *commands: tuple[str, ...], timeout: float = 60.0) -> list[str]:
    """Several `ros2` commands started together, as a user in several terminals would; their outputs.

    For checks that do not depend on each other's order (a refused set and a get of the value in
    use): each CLI call is mostly start-up and discovery, so running them side by side saves that.
    """
    procs = [subprocess.Popen(_ros2_command(args), env=process_env(g.domain_id), stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True) for args in commands]
    g.spin_until(lambda: all(p.poll() is not None for p in procs), timeout)
    hung = [proc.poll() is None for proc in procs]
    for proc, killed in zip(procs, hung, strict=True):
        if killed:
            proc.kill()
    outs = [proc.communicate()[0] for proc in procs]
    for args, killed, out in zip(commands, hung, outs, strict=True):
        assert not killed, f"{' '.join(args)} did not finish in {timeout} s: {out}"
    return outs


def _ros2_command(args: tuple[str, ...]) -> list[str]:
    cmd = [str(ROS2), *args, "--no-daemon"]
    if args[0] == "param" and args[1] != "list":
        cmd += ["--timeout", str(PARAM_TIMEOUT_S)]
    return cmd


class NodeProcess:
    """`python -m actionmap_teleop.nodes.<module> --ros-args ...` with its output collected."""

    def __init__(self, module: str, domain: int, *ros_args: str) -> None:
        cmd = [sys.executable, "-m", f"actionmap_teleop.nodes.{module}", "--ros-args", *ros_args]
        self.proc = subprocess.Popen(cmd, env=process_env(domain), stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    def has(self, text: str) -> bool:
        return any(text in line for line in self.lines)

    def wait_for(self, text: str, timeout: float = 90.0) -> bool:
        """Whether a line containing `text` appears before the process ends or `timeout`."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.has(text):
                return True
            if self.proc.poll() is not None:
                self._reader.join(timeout=2.0)
                return self.has(text)
            time.sleep(0.05)
        return self.has(text)

    def finish(self, timeout: float = 90.0) -> int:
        """Wait for the process to exit by itself; its exit code."""
        rc = self.proc.wait(timeout=timeout)
        self._reader.join(timeout=5.0)
        return rc

    def stop(self) -> None:
        stop_process(self.proc)
        self._reader.join(timeout=5.0)
