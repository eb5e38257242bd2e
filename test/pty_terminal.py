"""A program on a pseudo-terminal that is its controlling terminal: what it prints, and keys
typed at it (Ctrl-C, Ctrl-D as a person types them)."""

from __future__ import annotations

import fcntl
import os
import re
import select
import signal
import subprocess
import sys
import termios
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ANSI = re.compile(rb"\x1b\[[0-9;]*[A-Za-z]|\r")
STUDY = "from actionmap_teleop.cli.study import main; raise SystemExit(main())"


class Terminal:
    """`python -c program argv...` (the `study` CLI unless told) on its own pseudo-terminal."""

    def __init__(self, argv: list[str], program: str = STUDY) -> None:
        master, slave = os.openpty()
        # PYTHONFAULTHANDLER: a study that hangs is shown with its threads' stacks (wait()).
        env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1", "PYTHONFAULTHANDLER": "1"}

        def controlling_tty() -> None:
            os.setsid()
            fcntl.ioctl(0, termios.TIOCSCTTY, 0)

        self.proc = subprocess.Popen([sys.executable, "-c", program, *argv],
                                     stdin=slave, stdout=slave, stderr=slave, env=env, cwd=REPO,
                                     preexec_fn=controlling_tty)
        os.close(slave)
        self.master = master
        self.seen = b""
        self.pos = 0  # expect() searches from here

    def _read(self, timeout: float) -> None:
        ready, _, _ = select.select([self.master], [], [], timeout)
        if ready:
            try:
                self.seen += os.read(self.master, 65536)
            except OSError:  # the child closed the terminal
                time.sleep(timeout)

    def expect(self, text: str, timeout: float = 90.0) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            k = self.screen().find(text, self.pos)
            if k >= 0:
                self.pos = k + len(text)
                return
            self._read(0.1)
        raise AssertionError(f"timed out waiting for {text!r}; screen:\n{self.screen()[-3000:]}")

    def send(self, data: str) -> None:
        os.write(self.master, data.encode())

    def screen(self) -> str:
        return ANSI.sub(b"", self.seen).decode(errors="replace")

    def wait(self, timeout: float = 60.0) -> int:
        end = time.monotonic() + timeout
        while self.proc.poll() is None and time.monotonic() < end:
            self._read(0.1)
        self._read(0.2)
        if self.proc.poll() is None:  # hung: SIGABRT makes the fault handler print every thread's stack
            os.kill(self.proc.pid, signal.SIGABRT)
            self.proc.wait(timeout=30.0)
            self._read(1.0)
            raise AssertionError(f"study did not exit within {timeout:g} s; screen:\n{self.screen()[-8000:]}")
        code = self.proc.wait(timeout=60.0)
        os.close(self.master)
        assert "Traceback" not in self.screen(), self.screen()
        return code
