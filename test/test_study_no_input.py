"""Input that counts, on a terminal: the clock starts only when the stick leaves the dead zone;
a run whose stick never does (a joystick held at rest repeats its zeros), or whose joystick
goes silent, is marked no_input in outcomes.csv, not scored, and the trial is offered again
(`--resume` too picks up at it). Only Enter on an empty line starts a trial."""

from __future__ import annotations

import csv
import hashlib
import json
from pathlib import Path

from pty_terminal import Terminal
from ros_graph import next_domain_id

from actionmap_teleop.resources import model_file
from actionmap_teleop.ros.bag import write_joy_bag

MOVING_S, GAP_S = 10.0, 60.0  # the gap bag: the stick pushed for MOVING_S, then nothing for GAP_S


def _rows(study: Path, participant: int) -> list[dict[str, str]]:
    with (study / f"participant_{participant:02d}" / "outcomes.csv").open() as f:
        return list(csv.DictReader(f))


def test_no_input_is_not_scored_and_offered_again(tmp_path: Path) -> None:
    allow = tmp_path / "allow.txt"
    allow.write_text(hashlib.sha256(model_file("ae.pt").read_bytes()).hexdigest() + "  ae.pt\n")
    study = tmp_path / "study"
    zeros = tmp_path / "zeros.yaml"
    zeros.write_text("[[1.0, [0.0, 0.02], []]]\n")  # at rest, within the dead zone, repeated
    gap = tmp_path / "gap_bag"
    step = 50_000_000  # 20 Hz, as a joystick driver repeats
    write_joy_bag(gap, [(k * step, [0.0, 0.6], []) for k in range(int(MOVING_S * 20))]
                  + [(int((MOVING_S + GAP_S) * 1e9), [0.0, 0.0], [])])

    def argv(participant: int, *more: str) -> list[str]:
        return ["--participant", str(participant), "--study-dir", str(study), "--no-baseline", "--maps", "ae",
                "--training-trials", "1", "--testing-trials", "0", "--allow-list", str(allow),
                "--domain-id", str(next_domain_id()), *more]

    # A stick at rest: the clock never starts; after --start-wait the run is no_input.
    term = Terminal(argv(1, "--joy", "script", "--joy-file", str(zeros), "--start-wait", "2",
                         "--trial-seconds", "10"))
    term.expect("Press Enter to start trial 1/1")
    term.send("go\n")  # not a key that starts a trial
    term.expect("'go' does not start the trial: Enter alone starts it")
    term.expect("Press Enter to start trial 1/1")
    term.send("\n")
    term.expect(": go! (the clock starts when the stick moves)")
    term.expect("no input: the stick did not leave the dead zone within 2 s of 'go'. This run is not "
                "scored; the trial is offered again.")
    term.expect("Press Enter to start trial 1/1")
    term.send("q\n")
    assert term.wait() == 3
    (row,) = _rows(study, 1)
    assert (row["outcome"], row["ended_by"], row["bag"]) == ("no_input", "no_input", "")

    term = Terminal(argv(1, "--joy", "script", "--joy-file", str(zeros), "--resume"))
    term.expect("picking up at trial 1 of 1")  # the no_input run is not a done trial
    term.expect("Press Enter to start trial 1/1")
    term.send("\x04")
    assert term.wait() == 3

    # A joystick that goes silent mid-trial: stopped after --silence-limit, no_input, offered again.
    term = Terminal(argv(2, "--joy", "bag", "--joy-file", str(gap), "--silence-limit", "1.5",
                         "--trial-seconds", "40"))
    term.expect("Press Enter to start trial 1/1")
    term.send("\n")
    term.expect(": go!")
    term.expect("the joystick went silent", timeout=60)
    term.expect("no input: no joystick messages for")
    term.expect("Press Enter to start trial 1/1")
    term.send("\x03")
    assert term.wait() == 130
    (row,) = _rows(study, 2)
    assert row["outcome"] == "no_input" and row["bag"] == "trials/01_A/bag.noinput1", row
    note = json.loads((study / "participant_02" / "trials" / "01_A" / "noinput1.json").read_text())
    assert note["why"].startswith("no joystick messages for")
