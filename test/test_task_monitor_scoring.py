"""TaskMonitor's rules on hand-made snapshots: sub-tasks, attempts after resets, the start grace,
mode switches (repeats are not), the automatic end, and snapshot validation."""

import json

import pytest

from actionmap_teleop.task.monitor import MonitorConfig, TaskMonitor, grade
from actionmap_teleop.task.snapshot import TaskSnapshot


def snap(t, held=False, location="blue_box", clearance=0.0, contents=None, resets=0):
    return TaskSnapshot(
        t=t,
        cup="cup",
        position=(0.5, -0.25, 0.15),
        quaternion=(1.0, 0.0, 0.0, 0.0),
        tilt=0.0,
        held=held,
        location=location,
        clearance=clearance,
        contents=contents if contents is not None else {"cup": 1.0},
        resets=resets,
    )


def test_grade():
    assert grade({"picked": True, "poured": True, "in_bin": True}) == "full"
    assert grade({"picked": True, "poured": False, "in_bin": False}) == "partial"
    assert grade({"picked": False, "poured": False, "in_bin": False}) == "failure"


def test_a_grasp_that_does_not_lift_is_not_a_pick():
    m = TaskMonitor()
    m.start(0.0)
    assert m.update(snap(1.0, held=True, location="hand", clearance=0.01)) == []
    assert [e.name for e in m.update(snap(1.1, held=True, location="hand", clearance=0.03))] == ["cup_picked"]


def test_a_reset_starts_a_new_attempt_and_is_counted():
    m = TaskMonitor()
    m.start(0.0)
    m.update(snap(0.5))
    m.update(snap(2.0, held=True, location="hand", clearance=0.1))
    events = m.update(snap(3.0, resets=1))  # the sim was reset: the cup is back on the box
    assert [e.name for e in events] == ["reset"] and events[0].data["count"] == 1
    outcome = m.end(4.0)
    assert outcome.outcome == "failure" and outcome.resets == 1 and outcome.times["picked"] is None


def test_resets_in_the_start_grace_are_set_up():
    m = TaskMonitor(MonitorConfig(start_grace=1.0))
    m.start(10.0)
    m.update(snap(10.1, resets=4))  # the counter as the trial finds it
    assert m.update(snap(10.5, resets=5)) == []  # the experimenter's reset right at the start
    assert [e.name for e in m.update(snap(12.0, resets=6))] == ["reset"]
    assert m.end(13.0).resets == 1


def test_mode_switches_count_changes_only():
    m = TaskMonitor()
    m.mode("xy", 0.0)  # known before the trial: its starting mode
    assert m.start(0.0)[0].data["mode"] == "xy"
    assert m.mode("xy", 1.0) == []  # the latched topic repeats itself
    assert m.mode("xz", 2.0)[0].data == {"trial": 1, "mode": "xz", "previous": "xy", "count": 1}
    m.mode("xz", 3.0)
    m.mode("yz", 4.0)
    assert m.end(5.0).mode_switches == 2


def test_binned_cup_ends_the_trial_and_end_is_idempotent():
    m = TaskMonitor(MonitorConfig(pour_fraction=0.5))
    m.start(0.0)
    m.update(snap(1.0, held=True, location="hand", clearance=0.2))
    events = m.update(
        snap(
            2.0,
            held=True,
            location="hand",
            clearance=0.2,
            contents={"cup": 0.4, "red_container": 0.5, "table": 0.1},
        )
    )
    assert [e.name for e in events] == ["contents_poured"] and events[0].data["fraction"] == 0.5
    events = m.update(
        snap(3.0, location="green_bin", contents={"cup": 0.4, "red_container": 0.5, "table": 0.1})
    )
    assert [e.name for e in events] == ["cup_released", "cup_in_bin"]
    assert m.should_end() == "cup_in_bin"
    outcome = m.end(3.0, "cup_in_bin")
    assert outcome.outcome == "full" and outcome.spilled_fraction == pytest.approx(0.1)
    assert m.end(9.0) is outcome and m.update(snap(4.0, resets=3)) == []
    doc = json.loads(outcome.to_json())
    assert doc["subtasks"] == {"picked": True, "poured": True, "in_bin": True} and doc["duration"] == 3.0


def test_max_duration_ends_the_trial():
    m = TaskMonitor(MonitorConfig(max_duration=5.0))
    m.start(0.0)
    m.update(snap(4.9))
    assert m.should_end() is None
    m.update(snap(5.0))
    assert m.should_end() == "max_duration"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("not json", "not JSON"),
        ("[1, 2]", "JSON object"),
        ('{"t": 1}', "lacks the field"),
        (snap(1.0).to_json().replace('"clearance":0.0', '"clearance":NaN'), "finite"),
        (snap(1.0).to_json().replace('"position":[0.5,-0.25,0.15]', '"position":[1,2]'), "3/4"),
    ],
)
def test_bad_snapshots_are_refused(text, message):
    with pytest.raises(ValueError, match=message):
        TaskSnapshot.from_json(text)


def test_snapshot_round_trip():
    s = snap(1.25, held=True, location="hand", clearance=0.3, contents={"cup": 0.25, "red_container": 0.75})
    assert TaskSnapshot.from_json(s.to_json()) == s
