"""The participant view of a session (`study --view`): its own process, open for the whole session.

`participant_view(options, log, ...)` starts actionmap_teleop.nodes.participant_view on the
trial graphs' DDS domain (each trial's graph comes and goes; the view stays and shows the
next trial's arm as soon as its sim publishes), waits until its window shows the scene, and
stops it when the session ends however it ends (Ctrl-C included: the view is in a process
group of its own, so the terminal's Ctrl-C reaches the study only, which then closes it). Its log goes
to the participant's view.log, never to the experimenter's terminal. A view that cannot open
is said in one line and the session goes on without it.
"""

from __future__ import annotations

import contextlib
import os
import re
import select
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from actionmap_teleop.graph import namespace_args

READY_TIMEOUT_S = 60.0  # the first frame compiles the scene's GL objects: slow on a busy software renderer
STOP_TIMEOUT_S = 10.0
ROS_PREFIX = re.compile(r"^\[\w+\] \[[0-9.]+\] \[[^\]]*\]: ")


@dataclass(frozen=True)
class ViewOptions:
    size: tuple[int, int] | None = None  # (width, height); None: config/participant_view.yaml's
    fps: float | None = None
    screen: int | None = None  # the display's monitor
    display: str | None = None  # DISPLAY of the view (another X screen: ":0.1"); None: this one's
    fullscreen: bool = False
    robot: str | None = None  # the trial's arm; None: the view's default

    def ros_args(self) -> list[str]:
        params = {"fps": self.fps, "screen": self.screen, "robot": self.robot,
                  "fullscreen": "true" if self.fullscreen else None}
        if self.size is not None:
            params["width"], params["height"] = self.size
        args = [f"{k}:={v:g}" if isinstance(v, float) else f"{k}:={v}" for k, v in params.items()
                if v is not None]
        return [x for arg in args for x in ("-p", arg)]


def has_display(options: ViewOptions | None = None) -> bool:
    """An X display to open the view on (GLFW's GLX window, as under Xvfb)."""
    return bool((options and options.display) or os.environ.get("DISPLAY"))


def _last_line(log: Path) -> str:
    """The log's last line without the ROS prefix ("[FATAL] [1798...] [participant_view]: ")."""
    with contextlib.suppress(OSError):
        lines = [line for line in log.read_text(errors="replace").splitlines() if line.strip()]
        return ROS_PREFIX.sub("", lines[-1]) if lines else ""
    return ""


def _wait_ready(proc: subprocess.Popen, timeout: float) -> bool:
    end = time.monotonic() + timeout
    seen = b""
    while time.monotonic() < end and proc.poll() is None:
        if select.select([proc.stdout], [], [], 0.2)[0]:
            data = os.read(proc.stdout.fileno(), 4096)
            if not data:
                return False
            seen += data
            if b"ready" in seen:
                return True
    return False


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    if proc.stdout is not None:
        proc.stdout.close()


@contextlib.contextmanager
def participant_view(options: ViewOptions | None, log: Path, domain_id: int | None,
                     say: Callable[[str], None], namespace: str = "/") -> Iterator[subprocess.Popen | None]:
    """The view's process while the block runs (None: no view asked for, or it could not open), in the
    trial graphs' `namespace`."""
    if options is None:
        yield None
        return
    env = dict(os.environ)
    if options.display:
        env["DISPLAY"] = options.display
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    log.parent.mkdir(parents=True, exist_ok=True)
    node = "actionmap_teleop.nodes.participant_view"
    argv = [sys.executable, "-m", node, "--ros-args", *namespace_args(namespace)[1:], *options.ros_args()]
    with log.open("ab") as out:
        # A process group of its own (the terminal's Ctrl-C reaches the study only), in the study's
        # session: a new session is a new scheduler autogroup on Linux, which gets a share of the
        # CPU equal to the study's whatever the view's nice (measured: 30 % of a core at nice 10).
        proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=out, env=env,
                                process_group=0)
    try:
        if _wait_ready(proc, READY_TIMEOUT_S):
            say(f"Participant view open on {env.get('DISPLAY') or 'the display'} (log: {log}).")
        else:
            say(f"warning: the participant view did not open ({_last_line(log) or 'no reason given'}); "
                f"the session goes on without it (log: {log})")
            _stop(proc)
        yield proc if proc.poll() is None else None
    finally:
        _stop(proc)
