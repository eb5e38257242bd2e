"""The experimenter sees the robot's holds on the terminal, not only in ros.log: a stick pushed
down drives the hand into the table, and the sim's refused collision shows on the countdown
line while it lasts, in a summary after the trial, and in trial.json."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from pty_terminal import Terminal
from ros_graph import next_domain_id

from actionmap_teleop.resources import model_file


def test_refused_collision_is_on_the_experimenters_screen(tmp_path: Path) -> None:
    allow = tmp_path / "allow.txt"
    allow.write_text(hashlib.sha256(model_file("ae.pt").read_bytes()).hexdigest() + "  ae.pt\n")
    push = tmp_path / "down.yaml"
    push.write_text("[[30.0, [0.0, -1.0], []]]\n")  # down, all the time: AE takes the hand to the table
    study = tmp_path / "study"
    term = Terminal(["--participant", "1", "--study-dir", str(study), "--no-baseline", "--maps", "ae",
                     "--training-trials", "1", "--testing-trials", "0", "--trial-seconds", "12",
                     "--joy", "script", "--joy-file", str(push), "--allow-list", str(allow),
                     "--domain-id", str(next_domain_id())])
    term.expect("Press Enter to start trial 1/1")
    term.send("\n")
    term.expect("| robot: collision refused", timeout=120)  # on the countdown line
    term.expect("time's up")
    term.expect("  robot: collision refused ")  # the trial's summary: how often it began
    term.expect("]: ")  # the questionnaire
    term.send("\x03")
    assert term.wait() == 130
    record = json.loads((study / "participant_01" / "trials" / "01_A" / "trial.json").read_text())
    assert record["robot_holds"].get("COLLISION_REFUSED", 0) >= 1, record["robot_holds"]
