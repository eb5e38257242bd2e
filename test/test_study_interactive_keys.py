"""The interactive session: Enter starts a trial, `r` resets, `e` ends it, the questionnaire is typed.

Keys count only while a trial runs: an `e` typed before the start is discarded, a stray key
gets a hint, an `e` in the first seconds asks again and the trial can then be redone."""

from __future__ import annotations

import csv
import hashlib
import io
import os
import re
import threading
import time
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
    os.write(write_fd, b"e\n")  # typed before the trial: must not end it
    screen = io.StringIO()

    def experimenter() -> None:
        def after_go(n: int) -> None:
            while screen.getvalue().count(": go!") < n:
                time.sleep(0.05)

        after_go(1)
        time.sleep(0.5)
        for key in (b"x\n", b"r\n", b"e\n"):  # a stray key, a reset, an early end (asks again)
            os.write(write_fd, key)
            time.sleep(0.4)
        os.write(write_fd, b"e\n")  # confirmed: ended at about 2 s, then redone
        after_go(2)
        time.sleep(6.0)
        os.write(write_fd, b"e\n")  # past the first seconds: ends at once

    typist = threading.Thread(target=experimenter, daemon=True)
    typist.start()
    typed = iter(["", "y", "", "n", "45", "35", "30", "25", "40", "20", "x", "6", "5", "4", "3", "2"])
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
    with os.fdopen(read_fd) as stdin:
        result = run_session(opts, TerminalUI(screen), input_fn, stdin)
    shown = screen.getvalue()
    os.close(write_fd)
    assert prompts[0].startswith("Press Enter to start trial 1/1 (training, 01:00)")
    assert "Redo it?" in prompts[1] and prompts[2].startswith("Press Enter to start trial 1/1")
    assert "Redo it?" in prompts[3]  # a late e offers the redo too (answered n: scored, labelled)
    assert "r + Enter = reset" in shown and "reset: back to the home pose" in shown
    assert "unknown key 'x': r + Enter = reset" in shown  # the stray key got a hint
    assert "e + Enter again ends it" in shown  # the early e asked first
    assert "whole number from 1 to 7" in shown  # the "x" was asked again
    (trial,) = result.trials  # the early-ended attempt is no result
    assert trial.row["ended_by"] == "experimenter" and 5.0 <= float(trial.row["elapsed_s"]) < 30.0
    assert trial.row["study_resets"] == "0"  # the reset was in the attempt that was redone
    trial_dir = result.folder.root / "trials" / "01_A"
    assert (trial_dir / "bag.redone1").is_dir() and (trial_dir / "redone1.json").is_file()
    with result.folder.outcomes.open() as f:
        assert len(list(csv.DictReader(f))) == 1
    with result.folder.questionnaire.open() as f:
        (row,) = list(csv.DictReader(f))
    assert (row["label"], row["interface"], row["tlx_mental"], row["likert_intuitive"]) == (
        "A",
        "ae",
        "45",
        "6",
    )
    assert re.search(r"\bae\b", shown, re.IGNORECASE) is None  # blind: the map is never named
