"""Ctrl-C at any moment of a trial (the graph coming up, waiting for the stick, the countdown, the
end and its outcome, the questionnaire after it) ends `study` with exit 130 and no traceback, and
an interrupted recording's note names the Ctrl-C, never an error it surfaced as (a signal inside
an rclpy call once gave RuntimeError 'Unable to convert call argument' and exit 1)."""

from __future__ import annotations

import hashlib
import json
import os
import random
import time
from pathlib import Path

from pty_terminal import Terminal
from ros_graph import next_domain_id

from actionmap_teleop.resources import model_file

# The issue asks for 50 moments; each needs a study process of its own (about 10 s on a busy
# 2-core machine), so a CI run takes MOMENTS of them at random and a soak run sets
# STUDY_SIGINT_MOMENTS=50. The seed is printed with any failure, to repeat it.
ISSUE_MOMENTS = 50
MOMENTS = int(os.environ.get("STUDY_SIGINT_MOMENTS", "5"))
TRIAL_S = 3.0
LATEST_S = 14.0  # after the Enter: past the graph's start, the trial, its outcome, into the questionnaire


def test_ctrl_c_at_random_moments_exits_130(tmp_path: Path) -> None:
    assert MOMENTS <= ISSUE_MOMENTS
    allow = tmp_path / "allow.txt"
    allow.write_text(hashlib.sha256(model_file("ae.pt").read_bytes()).hexdigest() + "  ae.pt\n")
    seed = int(os.environ.get("STUDY_SIGINT_SEED", time.time_ns() % 100_000))
    rng = random.Random(seed)
    delays = sorted(rng.uniform(0.0, LATEST_S) for _ in range(MOMENTS))
    for k, delay in enumerate(delays):
        study = tmp_path / f"study{k}"
        term = Terminal(["--participant", "1", "--study-dir", str(study), "--no-baseline", "--maps", "ae",
                         "--training-trials", "1", "--testing-trials", "0", "--trial-seconds", f"{TRIAL_S:g}",
                         "--joy", "script", "--allow-list", str(allow), "--domain-id", str(next_domain_id())])
        term.expect("Press Enter to start trial 1/1")
        term.send("\n")
        time.sleep(delay)
        term.send("\x03")
        where = f"seed {seed}, Ctrl-C {delay:.2f} s after the Enter"
        code = term.wait()  # asserts no traceback on the terminal
        screen = term.screen()
        assert code == 130, f"{where}: exit {code}\n{screen[-3000:]}"
        assert "continue later with --resume" in screen, where
        for note in study.glob("participant_01/trials/*/interrupted*.json"):
            why = json.loads(note.read_text())["why"]
            assert why.startswith("KeyboardInterrupt"), f"{where}: {why}"
