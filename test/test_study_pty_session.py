"""Two participants through `study` on a pseudo-terminal, as an experimenter runs it: Ctrl-C and
Ctrl-D at the prompts and during a trial stop it cleanly (documented exit codes, no traceback),
`--resume` says where it picks up and carries on, an interrupted trial keeps its partial bag,
and every trial is scored; the simulated participant (`--joy sim_user`, on AE) grasps with the
gripper. (A trial is TRIAL_S long, time enough for the grasp but not always for the whole
task; the sure full success is test_study_gripper_task.py's.)
`--show-schedule | head` ends quietly too (exit 141)."""

from __future__ import annotations

import csv
import hashlib
import os
import subprocess
import sys
import time
from pathlib import Path

from pty_terminal import REPO, Terminal
from ros_graph import next_domain_id

from actionmap_teleop.resources import model_file
from actionmap_teleop.ros.bag import bag_topics

# The simulated participant closed the gripper on the cup 3.5 to 4.1 s into each of the four
# 20 s trials of one run on an idle machine (their bags), and finished the task in 13 to 16 s.
# With one busy process beside the study the sim runs at 30-50 % of real time: the grasps came
# 6.1-8.6 s in (3 of 4 trials), and a CI run with 10 s trials saw none.
TRIAL_S = 15
SHORT_S = 5  # participant 2's trials: scored like any other; the grasp is participant 1's to show

ANSWERS = ["40", "30", "20", "10", "30", "20", "5", "4", "6", "5", "4"]  # 6 TLX, 5 Likert


def _answer_questionnaire(term: Terminal) -> None:
    for answer in ANSWERS:
        term.expect("]: ")
        term.send(answer + "\n")


def test_two_participants_on_a_terminal(tmp_path: Path) -> None:
    allow = tmp_path / "allow.txt"
    allow.write_text(hashlib.sha256(model_file("ae.pt").read_bytes()).hexdigest() + "  ae.pt\n")
    study = tmp_path / "study"

    def argv(participant: int, *more: str) -> list[str]:
        return ["--participant", str(participant), "--study-dir", str(study), "--no-baseline", "--maps", "ae",
                "--training-trials", "1", "--testing-trials", "1", "--trial-seconds", str(TRIAL_S),
                "--joy", "sim_user", "--allow-list", str(allow), "--domain-id", str(next_domain_id()), *more]

    transcript = []
    # Participant 1, run 1: Ctrl-C at the first "Press Enter".
    term = Terminal(argv(1))
    term.expect("Press Enter to start trial 1/2")
    term.send("\x03")
    assert term.wait() == 130 and "continue later with --resume" in term.screen()
    transcript.append(term.screen())

    # Run 2: it says where it picks up; Ctrl-C during the trial keeps the partial bag.
    term = Terminal(argv(1, "--resume"))
    term.expect("picking up at trial 1 of 2: interface A, trial 1/2 (training)")
    term.expect("Press Enter to start trial 1/2")
    term.send("e\n")  # typed at the prompt: only Enter on an empty line starts the trial
    term.expect("'e' does not start the trial: Enter alone starts it")
    term.expect("Press Enter to start trial 1/2")
    term.send("\n")
    term.expect(": go!")
    time.sleep(2.0)
    term.send("\x03")
    assert term.wait() == 130
    assert "its recording so far is kept in trials/01_A/bag.interrupted1" in term.screen()  # blind
    transcript.append(term.screen())
    partial = study / "participant_01" / "trials" / "01_A"
    assert "/joint_states" in bag_topics(partial / "bag.interrupted1")
    assert (partial / "interrupted1.json").is_file()
    assert not (study / "participant_01" / "outcomes.csv").exists()

    # Run 3: Ctrl-D at the prompt ends cleanly (exit 3).
    term = Terminal(argv(1, "--resume"))
    term.expect("Press Enter to start trial 1/2")
    term.send("\x04")
    assert term.wait() == 3 and "stopped (end of input (Ctrl-D) at a prompt)" in term.screen()
    transcript.append(term.screen())

    # Run 4: both trials; Ctrl-D at the first questionnaire question.
    term = Terminal(argv(1, "--resume"))
    term.expect("Press Enter to start trial 1/2")
    term.send("\n")
    term.expect("outcome: ", timeout=120)
    term.expect("Press Enter to start trial 2/2")
    term.send("\n")
    term.expect("outcome: ", timeout=120)
    term.expect("]: ")
    term.send("\x04")
    assert term.wait() == 3
    screen = term.screen()
    transcript.append(screen)
    assert "mode:" not in screen  # a learned map has no modes; the countdown line is clean:
    assert "[WARN]" not in screen and "[ERROR]" not in screen  # ROS logs go to ros.log

    # Run 5: picks up at the questionnaire, then completes.
    term = Terminal(argv(1, "--resume"))
    term.expect("picking up at the questionnaire for interface A")
    _answer_questionnaire(term)
    term.expect("Session complete")
    assert term.wait() == 0
    transcript.append(term.screen())

    # Participant 2 in one go, Ctrl-C at a questionnaire prompt and --resume to finish.
    term = Terminal(argv(2, "--trial-seconds", str(SHORT_S)))
    for n in (1, 2):
        term.expect(f"Press Enter to start trial {n}/2")
        term.send("\n")
        term.expect("outcome: ", timeout=120)
    term.expect("]: ")
    term.send("\x03")
    assert term.wait() == 130
    term = Terminal(argv(2, "--resume"))
    term.expect("picking up at the questionnaire for interface A")
    _answer_questionnaire(term)
    assert term.wait() == 0

    grasped = []
    for participant in (1, 2):
        folder = study / f"participant_{participant:02d}"
        with (folder / "outcomes.csv").open() as f:
            rows = list(csv.DictReader(f))
        assert [r["trial"] for r in rows] == ["1", "2"]
        for r in rows:
            assert r["outcome"] in ("full", "partial", "failure") and r["missing_keys"] == "", r
            assert r["resets"] == r["study_resets"]
            grasped.append(r["picked"] == "1" and "/gripper/command" in bag_topics(folder / r["bag"]))
        with (folder / "questionnaire.csv").open() as f:
            assert len(list(csv.DictReader(f))) == 1
    assert any(grasped), "no trial grasped the cup with the gripper"
    Path(os.environ.get("STUDY_PTY_TRANSCRIPT", tmp_path / "transcript.txt")).write_text(
        "\n=====\n".join(transcript))

    # --show-schedule into a pipe its reader closed (`| head`): no BrokenPipeError traceback.
    proc = subprocess.Popen([sys.executable, "-c", "from actionmap_teleop.cli.study import main; "
                             "raise SystemExit(main())", "--participant", "1", "--show-schedule"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=REPO,
                            env={**os.environ, "PYTHONPATH": str(REPO)})
    proc.stdout.close()  # the reader is gone before the first line
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141 and "Traceback" not in err, err
