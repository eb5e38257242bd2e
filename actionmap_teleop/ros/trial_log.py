"""What the study's node keeps of one trial's messages, ROS-free (nodes/study.py is its ROS
shell; it lives here, below the nodes, since study/ sits above the graph it runs).

`TrialLog` counts what arrives (a first Joy: the source is live; a first joint state: the sim
is up), tracks the stick (the last Joy, the last one beyond the dead zone, whether it left
the dead zone while recording), the interface's mode, the sim's holds the experimenter should
see, and the task monitor's events and outcome (JSON). While recording, every message goes to
the trial's bag stream (written at once) or into `messages` (no bag), counted per topic.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from typing import Any, Protocol

from actionmap_teleop.ros.messages import parse_json_message

Message = tuple[str, str, int, Any]  # (bag topic name, type name, stamp ns, message)


class Stream(Protocol):
    """Where a recording goes as it runs (ros.bag.BagStreamThread)."""

    error: BaseException | None

    def write(self, topic: str, type_name: str, stamp_ns: int, msg: Any) -> None: ...

    def close(self) -> None: ...


class TrialLog:
    """The trial's recording and what the session reads of it (see the module's docstring)."""

    def __init__(self, dead_zone: float, now_ns: Callable[[], int]) -> None:
        self.dead_zone = dead_zone
        self.now_ns = now_ns  # the stamp of a recorded message (the node's clock)
        self.recording = False
        self.messages: list[Message] = []  # start() without a bag
        self.stream: Stream | None = None  # start(bag)
        self.recorded: dict[str, int] = {}  # topic -> messages recorded in this trial
        self.joy_received = 0  # Joy messages since start-up, recording or not: the source is live
        self.joint_states_received = 0  # the sim is up
        self.mode: str | None = None  # the interface's current mode (mode switching)
        self.events: list[dict[str, Any]] = []
        self.outcome: dict[str, Any] | None = None
        self.outcomes_received = 0
        self.resets = 0
        self.last_joy_at = 0.0  # time.monotonic() of the last Joy message
        self.last_deflection_at = 0.0  # ... of the last Joy with an axis beyond the dead zone
        self.deflected = False  # the stick left the dead zone while recording
        self.holds: dict[str, int] = {}  # robot status code name -> times it began while recording
        self.hold: tuple[str, float] | None = None  # the current hold (code name, since), if any
        # the sim's (cycles, late cycles) counts in its first and latest status while recording
        self.cycles_first: tuple[int, int] | None = None
        self.cycles_last: tuple[int, int] | None = None

    def begin(self, stream: Stream | None) -> None:
        """A new trial's recording: to `stream`, or into `messages` (None); its state cleared."""
        self.messages, self.events, self.outcome = [], [], None
        self.outcomes_received = self.resets = 0
        self.recorded, self.holds, self.hold = {}, {}, None
        self.cycles_first = self.cycles_last = None
        self.deflected = False
        self.stream = stream

    def end(self) -> list[Message]:
        """Stop recording (a bag is finished); the messages kept in memory."""
        self.recording = False
        if self.stream is not None:
            self.stream.close()
        return self.messages

    @property
    def message_count(self) -> int:
        return sum(self.recorded.values())

    def record(self, topic: str, bag_name: str, type_name: str, msg: Any) -> None:
        """One message of `topic` into the recording, as `bag_name` (the bag's name in any namespace)."""
        self.recorded[topic] = self.recorded.get(topic, 0) + 1
        if self.stream is not None:
            self.stream.write(bag_name, type_name, self.now_ns(), msg)
        else:
            self.messages.append((bag_name, type_name, self.now_ns(), msg))

    def on_joy(self, axes: Iterable[float]) -> None:
        self.joy_received += 1
        self.last_joy_at = time.monotonic()
        if any(abs(a) > self.dead_zone for a in axes if math.isfinite(a)):
            self.last_deflection_at = self.last_joy_at
            self.deflected = self.deflected or self.recording

    def on_hold(self, name: str | None) -> None:
        """The sim's status: a hold to show (its code's name), or None (no hold)."""
        if name is None:
            self.hold = None
        elif self.hold is None or self.hold[0] != name:
            self.hold = (name, time.monotonic())
            if self.recording:
                self.holds[name] = self.holds.get(name, 0) + 1

    def on_cycles(self, cycles: int, late: int) -> None:
        """The sim's control-loop counts from its status (ros.realtime.CycleMonitor), while recording."""
        if self.recording:
            self.cycles_last = (cycles, late)
            self.cycles_first = self.cycles_first or self.cycles_last

    def loop_timing(self) -> dict[str, int] | None:
        """The sim's cycles and late cycles during the recording (None: under two statuses with counts)."""
        if self.cycles_first is None or self.cycles_last is self.cycles_first:
            return None
        (c0, l0), (c1, l1) = self.cycles_first, self.cycles_last
        return {"cycles": c1 - c0, "late_cycles": l1 - l0}

    def on_event(self, text: str) -> bool:
        """A task monitor event (JSON; kept raw when it is not); False: it was not a JSON object."""
        doc = parse_json_message(text)
        self.events.append(doc if doc is not None else {"raw": text})
        return doc is not None

    def on_outcome(self, text: str) -> bool:
        """The trial's outcome (JSON); False: not a JSON object, ignored."""
        doc = parse_json_message(text)
        if doc is None:
            return False
        self.outcome = doc
        self.outcomes_received += 1
        return True
