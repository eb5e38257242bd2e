"""A study trial can be done: the trial graph has the gripper button, the participant's screen
names the grasp button (config/gripper_button.yaml), and a participant who does the task (the
simulated one, `--joy sim_user`, closed loop) gets a full success from the task monitor, with
the gripper commands, the map's action, the cup's state and pose in the trial's bag."""

from __future__ import annotations

import io
import json

import torch
from ros_graph import next_domain_id

from actionmap_teleop.joy.bag import bag_topics, iter_messages
from actionmap_teleop.resources import config_file
from actionmap_teleop.ros.params import load_yaml_parameters
from actionmap_teleop.study.protocol import ProtocolConfig, make_schedule
from actionmap_teleop.study.questionnaire import ScriptedInput
from actionmap_teleop.study.session import SessionOptions, TerminalUI, run_session, trial_graph

torch.set_num_threads(1)

ANSWERS = {"default": {
    "tlx": dict.fromkeys(("mental", "physical", "temporal", "performance", "effort", "frustration"), 50),
    "likert": dict.fromkeys(("intuitive", "precise", "smooth", "undo", "control"), 4)}}


def test_study_trial_with_the_gripper_scores_a_full_success(tmp_path):
    protocol = ProtocolConfig(maps=("ae",), baseline="", training_trials=1, testing_trials=0)
    opts = SessionOptions(study_dir=tmp_path / "study", participant=1, protocol=protocol,
                          trial_seconds=60.0, joy="sim_user", scripted=ScriptedInput(ANSWERS),
                          wait_for_enter=False, domain_id=next_domain_id())
    trial = make_schedule(1, protocol).trials[0]
    assert "gripper_button" in [spec.name for spec in trial_graph(opts, trial)]
    screen = io.StringIO()
    result = run_session(opts, TerminalUI(screen))
    shown = screen.getvalue()
    button = load_yaml_parameters(config_file("gripper_button.yaml"), "gripper_button")["button"]
    assert f"joystick button {button} (the trigger) closes the gripper" in shown
    (done,) = result.trials
    assert done.outcome is not None and done.outcome["subtasks"] == {
        "picked": True, "poured": True, "in_bin": True}, (done.outcome, shown)
    assert done.row["outcome"] == "full" and done.row["ended_by"] == "task"
    assert "outcome: full (picked yes, poured yes, in bin yes)" in shown
    bag = result.folder.bag(trial)
    assert {"/gripper/command", "/action", "/cup_state", "/cup_pose", "/joy"} <= set(bag_topics(bag))
    closes = [m.msg.data for m in iter_messages(bag, ["/gripper/command"])]
    assert closes[:2] == [True, False]  # closed on the cup, opened over the bin
    info = [json.loads(m.msg.data) for m in iter_messages(bag, ["/run_info"])]
    assert info[0]["interface"] == "ae" and info[0]["trial"] == 1
