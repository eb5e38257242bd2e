"""Ctrl-C at a study prompt always interrupts it, however soon after the prompt it comes.

input() acts on a SIGINT only when its read() is interrupted: one that lands between the
prompt and the read is noted and never acted on, and `study` hung at "Press Enter" (the
pty session test, with one busy process beside it; 17 of 40 such Ctrl-Cs in a bare
input()). The prompt (study.session.terminal_input) is typed at here on a pseudo-terminal,
with a busy process beside it, PROMPTS times (a bare input() hangs in 3 of 4 such
runs); then a line and Ctrl-D still work."""

from __future__ import annotations

import subprocess
import sys

from pty_terminal import Terminal

PROMPTS = 200
PROGRAM = """
from actionmap_teleop.study.session import terminal_input
n = 0
while True:
    try:
        print(f"typed {terminal_input(f'prompt {n}> ')!r}")
    except KeyboardInterrupt:
        print(f"interrupted {n}")
        n += 1
    except EOFError:
        print("end of input")
        raise SystemExit(3)
"""


def test_ctrl_c_right_after_the_prompt_interrupts_it() -> None:
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        term = Terminal([], program=PROGRAM)
        for n in range(PROMPTS):
            term.expect(f"prompt {n}> ", timeout=30.0)
            term.send("\x03")  # at once, as the prompt appears
            term.expect(f"interrupted {n}", timeout=5.0)
        term.expect(f"prompt {PROMPTS}> ")
        term.send("hello\n")
        term.expect("typed 'hello'", timeout=5.0)
        term.expect(f"prompt {PROMPTS}> ")
        term.send("\x04")
        term.expect("end of input", timeout=5.0)
        assert term.wait() == 3
    finally:
        busy.kill()
        busy.wait()
