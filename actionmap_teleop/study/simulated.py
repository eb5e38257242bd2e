"""One simulated-user trial through the full live graph, recorded to a rosbag2 bag.

The graph (one rclpy context, one executor, a fresh one per trial so every trial starts at
the home pose with a full cup): sim_user -> /joy -> joy_input -> mapper (a learned map) or
mode_switch -> sim_robot, plus gripper_button (the grasp button), task_monitor (scoring)
and the study's recorder node (StudyNode: /joy, /joint_states, /hand_pose, the mode, the
cup state, the sim's status, the task events and the outcome go to the bag, after a
/run_info record naming the interface, for the `render` tool) and the trial watch (how long
each motion node held each status code, from /diagnostics: TrialRecord.status). The graph
is actionmap_teleop.graph's `live_loop`, the same as `teleop`'s and the study's, so a trial
runs exactly what a person would drive. `TrialSpec.robot` puts the whole loop on another arm
(graph.live_loop's `robot`; the bag's /run_info names it, so `render` draws that arm).

A trial ends when the task monitor publishes an outcome by itself (the cup stands in the
bin), or `time_limit` + `settle` s after the start (the user stops at `time_limit`; the
monitor's end-trial service then scores it), or a little after the user finished (plan
done: the cup had time to fall).
"""

from __future__ import annotations

import bisect
import contextlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from actionmap_teleop.graph import (
    LEARNED_MAPS,
    MODE_SWITCHING,
    PANDA,
    Interface,
    JoySource,
    LiveGraph,
    NodeSpec,
    live_loop,
    sim_tick_s,
)
from actionmap_teleop.resources import config_file
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.params import load_yaml_parameters

INTERFACES = (MODE_SWITCHING, *LEARNED_MAPS)  # in study order: the baseline first
SETTLE_S = 2.0  # after the user lets go: a released cup falls, the monitor sees it land


@dataclass(frozen=True)
class TrialSpec:
    interface: str  # one of INTERFACES
    seed: int
    time_limit: float = 90.0  # s of user time
    model: str | None = None  # a map file instead of the bundled models/<interface>.pt
    allow_list: str | None = None  # trusted digests for `model`
    user_overrides: dict[str, Any] = field(default_factory=dict)  # sim_user parameters
    domain_id: int | None = None
    lockstep: bool = False  # a learned map in lockstep (graph.live_loop): times are the sim's
    sim: dict[str, Any] = field(default_factory=dict)  # sim_robot parameters, e.g. {"dynamics": True}
    robot: str = PANDA  # the arm of every node (a bundled profile's name or a profile file)


@dataclass
class TrialRecord:
    spec: TrialSpec
    outcome: dict[str, Any] | None  # the task monitor's outcome JSON (None: none came)
    progress: dict[str, Any]  # the sim user's last progress report
    events: list[dict[str, Any]]
    elapsed_s: float
    ended_by: str  # task | user_done | time
    messages: int  # written to the bag
    bag: str
    status: dict[str, Any] = field(default_factory=dict)  # {node: {code: {"s", "n"}}} from /diagnostics


def _progress_listener(node, topic: str):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    box: dict[str, Any] = {}
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

    def on(msg: String) -> None:
        with contextlib.suppress(json.JSONDecodeError):
            box.update(json.loads(msg.data))

    node.create_subscription(String, topic, on, qos)
    return box


def user_overrides(spec: TrialSpec) -> dict[str, Any]:
    """The simulated user's parameters: its strategy, and for a learned map the same map file."""
    interface = Interface(spec.interface, spec.model, spec.allow_list)
    user: dict[str, Any] = {"seed": spec.seed, "time_limit": spec.time_limit}
    if not interface.learned:
        user["strategy"] = "mode_switching"
    else:
        mapper = load_yaml_parameters(config_file("mapper.yaml"), "mapper")
        user.update(strategy="greedy_map", speed_scale=float(mapper["speed_scale"]),
                    zero_offset=bool(mapper["zero_offset"]), **interface.model_overrides())
    return {**user, **spec.user_overrides}


def trial_graph(spec: TrialSpec) -> list[NodeSpec]:
    """The trial's nodes: the live loop with gripper, task monitor, recorder, trial watch (the
    status tally) and the simulated user."""
    interface = Interface(spec.interface, spec.model, spec.allow_list)
    return live_loop(interface, JoySource("sim_user", overrides=user_overrides(spec)),
                     gripper=True, task_monitor=True, recorder={}, trial_watch=True, lockstep=spec.lockstep,
                     sim=spec.sim, robot=spec.robot)


def _string(text: str):
    from std_msgs.msg import String

    return String(data=text)


LOCKSTEP_WALL_FACTOR = 10.0  # a lockstep trial may take this many times its user time in wall time


def sim_times(stamps: list[float], outcome: dict, dt: float) -> dict:
    """A lockstep run's times in the sim's: ticks (hand poses, one per tick, stamped in wall
    time) between the trial's start and each event, times dt."""
    def ticks_until(t: float) -> int:
        return bisect.bisect_right(stamps, t) - bisect.bisect_right(stamps, outcome["t_start"])

    times = {k: None if v is None else ticks_until(outcome["t_start"] + v) * dt
             for k, v in outcome.get("times", {}).items()}
    return {"sim_s": ticks_until(outcome["t_end"]) * dt, "sim_times": times}


def in_sim_time(outcome: dict | None, messages: list, dt: float) -> dict | None:
    """A lockstep trial's outcome with its times on the sim's clock: the task monitor stamps
    events by the wall clock, which a loaded machine stretches; one joint state per sim tick
    counts the sim's time (sim_times). The wall-clock figures stay as wall_duration, wall_times."""
    if outcome is None or "t_start" not in outcome or "t_end" not in outcome:
        return outcome
    stamps = [t_ns * 1e-9 for topic, _, t_ns, _ in messages if topic == topics.root_name(topics.JOINT_STATES)]
    sim = sim_times(stamps, outcome, dt)
    return {**outcome, "duration": sim["sim_s"], "times": sim["sim_times"],
            "wall_duration": outcome.get("duration"), "wall_times": outcome.get("times"), "clock": "sim"}


def run_trial(spec: TrialSpec, bag: Path | str | None = None, quiet: bool = True,
              namespace: str = "/") -> TrialRecord:
    """Run one trial (in real time, or in lockstep on the sim's clock), every node in `namespace`
    (graph.LiveGraph's; not a TrialSpec field: the spec is the trial's cache key in eval/); write
    its bag to `bag` (a new folder) unless None."""
    from actionmap_teleop.ros.bag import write_messages
    from actionmap_teleop.sim.run_log import run_info_message

    with LiveGraph(trial_graph(spec), domain_id=spec.domain_id, quiet=quiet, hold=("sim_user",),
                   namespace=namespace) as graph:
        study, user = graph["study"], graph["sim_user"]
        progress = _progress_listener(study, "sim_user/progress")
        graph.discover()
        graph.spin_until(study.monitor_available, 5.0)
        study.start()
        started = study.request_start()  # the monitor's trial starts now (and resets the robot)
        graph.spin_for(0.1)
        graph.start("sim_user")  # the user's clock (time_limit) starts with the trial
        start = time.monotonic()
        clock = user.now if spec.lockstep else time.monotonic  # the user's (the sim's) or the wall's
        wall_limit = (spec.time_limit + SETTLE_S) * (LOCKSTEP_WALL_FACTOR if spec.lockstep else 1.0)
        ended_by, done_at, t0 = "time", None, clock()
        while clock() - t0 < spec.time_limit + SETTLE_S and time.monotonic() - start < wall_limit:
            graph.spin_once(0.01)
            if study.log.outcome is not None:
                ended_by = "task"
                break
            if user.user.finished and done_at is None:
                done_at = clock()
            if done_at is not None and clock() - done_at > SETTLE_S:
                ended_by = "user_done" if user.user.why_finished == "plan done" else "time"
                break
        elapsed = time.monotonic() - start
        if study.log.outcome is None and started:
            study.request_end()
            graph.spin_until(lambda: study.log.outcome is not None, 3.0)
        graph.spin_for(0.1)  # the last progress report
        messages = study.stop()
        watch = graph["trial_watch"]
        watch.tally.close(watch.now())
        outcome = study.log.outcome
        if spec.lockstep:
            outcome = in_sim_time(outcome, messages, sim_tick_s(spec.sim))
        record = TrialRecord(spec, outcome, dict(progress) or user.progress(), list(study.log.events),
                             elapsed, ended_by, 0, "", watch.tally.summary())
    if bag is not None and messages:
        bag = Path(bag)
        bag.parent.mkdir(parents=True, exist_ok=True)
        info = {"interface": spec.interface, "source": "study_sim", "seed": spec.seed, "robot": spec.robot}
        if spec.lockstep:  # one joint state per sim tick: render plays it on the sim's clock
            info["tick_s"] = sim_tick_s(spec.sim)
        info = run_info_message(info)
        record.messages = write_messages(bag, [(*info[:2], messages[0][2], _string(info[2])), *messages],
                                         overwrite=True)
        record.bag = str(bag)
    return record
