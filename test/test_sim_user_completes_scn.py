"""The greedy simulated user (METHOD §6) completes the cup task with the bundled SCN map.

Full live graph (sim_user -> /joy -> joy_input -> mapper with models/scn.pt -> sim_robot,
gripper_button, task_monitor), real time. The greedy user is a sampling policy on a 2-D
map of a 6-D task, so not every seed succeeds (see docs/results/study_sim); the seeds are
fixed and the test asserts that at least one of them does the whole task.
"""

from __future__ import annotations

import torch
from ros_graph import next_domain_id

from actionmap_teleop.study.simulated import TrialSpec, run_trial

SEEDS = (2, 0)  # tried in order until one does the whole task (both did in our runs)
TIME_LIMIT = 40.0

torch.set_num_threads(1)


def test_greedy_user_does_the_whole_task_with_scn_in_some_trials(tmp_path):
    tried = []
    for seed in SEEDS:
        rec = run_trial(TrialSpec("scn", seed=seed, time_limit=TIME_LIMIT, domain_id=next_domain_id()))
        assert rec.outcome is not None, f"seed {seed}: no outcome; user log {rec.progress.get('log')}"
        tried.append((seed, rec.outcome["subtasks"], rec.progress.get("log")))
        assert rec.outcome["subtasks"]["picked"], tried[-1]  # every seed at least picks the cup up
        if all(rec.outcome["subtasks"].values()):
            return
    raise AssertionError(f"no seed did the whole task: {tried}")
