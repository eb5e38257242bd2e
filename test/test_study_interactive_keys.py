"""The interactive session: Enter starts a trial, `r` resets, `e` ends it, the questionnaire is typed."""

from __future__ import annotations

import csv
import hashlib
import io
import os
import re
from pathlib import Path

import torch
from ros_graph import next_domain_id

from actionmap_teleop.resources import model_file
from actionmap_teleop.study.protocol import ProtocolConfig
from actionmap_teleop.study.session import SessionOptions, TerminalUI, run_session

torch.set_num_threads(1)


def test_keys_and_typed_questionnaire(tmp_path: Path) -> None:
    allow = tmp_path / "allow.txt"
    allow.write_text(hashlib.sha256(model_file("ae.pt").read_bytes()).hexdigest() + "  ae.pt\n")
    read_fd, write_fd = os.pipe()  # the terminal: what the experimenter types during the trial
    os.write(write_fd, b"r\ne\n")
    os.close(write_fd)
    typed = iter(["", "45", "35", "30", "25", "40", "20", "x", "6", "5", "4", "3", "2"])
    prompts: list[str] = []

    def input_fn(prompt: str) -> str:
        prompts.append(prompt)
        return next(typed)

    opts = SessionOptions(
        study_dir=tmp_path / "study",
        participant=1,
        protocol=ProtocolConfig(maps=("ae",), baseline="", training_trials=1, testing_trials=0),
        trial_seconds=60.0,  # ended by the `e` long before
        joy="script",
        allow_list=str(allow),
        domain_id=next_domain_id(),
    )
    screen = io.StringIO()
    with os.fdopen(read_fd) as stdin:
        result = run_session(opts, TerminalUI(screen), input_fn, stdin)
    shown = screen.getvalue()
    assert prompts[0].startswith("Press Enter to start trial 1/1 (training, 01:00)")
    assert "r + Enter = reset" in shown and "reset: back to the home pose" in shown
    assert "whole number from 1 to 7" in shown  # the "x" was asked again
    (trial,) = result.trials
    assert trial.row["ended_by"] == "experimenter" and float(trial.row["elapsed_s"]) < 30.0
    assert trial.row["study_resets"] == "1"
    with result.folder.questionnaire.open() as f:
        (row,) = list(csv.DictReader(f))
    assert (row["label"], row["interface"], row["tlx_mental"], row["likert_intuitive"]) == (
        "A",
        "ae",
        "45",
        "6",
    )
    assert re.search(r"\bae\b", shown, re.IGNORECASE) is None  # blind: the map is never named
