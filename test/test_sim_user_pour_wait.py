"""The simulated user waits at the pour while the contents still leave the cup, and goes on
`pour_wait` s after they stop: on a loaded machine the sim runs behind real time and a fixed
wait on the user's (wall) clock left a quarter of the contents in the cup (a CI run)."""

from __future__ import annotations

from actionmap_teleop.sim_user.plan import PlanConfig, PlanTracker, cup_task_plan
from actionmap_teleop.task.snapshot import IN_CUP, TaskSnapshot


def _snapshot(t: float, in_cup: float) -> TaskSnapshot:
    return TaskSnapshot(t=t, cup="cup", position=(0.5, 0.0, 0.3), quaternion=(1.0, 0.0, 0.0, 0.0), tilt=1.4,
                        held=True, location="held", clearance=0.1,
                        contents={IN_CUP: in_cup, "red_container": 1.0 - in_cup})


def test_the_user_waits_while_it_pours_then_goes_on() -> None:
    config = PlanConfig()
    plan = cup_task_plan(config=config)
    names = [target.name for target in plan]
    tracker = PlanTracker(plan, config)
    tracker._goto(names.index("pour"), 0.0)  # as if the user had carried the cup over the container
    pour = tracker.target
    tracker.update(0.0, pour.position, pour.rotation, _snapshot(0.0, 1.0), fingers_closed=True)
    assert tracker.phase == "pour"
    step = 0.75 * config.pour_wait  # a slow pour: a little more leaves the cup every `step` s
    for k in range(1, 6):
        t, left = k * step, 1.0 - 0.1 * k
        for dt in (0.0, 0.5 * step, 0.99 * step):
            tracker.update(t + dt, pour.position, pour.rotation, _snapshot(t + dt, left), fingers_closed=True)
            assert tracker.phase == "pour" and tracker.target.name == "pour", (t + dt, tracker.log)
    assert t > 2 * config.pour_wait  # far past a fixed wait
    stopped = t  # nothing more leaves the cup from here on
    tracker.update(stopped + 0.99 * config.pour_wait, pour.position, pour.rotation,
                   _snapshot(stopped + 0.99 * config.pour_wait, left), fingers_closed=True)
    assert tracker.phase == "pour"
    tracker.update(stopped + config.pour_wait, pour.position, pour.rotation,
                   _snapshot(stopped + config.pour_wait, left), fingers_closed=True)
    assert tracker.target.name == "untilt" and "poured (50% left)" in tracker.log[-1][1], tracker.log


def test_the_user_goes_on_once_the_cup_is_empty() -> None:
    config = PlanConfig()
    plan = cup_task_plan(config=config)
    tracker = PlanTracker(plan, config)
    tracker._goto([target.name for target in plan].index("pour"), 0.0)
    pour = tracker.target
    tracker.update(0.0, pour.position, pour.rotation, _snapshot(0.0, 1.0), fingers_closed=True)
    empty = _snapshot(0.5, config.empty_fraction)
    tracker.update(0.5, pour.position, pour.rotation, empty, fingers_closed=True)
    assert tracker.target.name == "untilt"
