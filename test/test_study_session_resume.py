"""`study --resume` continues an interrupted session after its last completed trial and questionnaire."""

from __future__ import annotations

import csv
import hashlib
from pathlib import Path

import torch
from ros_graph import next_domain_id

from actionmap_teleop.cli.study import main
from actionmap_teleop.resources import model_file
from actionmap_teleop.study.layout import append_outcome, outcome_row, participant_dir
from actionmap_teleop.study.protocol import ProtocolConfig, make_schedule, save_schedule, with_trial_seconds
from actionmap_teleop.study.questionnaire import append_response, make_response

torch.set_num_threads(1)

ANSWERS = {
    "tlx": {k: 50 for k in ("mental", "physical", "temporal", "performance", "effort", "frustration")},
    "likert": {k: 4 for k in ("intuitive", "precise", "smooth", "undo", "control")},
}


def _answers_and_allow_list(tmp_path: Path) -> tuple[Path, Path]:
    answers = tmp_path / "answers.yaml"
    answers.write_text(
        "default:\n  tlx: {mental: 10, physical: 10, temporal: 10, performance: 10, effort: 10,"
        " frustration: 10}\n  likert: {intuitive: 6, precise: 6, smooth: 6, undo: 6, control: 6}\n"
    )
    allow = tmp_path / "allow.txt"
    allow.write_text(hashlib.sha256(model_file("scl.pt").read_bytes()).hexdigest() + "  scl.pt\n")
    return answers, allow


def test_resume_runs_only_what_is_left(tmp_path: Path, capfd) -> None:
    study = tmp_path / "study"
    protocol = ProtocolConfig(maps=("scl",), training_trials=1, testing_trials=1, seed=9)
    schedule = make_schedule(2, protocol)
    folder = participant_dir(study, 2)
    folder.root.mkdir(parents=True)
    save_schedule(schedule, folder.schedule)
    # An earlier run completed trials 1-3 and the baseline's questionnaire, then stopped.
    for trial in schedule.trials[:3]:
        append_outcome(
            folder.outcomes,
            outcome_row(
                2, trial, {"outcome": "failure"}, elapsed_s=1.0, ended_by="time", study_resets=0, bag=""
            ),
        )
    first = schedule.trials[0]
    append_response(folder.questionnaire, make_response(2, 1, first.label, first.interface, ANSWERS))

    answers, allow = _answers_and_allow_list(tmp_path)
    argv = [
        "--participant",
        "2",
        "--study-dir",
        str(study),
        "--maps",
        "scl",
        "--seed",
        "9",
        "--training-trials",
        "1",
        "--testing-trials",
        "1",
        "--trial-seconds",
        "1",
        "--joy",
        "script",
        "--participant-input",
        str(answers),
        "--domain-id",
        str(next_domain_id()),
        "--allow-list",
        str(allow),
    ]

    assert main([*argv[:6], "--seed", "10", *argv[8:], "--resume"]) == 1  # another seed: another schedule
    assert "another seed (9, now 10)" in capfd.readouterr().err
    assert main([*argv, "--resume"]) == 0
    out = capfd.readouterr().out
    assert "trial 2/2 (testing): go!" in out and "trial 1/2" not in out
    # The saved schedule said 120 and 180 s; --trial-seconds 1 changed that, and the runner says so.
    assert "resume: trials now last 1 s (--trial-seconds); the session began with 120, 180 s" in out

    with folder.outcomes.open() as f:
        rows = list(csv.DictReader(f))
    assert [r["trial"] for r in rows] == ["1", "2", "3", "4"] and rows[3]["bag"] == "trials/04_A/bag"
    assert [p.name for p in (folder.root / "trials").iterdir()] == ["04_A"]
    with folder.questionnaire.open() as f:
        q = list(csv.DictReader(f))
    assert [(r["label"], r["likert_undo"]) for r in q] == [("mode switching", "4"), ("A", "6")]


def test_resume_keeps_the_trial_length_the_session_began_with(tmp_path: Path, capfd) -> None:
    """Begun with --trial-seconds 1, resumed without it: the trials still last 1 s, not 180."""
    study = tmp_path / "study"
    protocol = ProtocolConfig(maps=("scl",), training_trials=1, testing_trials=1, seed=9)
    schedule = with_trial_seconds(make_schedule(3, protocol), 1.0)
    folder = participant_dir(study, 3)
    folder.root.mkdir(parents=True)
    save_schedule(schedule, folder.schedule)
    for trial in schedule.trials[:3]:
        append_outcome(folder.outcomes, outcome_row(3, trial, {"outcome": "failure"}, elapsed_s=1.0,
                                                    ended_by="time", study_resets=0, bag=""))
    first = schedule.trials[0]
    append_response(folder.questionnaire, make_response(3, 1, first.label, first.interface, ANSWERS))
    answers, allow = _answers_and_allow_list(tmp_path)
    assert main(["--participant", "3", "--study-dir", str(study), "--maps", "scl", "--seed", "9",
                 "--training-trials", "1", "--testing-trials", "1", "--joy", "script", "--participant-input",
                 str(answers), "--domain-id", str(next_domain_id()), "--allow-list", str(allow),
                 "--resume"]) == 0
    assert "resume: trials now" not in capfd.readouterr().out
    with folder.outcomes.open() as f:
        last = list(csv.DictReader(f))[-1]
    assert last["trial"] == "4" and float(last["elapsed_s"]) < 30.0, last
