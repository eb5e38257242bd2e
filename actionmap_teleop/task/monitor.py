"""Scoring one trial of the cup task from scene snapshots: sub-task events and the outcome.

The sub-tasks, in the order the task asks for them (their events in brackets):
- `picked` (`cup_picked`): the cup is held and its lowest point is `lift_height` above the surface
  under it (so a grasp that never lifts does not count);
- `poured` (`contents_poured`): at least `pour_fraction` of the contents landed in `pour_target`;
- `in_bin` (`cup_in_bin`): the cup, let go, stands in `bin`.
Outcome: `full` (all three), `partial` (some; `completed` and `missing` say which) or
`failure` (none). Sub-tasks are latched within an attempt; a robot reset (the sim's
reset counter went up) puts the cup back, full, so it starts a new attempt: the outcome
scores the last attempt and counts the resets; resets within `start_grace` s of the
trial's start are the experimenter setting up and are not counted. Mode switches are changes of the mode
label (the mode topic is latched and repeated, so repeats are not switches).

Events are dicts `{"event": name, "t": s, "trial": n, ...}` (see TaskEvent); times are
the snapshots' (the sim's clock) and, in the outcome, also seconds since the trial began.
No ROS here: `task_monitor` is the ROS wrapper, and `score_snapshots` scores a recorded run.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, field

from actionmap_teleop.task.snapshot import FALLING, IN_CUP, TaskSnapshot

SUBTASKS: tuple[str, ...] = ("picked", "poured", "in_bin")
FULL, PARTIAL, FAILURE = "full", "partial", "failure"


@dataclass(frozen=True)
class MonitorConfig:
    pour_target: str = "red_container"
    bin: str = "green_bin"
    lift_height: float = 0.02  # m above the surface under the held cup: picked up
    pour_fraction: float = 0.75  # of the contents in the pour target: poured
    end_when_binned: bool = True  # the trial is over once the cup stands in the bin
    max_duration: float = 0.0  # s; 0: no limit
    start_grace: float = 1.0  # s: resets this soon after the start belong to the set-up

    def __post_init__(self) -> None:
        if not 0.0 < self.pour_fraction <= 1.0:
            raise ValueError(f"pour_fraction must be in (0, 1], got {self.pour_fraction}")
        if not self.lift_height >= 0.0:
            raise ValueError(f"lift_height must be >= 0, got {self.lift_height}")
        if not self.max_duration >= 0.0:
            raise ValueError(f"max_duration must be >= 0, got {self.max_duration}")
        if not self.start_grace >= 0.0:
            raise ValueError(f"start_grace must be >= 0, got {self.start_grace}")


@dataclass(frozen=True)
class TaskEvent:
    name: str
    t: float
    data: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"event": self.name, "t": self.t, **self.data}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), separators=(",", ":"))


@dataclass(frozen=True)
class TrialOutcome:
    trial: int
    outcome: str  # full | partial | failure
    subtasks: dict[str, bool]
    pour_fraction: float  # contents in the pour target at the end
    spilled_fraction: float  # contents landed anywhere else
    resets: int
    mode_switches: int
    t_start: float
    t_end: float
    times: dict[str, float | None]  # s since the trial began at which each sub-task was done
    reason: str  # why the trial ended

    @property
    def completed(self) -> list[str]:
        return [s for s in SUBTASKS if self.subtasks[s]]

    @property
    def missing(self) -> list[str]:
        return [s for s in SUBTASKS if not self.subtasks[s]]

    def to_dict(self) -> dict:
        return {
            "trial": self.trial,
            "outcome": self.outcome,
            "subtasks": dict(self.subtasks),
            "completed": self.completed,
            "missing": self.missing,
            "pour_fraction": self.pour_fraction,
            "spilled_fraction": self.spilled_fraction,
            "resets": self.resets,
            "mode_switches": self.mode_switches,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "duration": self.t_end - self.t_start,
            "times": dict(self.times),
            "reason": self.reason,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), separators=(",", ":"))


def grade(subtasks: dict[str, bool]) -> str:
    done = sum(bool(subtasks.get(s)) for s in SUBTASKS)
    return FULL if done == len(SUBTASKS) else PARTIAL if done else FAILURE


class TaskMonitor:
    """Feed it `start`, then snapshots (`update`) and mode labels (`mode`); `end` scores.

    Every call returns the events it produced. Snapshots of a trial that has ended (or
    before `start`) are ignored. `end` is idempotent: a second call returns the same outcome.
    """

    def __init__(self, config: MonitorConfig | None = None) -> None:
        self.config = config or MonitorConfig()
        self.trial = 0
        self.running = False
        self.outcome: TrialOutcome | None = None
        self._mode: str | None = None
        self._last: TaskSnapshot | None = None

    # --- trial -----------------------------------------------------------------------------------
    def start(self, t: float, resets_base: int | None = None) -> list[TaskEvent]:
        """Begin a new trial at time t (the current mode, if known, is its starting mode).

        resets_base: the sim's reset counter once the trial's own set-up is done (the caller
        asked for that reset: last counter + 1). Every reset beyond it is counted, however
        soon; snapshots before the set-up reset landed are not scored. None: not known, the
        first snapshot's counter is the base and a reset within `start_grace` s is the set-up.
        """
        self.trial += 1
        self.running = True
        self.outcome = None
        self.t_start = float(t)
        self._resets_base: int | None = resets_base  # the sim's counter when the trial began
        self._base_known = resets_base is not None
        self.resets = 0
        self.mode_switches = 0
        self._new_attempt()
        self._was_held = False
        self._last = None
        return [self.event("trial_started", t, mode=self._mode)]

    def _new_attempt(self) -> None:
        self.done: dict[str, float | None] = dict.fromkeys(SUBTASKS)
        self._pour = 0.0
        self._spilled = 0.0

    def should_end(self) -> str | None:
        """Why the running trial is over by itself (the cup is in the bin, time is up), or None."""
        if not self.running or self._last is None:
            return None
        if self.config.end_when_binned and self.done["in_bin"] is not None:
            return "cup_in_bin"
        if self.config.max_duration > 0 and self._last.t - self.t_start >= self.config.max_duration:
            return "max_duration"
        return None

    def end(self, t: float, reason: str = "end_trial") -> TrialOutcome:
        if self.outcome is not None:
            return self.outcome
        if not self.running:
            raise RuntimeError("no trial has been started")
        self.running = False
        subtasks = {s: self.done[s] is not None for s in SUBTASKS}
        self.outcome = TrialOutcome(
            trial=self.trial,
            outcome=grade(subtasks),
            subtasks=subtasks,
            pour_fraction=self._pour,
            spilled_fraction=self._spilled,
            resets=self.resets,
            mode_switches=self.mode_switches,
            t_start=self.t_start,
            t_end=float(t),
            times={s: (None if v is None else v - self.t_start) for s, v in self.done.items()},
            reason=reason,
        )
        return self.outcome

    # --- inputs ----------------------------------------------------------------------------------
    def mode(self, label: str, t: float) -> list[TaskEvent]:
        """The interface's current mode (repeats are not switches)."""
        previous, self._mode = self._mode, str(label)
        if not self.running or previous is None or previous == self._mode:
            return []
        self.mode_switches += 1
        return [self.event("mode_switch", t, mode=self._mode, previous=previous, count=self.mode_switches)]

    def update(self, snap: TaskSnapshot) -> list[TaskEvent]:
        if not self.running:
            return []
        c = self.config
        events: list[TaskEvent] = []
        if self._resets_base is None:
            self._resets_base = snap.resets
        if self._base_known and snap.resets < self._resets_base:
            return events  # the set-up reset has not landed yet: what came before it is not the trial's
        if self._base_known and self._last is None:
            self._new_attempt()  # the first snapshot after the set-up reset
        if (not self._base_known and snap.resets > self._resets_base + self.resets
                and snap.t - self.t_start <= c.start_grace):
            self._resets_base = snap.resets - self.resets  # the set-up's reset: the trial starts after it
            self._new_attempt()
        resets = snap.resets - self._resets_base
        if resets > self.resets:
            self.resets = resets
            self._new_attempt()
            self._was_held = False
            events.append(self.event("reset", snap.t, count=self.resets))
        self._last = snap
        self._pour = snap.fraction(c.pour_target)
        self._spilled = sum(
            (v for k, v in snap.contents.items() if k not in (IN_CUP, FALLING, c.pour_target)), 0.0
        )
        if self._was_held and not snap.held:
            events.append(self.event("cup_released", snap.t, location=snap.location))
        self._was_held = snap.held
        if self.done["picked"] is None and snap.held and snap.clearance >= c.lift_height:
            self.done["picked"] = snap.t
            events.append(self.event("cup_picked", snap.t))
        if self.done["poured"] is None and self._pour >= c.pour_fraction - 1e-9:
            self.done["poured"] = snap.t
            events.append(self.event("contents_poured", snap.t, fraction=self._pour))
        if self.done["in_bin"] is None and not snap.held and snap.location == c.bin:
            self.done["in_bin"] = snap.t
            events.append(self.event("cup_in_bin", snap.t, fraction=self._pour))
        return events

    def event(self, name: str, t: float, **data) -> TaskEvent:
        """An event of the current trial (for callers that add their own, like trial_ended)."""
        return TaskEvent(name, float(t), {"trial": self.trial, **data})


def score_snapshots(
    snapshots: Iterable[TaskSnapshot],
    modes: Iterable[tuple[float, str]] = (),
    config: MonitorConfig | None = None,
) -> tuple[list[TaskEvent], TrialOutcome]:
    """Score a recorded run as one trial: from the first snapshot's time to the last's (or to
    when it ended by itself). `modes` are (t, label) pairs, merged in time order."""
    snaps = list(snapshots)
    if not snaps:
        raise ValueError("no snapshots to score")
    monitor = TaskMonitor(config)
    pending = sorted(modes, key=lambda m: m[0])
    events = monitor.start(snaps[0].t)
    k = 0
    for snap in snaps:
        while k < len(pending) and pending[k][0] <= snap.t:
            events += monitor.mode(pending[k][1], pending[k][0])
            k += 1
        events += monitor.update(snap)
        reason = monitor.should_end()
        if reason:
            return events + [monitor.event("trial_ended", snap.t, reason=reason)], monitor.end(snap.t, reason)
    end = snaps[-1].t
    return events + [monitor.event("trial_ended", end, reason="end_of_run")], monitor.end(end, "end_of_run")
