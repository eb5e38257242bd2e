"""Shared test helper: the real `ros2` command line against node processes, and node
processes whose output the test reads line by line.

The ros2 CLI is in the venv only where ../shared provided it (Makefile); without it the
tests that need it skip, saying so.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from fault_support import process_env
from ros_graph import RosGraph, stop_process

DISCOVERY_S = 15


def ros2_executable() -> str | None:
    beside = Path(sys.executable).with_name("ros2")
    return str(beside) if beside.exists() else shutil.which("ros2")


requires_ros2 = pytest.mark.skipif(
    ros2_executable() is None, reason="the ros2 CLI is not installed (no ../shared: see the Makefile)"
)


def ros2(g: RosGraph, *args: str, timeout: float = 60.0) -> str:
    """Run `ros2 <args> --no-daemon` in g's domain while g keeps spinning; its output.

    `ros2 param` verbs wait up to DISCOVERY_S for the node (their default, 1 s, is too
    short for discovery on a busy machine).
    """
    cmd = [ros2_executable(), *args, "--no-daemon"]
    if args[0] == "param" and args[1] != "list":
        cmd += ["--timeout", str(DISCOVERY_S)]
    proc = subprocess.Popen(cmd, env=process_env(g.domain_id), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    done = g.spin_until(lambda: proc.poll() is not None, timeout)
    if not done:
        proc.kill()
    out = proc.communicate()[0]
    assert done, f"{' '.join(args)} did not finish in {timeout} s: {out}"
    return out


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
