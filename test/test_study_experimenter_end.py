"""`e` does what the screen promises, on a terminal: early in a trial it asks for a second `e` and
says the trial can then be redone, and it can (`y`: run again, the attempt set aside); a trial the
experimenter ends and does not redo is kept, labelled ended_by = experimenter in outcomes.csv,
and `analyze` reports it apart instead of scoring it."""

from __future__ import annotations

import csv
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

from pty_terminal import REPO, Terminal
from ros_graph import next_domain_id

from actionmap_teleop.resources import model_file

ANSWERS = ["40", "30", "20", "10", "30", "20", "5", "4", "6", "5", "4"]  # 6 TLX, 5 Likert


def _end_early(term: Terminal) -> None:
    term.expect(": go!")
    term.expect("interface A | trial 1/1")  # the countdown runs
    term.send("e\n")
    term.expect("e + Enter again ends it (you can then redo it)")
    term.send("e\n")
    term.expect("trial ended by the experimenter after")
    term.expect("Redo it? [y/n] ")


def test_end_trial_offers_the_redo_and_is_reported_apart(tmp_path: Path) -> None:
    allow = tmp_path / "allow.txt"
    allow.write_text(hashlib.sha256(model_file("ae.pt").read_bytes()).hexdigest() + "  ae.pt\n")
    study = tmp_path / "study"
    term = Terminal(["--participant", "1", "--study-dir", str(study), "--no-baseline", "--maps", "ae",
                     "--training-trials", "1", "--testing-trials", "0", "--trial-seconds", "60",
                     "--joy", "script", "--allow-list", str(allow), "--domain-id", str(next_domain_id())])
    term.expect("Press Enter to start trial 1/1")
    term.send("\n")
    _end_early(term)
    term.send("y\n")
    term.expect("the trial will be run again.")
    term.expect("Press Enter to start trial 1/1")
    term.send("\n")
    _end_early(term)
    term.send("n\n")
    term.expect("outcome: ")
    for answer in ANSWERS:
        term.expect("]: ")
        term.send(answer + "\n")
    term.expect("Session complete")
    assert term.wait() == 0

    folder = study / "participant_01"
    with (folder / "outcomes.csv").open() as f:
        (row,) = list(csv.DictReader(f))
    assert row["ended_by"] == "experimenter" and float(row["elapsed_s"]) < 30.0, row
    assert (folder / "trials" / "01_A" / "bag.redone1").is_dir()
    done = subprocess.run([sys.executable, "-c", "from actionmap_teleop.cli.analyze import main; "
                           "raise SystemExit(main())", str(study), "--phase", "training"], cwd=REPO,
                          env={**os.environ, "PYTHONPATH": str(REPO)}, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    stats = json.loads((study / "report" / "stats.json").read_text())
    assert stats["not_scored"]["ae"]["ended_by_experimenter"] == [row["outcome"]]
    assert stats["success_pooled"]["ae"]["full"] == [0, 0]  # not scored
