"""The greedy simulated user (METHOD §6) completes the cup task with the bundled SCN map.

Full live graph (sim_user -> /joy -> joy_input -> mapper with models/scn.pt -> sim_robot,
gripper_button, task_monitor) in lockstep: one Joy per sim tick, one step per command, the
user's clock the sim's, so the run does not depend on the machine's load (run once beside a
busy-loop process: the same /joy, message for message). In real time it did: seeds that
succeeded on an idle machine failed under CI load. The greedy user is a sampling policy on a
2-D map of a 6-D task, so not every seed succeeds (see docs/results/study_sim); seed 1 is the bundled demo's
(scripts/record_demo_joy_bag.py). The real-time user is driven by test_study_gripper_task.py
and test_teleop_main_job.py.
"""

from __future__ import annotations

from pathlib import Path

import torch
from ros_graph import next_domain_id

from actionmap_teleop.study.simulated import TrialSpec, run_trial

SEED, TIME_LIMIT = 1, 40.0

torch.set_num_threads(1)


def trial(tmp_path: Path, name: str):
    spec = TrialSpec("scn", seed=SEED, time_limit=TIME_LIMIT, domain_id=next_domain_id(), lockstep=True)
    return run_trial(spec, tmp_path / name)


def test_greedy_user_does_the_whole_task_with_scn(tmp_path: Path) -> None:
    idle = trial(tmp_path, "idle")
    assert idle.outcome is not None, f"no outcome; user log {idle.progress.get('log')}"
    assert idle.outcome["outcome"] == "full", (idle.outcome, idle.progress.get("log"))
    assert idle.ended_by == "task"
    for node, codes in idle.status.items():  # no joint-limit stall, no refused contact on the way
        assert set(codes) <= {"OK", "VELOCITY_SCALED"}, (node, codes)
