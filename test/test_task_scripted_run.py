"""The task in the sim, scored: a scripted run of the cup task (data/scripted_demos.py) played in
PandaSim with the gripper closing at the grasp and opening over the bin scores full success; the
same run without the pour scores partial; one that never grasps scores failure."""

import numpy as np
import pytest

from actionmap_teleop.data.scripted_demos import make_cup_demos
from actionmap_teleop.sim.panda_sim import PandaSim
from actionmap_teleop.task.monitor import score_snapshots
from actionmap_teleop.task.scripted import GripperSchedule, gripper_schedule, play, without_pour

PERIOD = 0.01


@pytest.fixture(scope="module")
def demo():
    demos, _ = make_cup_demos(1, seed=0, sample_period=PERIOD, pour_range_deg=(85.0, 85.0))
    return demos.trajectories[0]


@pytest.fixture(scope="module")
def cup_xy():
    return np.array(PandaSim().scene.object("cup").position[:2])


def names(events):
    return [e.name for e in events]


def test_perfect_scripted_run_scores_full_success(demo, cup_xy):
    sim = PandaSim()
    schedule = gripper_schedule(demo, cup_xy)
    assert schedule.close_at is not None and schedule.open_at > schedule.close_at
    snaps = play(sim, demo, PERIOD, schedule)
    start_z = snaps[0].position[2]
    held = [s for s in snaps if s.held]
    assert held, "the cup was never grasped"
    assert max(s.position[2] for s in held) > start_z + 0.15  # carried, not just touched
    assert max(s.tilt for s in held) > np.radians(80.0)  # tilted with the hand to pour
    end = snaps[-1]
    assert end.fraction("red_container") > 0.8
    assert end.location == "green_bin" and not end.held
    assert end.clearance == pytest.approx(0.0, abs=1e-9)  # standing on the bin's floor
    events, outcome = score_snapshots(snaps)
    assert outcome.outcome == "full", outcome.to_json()
    assert outcome.subtasks == {"picked": True, "poured": True, "in_bin": True}
    assert outcome.pour_fraction == pytest.approx(end.fraction("red_container"))
    assert outcome.spilled_fraction == 0.0 and outcome.resets == 0 and outcome.mode_switches == 0
    order = [n for n in names(events) if n in ("cup_picked", "contents_poured", "cup_released", "cup_in_bin")]
    assert order == ["cup_picked", "contents_poured", "cup_released", "cup_in_bin"]
    times = outcome.times
    assert 0 < times["picked"] < times["poured"] < times["in_bin"] == outcome.t_end - outcome.t_start


def test_run_without_the_pour_scores_partial(demo, cup_xy):
    joints = without_pour(demo)
    assert len(joints) < len(demo) - 100  # the tilted samples are gone
    snaps = play(PandaSim(), joints, PERIOD, gripper_schedule(joints, cup_xy))
    end = snaps[-1]
    assert end.location == "green_bin" and end.fraction("cup") == 1.0  # dropped in the bin, still full
    _, outcome = score_snapshots(snaps)
    assert outcome.outcome == "partial"
    assert outcome.completed == ["picked", "in_bin"] and outcome.missing == ["poured"]
    assert outcome.pour_fraction == 0.0


def test_run_that_never_grasps_scores_failure(demo):
    snaps = play(PandaSim(), demo, PERIOD, GripperSchedule(None, None))
    assert not any(s.held for s in snaps)
    end = snaps[-1]
    assert end.location == "blue_box" and end.fraction("cup") == 1.0  # untouched
    events, outcome = score_snapshots(snaps)
    assert outcome.outcome == "failure" and outcome.completed == []
    assert names(events) == ["trial_started", "trial_ended"]
