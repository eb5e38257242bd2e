"""A study trial can be done: the trial graph has the gripper button, the participant's screen
names the grasp button (config/gripper_button.yaml), and a participant who does the task (the
simulated one, `--joy sim_user`, closed loop: an open-loop script or bag replay misses the cup
when the loaded sim falls behind real time) gets a full success from the task monitor, with
the gripper commands, the mode, the cup's state and pose in the trial's bag. Mode switching:
its simulated user is the one that does the task every time (docs/results/study_sim)."""

from __future__ import annotations

import io
import json

import torch
from ros_graph import next_domain_id

from actionmap_teleop.resources import config_file
from actionmap_teleop.ros.bag import bag_topics, iter_messages
from actionmap_teleop.ros.params import load_yaml_parameters
from actionmap_teleop.study.layout import participant_dir
from actionmap_teleop.study.protocol import ProtocolConfig, make_schedule
from actionmap_teleop.study.questionnaire import ScriptedInput
from actionmap_teleop.study.session import (
    SessionOptions,
    TerminalUI,
    grasp_hint,
    run_trial,
    trial_graph,
)

torch.set_num_threads(1)

ANSWERS = {"default": {
    "tlx": dict.fromkeys(("mental", "physical", "temporal", "performance", "effort", "frustration"), 50),
    "likert": dict.fromkeys(("intuitive", "precise", "smooth", "undo", "control"), 4)}}


def test_study_trial_with_the_gripper_scores_a_full_success(tmp_path):
    protocol = ProtocolConfig(maps=("ae",), training_trials=1, testing_trials=0)
    opts = SessionOptions(study_dir=tmp_path / "study", participant=1, protocol=protocol,
                          trial_seconds=90.0, joy="sim_user", scripted=ScriptedInput(ANSWERS),
                          wait_for_enter=False, domain_id=next_domain_id())
    schedule = make_schedule(1, protocol)
    trial = schedule.trials[0]
    assert trial.interface == "mode_switching"
    assert "gripper_button" in [spec.name for spec in trial_graph(opts, trial)]
    button = load_yaml_parameters(config_file("gripper_button.yaml"), "gripper_button")["button"]
    assert f"joystick button {button} (the trigger) closes the gripper" in grasp_hint()
    folder = participant_dir(opts.study_dir, 1)
    folder.root.mkdir(parents=True)
    screen = io.StringIO()
    done = run_trial(opts, folder, schedule, trial, TerminalUI(screen), None)
    shown = screen.getvalue()
    assert done is not None and done.outcome is not None, shown
    story = [line for line in (folder.root / "ros.log").read_text().splitlines()
             if "[sim_user]" in line or "[task_monitor]" in line]  # what the user did, if it failed
    full = {"picked": True, "poured": True, "in_bin": True}
    assert done.outcome["subtasks"] == full, (done.outcome, shown, story)
    assert done.row["outcome"] == "full" and done.row["ended_by"] == "task"
    assert "outcome: full (picked yes, poured yes, in bin yes)" in shown
    bag = folder.bag(trial)
    topics = {"/gripper/command", "/mode_switch/mode", "/cup_state", "/cup_pose", "/joy"}
    assert topics <= set(bag_topics(bag))
    closes = [m.msg.data for m in iter_messages(bag, ["/gripper/command"])]
    assert closes[:2] == [True, False]  # closed on the cup, opened over the bin
    info = [json.loads(m.msg.data) for m in iter_messages(bag, ["/run_info"])]
    assert info[0]["interface"] == "mode_switching" and info[0]["trial"] == 1
