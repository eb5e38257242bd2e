"""The greedy simulated user completes the cup task with each arm's bundled SCN map.

sim_user -> /joy -> joy_input -> mapper (models/<robot>/scn.pt) -> sim_robot, with the
gripper button and the task monitor, all on the arm (TrialSpec.robot), one lockstep trial
with a fixed seed, as test_sim_user_completes_scn.py does for the Panda: the task monitor's
outcome decides, and no motion node may have held a joint-limit or collision status. One arm
per test, so parallel workers can take them. The seed of each arm is the one its bundled
recording (bags/demo_joy_<robot>, scripts/record_demo_joy_bag.py --robot R) came from.

Only the xArm7 runs here (8 s of sim time, the shortest): the UR5's and the UR10's trials with
these seeds are their bundled recordings, which test_teleop_arm_demo.py replays through the same
graph, and the mode-switching user drives all three (test_sim_user_any_arm.py). Run the others
with `ARMS=ur5,ur10,xarm7` in the environment when the greedy user or an arm's SCN map changes.
"""

from __future__ import annotations

import os

import pytest
from ros_graph import next_domain_id

from actionmap_teleop.study.simulated import TrialSpec, run_trial

SEEDS = {"ur5": 1, "ur10": 1, "xarm7": 1}
ARMS = os.environ.get("ARMS", "xarm7").split(",")
SAFETY_CODES = ("JOINT_LIMIT", "COLLISION_REFUSED")
TIME_LIMIT_S = 60.0
TIMEOUT_S = 900  # a lockstep trial's wall time grows with the machine's load


@pytest.mark.timeout(TIMEOUT_S)
@pytest.mark.parametrize("robot", ARMS)
def test_greedy_user_does_the_whole_task_with_the_arms_scn_map(robot, tmp_path):
    spec = TrialSpec("scn", seed=SEEDS[robot], time_limit=TIME_LIMIT_S, domain_id=next_domain_id(),
                     lockstep=True, robot=robot)
    record = run_trial(spec, tmp_path / "bag")
    log = record.progress.get("log")
    print(f"{robot}: scn {record.outcome and record.outcome['outcome']}, {record.elapsed_s:.1f} s wall "
          f"(ended by {record.ended_by}); status {record.status}")
    assert record.outcome is not None, f"no outcome; user log {log}"
    assert record.outcome["outcome"] == "full", (record.outcome, log)
    assert record.ended_by == "task"
    # In lockstep the outcome's times are the sim's (study.simulated.in_sim_time), not the wall's,
    # which a loaded machine stretches: within the user's time limit, in the order of the task.
    assert record.outcome["clock"] == "sim", record.outcome
    t = record.outcome["times"]
    assert 0 < t["picked"] < t["poured"] < t["in_bin"] <= record.outcome["duration"] < TIME_LIMIT_S, t
    held = {node: [c for c in codes if c in SAFETY_CODES] for node, codes in record.status.items()}
    assert not any(held.values()), record.status
