"""A recorded run read back from its rosbag2 bag, as time series the renderer samples.

The bags of `teleop --video`, `study`, `study_sim` and `record_demo` all hold
sensor_msgs/JointState on /joint_states; the others are used where present:

    /cup_state          std_msgs/String JSON (task.snapshot.TaskSnapshot): cup pose, contents
    /joy, /action       sensor_msgs/Joy: the stick (the raw joystick; the map's 2-D input)
    /gripper/command    std_msgs/Bool
    /mode_switch/mode   std_msgs/String: the mode-switching mode
    /sim_robot/status   diagnostic_msgs/DiagnosticStatus: "CODE: reason"
    /task/events        std_msgs/String JSON: the task monitor's events
    /task/outcome       std_msgs/String JSON
    /run_info           std_msgs/String JSON: what recorded the run ({"interface": ..., ...}; "robot":
                        the arm's profile, absent in bags recorded before robot profiles: the Panda)

Times are the bag's log times in seconds from the first joint state. A lockstep run (its
/run_info has "tick_s": one sim step per joint state, see actionmap_teleop.ros.lockstep) is
put on the sim's clock instead: joint state i at i * tick_s, and every other message at the
sim time of its place between two joint states, so a video of it plays at the speed the arm
moved in the sim, not at the speed the machine computed it. Each stream holds its samples in
time order; `at(t)` is the newest sample at or before t (None before the first).
"""

from __future__ import annotations

import json
from bisect import bisect_right
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from actionmap_teleop.ros.bag import (
    JOINT_STATE_TYPE,
    bag_topics,
    iter_messages,
    make_stamp,
    typestore,
    unfinished_storage,
    write_messages,
)

JOINT_STATES = "/joint_states"
CUP_STATE = "/cup_state"
JOY = "/joy"
ACTION = "/action"
GRIPPER = "/gripper/command"
MODE = "/mode_switch/mode"
ROBOT_STATUS = "/sim_robot/status"
TASK_EVENTS = "/task/events"
TASK_OUTCOME = "/task/outcome"
RUN_INFO = "/run_info"
RUN_INFO_TYPE = "std_msgs/msg/String"

OPTIONAL_TOPICS = (CUP_STATE, JOY, ACTION, GRIPPER, MODE, ROBOT_STATUS, TASK_EVENTS, TASK_OUTCOME, RUN_INFO)


@dataclass
class Stream:
    """Samples (t seconds, value) in time order."""

    t: list[float] = field(default_factory=list)
    values: list[Any] = field(default_factory=list)

    def add(self, t: float, value: Any) -> None:
        self.t.append(t)
        self.values.append(value)

    def at(self, t: float) -> Any:
        k = bisect_right(self.t, t)
        return self.values[k - 1] if k else None

    def since(self, t: float, window: float) -> list[tuple[float, Any]]:
        """Samples in (t - window, t]."""
        lo, hi = bisect_right(self.t, t - window), bisect_right(self.t, t)
        return list(zip(self.t[lo:hi], self.values[lo:hi], strict=True))

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class RecordedRun:
    """Joint positions by name over time, and the optional streams of the module docstring."""

    bag: Path
    joint_names: list[str]
    t: np.ndarray  # (T,) s from the first joint state
    positions: np.ndarray  # (T, len(joint_names))
    streams: dict[str, Stream]
    info: dict[str, Any]

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    def joints_at(self, t: float) -> dict[str, float]:
        """Joint positions at t, linearly interpolated between the recorded states."""
        q = np.array([np.interp(t, self.t, self.positions[:, j]) for j in range(len(self.joint_names))])
        return dict(zip(self.joint_names, q.tolist(), strict=True))

    def stream(self, topic: str) -> Stream:
        return self.streams.get(topic, Stream())


def _json(text: str) -> dict[str, Any] | None:
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, TypeError):
        return None
    return doc if isinstance(doc, dict) else None


def _value(topic: str, msgtype: str, msg: Any) -> Any:
    if msgtype == "sensor_msgs/msg/Joy":
        return [float(a) for a in msg.axes], [int(b) for b in msg.buttons]
    if msgtype == "std_msgs/msg/Bool":
        return bool(msg.data)
    if msgtype == "diagnostic_msgs/msg/DiagnosticStatus":
        return str(msg.message)
    if msgtype == "std_msgs/msg/String":
        return str(msg.data) if topic == MODE else _json(str(msg.data))
    return msg


def load_run(bag: str | Path) -> RecordedRun:
    """The run in `bag`; ValueError when it has no joint states to show."""
    bag = Path(bag)
    # An unfinished bag (its writer was killed: no metadata.yaml) is read from its .db3 file.
    if not (bag / "metadata.yaml").is_file() and not unfinished_storage(bag):
        raise FileNotFoundError(f"{bag} is not a rosbag2 bag (no metadata.yaml, no .db3 file)")
    topics = bag_topics(bag)
    if topics.get(JOINT_STATES) != JOINT_STATE_TYPE:
        raise ValueError(f"bag {bag} has no {JOINT_STATE_TYPE} on {JOINT_STATES} "
                         f"(topics: {', '.join(sorted(topics)) or 'none'})")
    names: list[str] = []
    times: list[int] = []
    rows: list[dict[str, float]] = []
    for m in iter_messages(bag, [JOINT_STATES]):
        row = dict(zip(m.msg.name, (float(p) for p in m.msg.position), strict=False))
        if not row:
            continue
        names += [n for n in row if n not in names]
        times.append(m.t_ns)
        rows.append(row)
    if not rows:
        raise ValueError(f"bag {bag} has no joint states with positions")
    t0 = times[0]
    positions = np.full((len(rows), len(names)), np.nan)
    for i, row in enumerate(rows):
        for j, n in enumerate(names):
            positions[i, j] = row.get(n, np.nan)
    for j in range(len(names)):  # a joint missing from some messages holds its last value
        col = positions[:, j]
        ok = np.flatnonzero(~np.isnan(col))
        col[:] = col[ok[np.maximum(np.searchsorted(ok, np.arange(len(col)), "right") - 1, 0)]]
    streams: dict[str, Stream] = {}
    wanted = [t for t in OPTIONAL_TOPICS if t in topics]
    for m in iter_messages(bag, wanted) if wanted else ():
        value = _value(m.topic, m.msgtype, m.msg)
        if value is not None:
            streams.setdefault(m.topic, Stream()).add((m.t_ns - t0) * 1e-9, value)
    info = next((v for v in streams.get(RUN_INFO, Stream()).values if isinstance(v, dict)), {})
    t = (np.array(times) - t0) * 1e-9
    tick = info.get("tick_s")
    if isinstance(tick, (int, float)) and tick > 0 and len(t) > 1:
        streams = {topic: _on_sim_clock(stream, t, tick) for topic, stream in streams.items()}
        t = np.arange(len(t)) * float(tick)
    return RecordedRun(bag, names, t, positions, streams, dict(info))


def _on_sim_clock(stream: Stream, wall: np.ndarray, tick: float) -> Stream:
    """The stream's wall times mapped to the sim's: joint state i (at wall[i]) is i * tick."""
    out = Stream()
    sim = np.arange(len(wall)) * tick
    for when, value in zip(stream.t, stream.values, strict=True):
        out.add(float(np.interp(when, wall, sim)), value)
    return out


def write_joint_run(bag: str | Path, names: list[str], t: np.ndarray, positions: np.ndarray,
                    info: dict[str, Any]) -> Path:
    """A run given as arrays (joint positions (T, len(names)) at times t, s) as a bag that
    load_run and the `render` tool read: /run_info, then /joint_states."""
    types = typestore().types
    t0 = 1_000_000_000_000
    topic, msgtype, text = run_info_message(info)
    messages = [(topic, msgtype, t0, types[RUN_INFO_TYPE](data=text))]
    for seconds, q in zip(t, positions, strict=True):
        stamp = t0 + int(round(float(seconds) * 1e9))
        header = types["std_msgs/msg/Header"](stamp=make_stamp(stamp), frame_id="")
        state = types[JOINT_STATE_TYPE](header=header, name=list(names), position=np.asarray(q, dtype=float),
                                        velocity=np.zeros(0), effort=np.zeros(0))
        messages.append((JOINT_STATES, JOINT_STATE_TYPE, stamp, state))
    write_messages(bag, messages, overwrite=True)
    return Path(bag)


def run_info_message(info: dict[str, Any]) -> tuple[str, str, str]:
    """(topic, msgtype, JSON text) of the /run_info record a recorder adds to its bag."""
    return RUN_INFO, RUN_INFO_TYPE, json.dumps(info, separators=(",", ":"))
