"""No joystick, no trial: with `--joy joystick` and no device the runner says what is missing and
waits (q + Enter stops the session; a scripted session gives up), and nothing is saved as a result."""

from __future__ import annotations

import io
import os
import threading
import time

import pytest
from ros_graph import next_domain_id

from actionmap_teleop.study.layout import participant_dir
from actionmap_teleop.study.protocol import ProtocolConfig, make_schedule
from actionmap_teleop.study.questionnaire import ScriptedInput
from actionmap_teleop.study.session import (
    SessionOptions,
    SessionStoppedError,
    TerminalUI,
    TrialNotReadyError,
    run_session,
)

ANSWERS = {"default": {
    "tlx": dict.fromkeys(("mental", "physical", "temporal", "performance", "effort", "frustration"), 50),
    "likert": dict.fromkeys(("intuitive", "precise", "smooth", "undo", "control"), 4)}}


def _options(tmp_path, **kw) -> SessionOptions:
    protocol = ProtocolConfig(maps=("scn",), training_trials=1, testing_trials=0)
    return SessionOptions(study_dir=tmp_path / "study", participant=1, protocol=protocol, trial_seconds=5.0,
                          joy="joystick", joy_dev=str(tmp_path / "no_such_js0"), domain_id=next_domain_id(),
                          **kw)


def test_no_joystick_waits_and_saves_nothing(tmp_path):
    # Interactive: it waits, says why, and q + Enter stops the session.
    read_fd, write_fd = os.pipe()
    screen = io.StringIO()

    def experimenter() -> None:
        while "waiting for:" not in screen.getvalue():
            time.sleep(0.05)
        os.write(write_fd, b"q\n")

    threading.Thread(target=experimenter, daemon=True).start()
    with os.fdopen(read_fd) as stdin, pytest.raises(SessionStoppedError):
        run_session(_options(tmp_path), TerminalUI(screen), lambda prompt: "", stdin)
    os.close(write_fd)
    shown = screen.getvalue()
    assert "waiting for: joystick input on /joy (nothing from" in shown
    assert "is the joystick plugged in" in shown and "q + Enter stops the session" in shown
    assert "go!" not in shown
    folder = participant_dir(tmp_path / "study", 1)
    assert not folder.outcomes.exists()
    trial = make_schedule(1, _options(tmp_path).protocol).trials[0]
    assert not folder.bag(trial).exists()

    # Scripted (nobody to wait for): it gives up, naming what is missing, and saves nothing.
    screen = io.StringIO()
    opts = _options(tmp_path, scripted=ScriptedInput(ANSWERS), wait_for_enter=False, resume=True,
                    ready_timeout=3.0)
    with pytest.raises(TrialNotReadyError, match="joystick input on /joy"):
        run_session(opts, TerminalUI(screen))
    assert "go!" not in screen.getvalue() and not folder.outcomes.exists()
