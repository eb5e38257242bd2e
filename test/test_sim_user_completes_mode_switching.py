"""The mode-switching simulated user completes the cup task through the full live graph.

sim_user -> /joy -> mode_switch -> sim_robot (+ gripper_button, task_monitor, the recorder),
one trial with a fixed seed in lockstep (one Joy per sim tick, one command per Joy: the same
run however loaded the machine); the task monitor's outcome decides. The real-time
mode-switching user is driven by test_teleop_main_job.py and the study tests.
"""

from __future__ import annotations

from ros_graph import next_domain_id

from actionmap_teleop.study.simulated import TrialSpec, run_trial


def test_mode_switching_user_does_the_whole_task(tmp_path):
    record = run_trial(TrialSpec("mode_switching", seed=0, time_limit=60.0, domain_id=next_domain_id(),
                                 lockstep=True),
                       tmp_path / "bag")
    assert record.outcome is not None, f"no outcome; user log {record.progress.get('log')}"
    assert record.outcome["subtasks"] == {"picked": True, "poured": True, "in_bin": True}, (
        record.outcome, record.progress.get("log"))
    assert record.outcome["mode_switches"] >= 4  # it really had to switch (translation and rotation)
    assert record.progress["gripper_presses"] == 2
    assert record.messages > 0 and (tmp_path / "bag" / "metadata.yaml").exists()
