"""One simulated-user trial through the full live graph, recorded to a rosbag2 bag.

The graph (one rclpy context, one executor, a fresh one per trial so every trial starts at
the home pose with a full cup): sim_user -> /joy -> joy_input -> mapper (a learned map) or
mode_switch -> sim_robot, plus gripper_button (the grasp button), task_monitor (scoring)
and the study's recorder node (StudyNode: /joy, /joint_states, /hand_pose, the mode, the
task events and the outcome go to the bag). The interface nodes are `teleop`'s
(`_interface_nodes`), so a trial runs exactly what a person would drive.

A trial ends when the task monitor publishes an outcome by itself (the cup stands in the
bin), or `time_limit` + `settle` s after the start (the user stops at `time_limit`; the
monitor's end-trial service then scores it), or a little after the user finished (plan
done: the cup had time to fall).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

LEARNED = ("scn", "scn_loss", "scl", "ae", "ae_loss")
MODE_SWITCHING = "mode_switching"
INTERFACES = (MODE_SWITCHING, *LEARNED)
GRAPH_LOGGERS = ("sim_robot", "mapper", "joy_input", "mode_switch", "gripper_button", "task_monitor",
                 "study", "sim_user")
DISCOVERY_S = 0.5  # let the nodes find each other before the trial starts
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


def build_graph(spec: TrialSpec, context) -> list:
    """The trial's nodes (the recorder is the one named `study`); destroys what it made on error."""
    from actionmap_teleop.cli.teleop import _interface_nodes
    from actionmap_teleop.nodes.gripper_button import GripperButtonNode
    from actionmap_teleop.nodes.sim_robot import SimRobotNode
    from actionmap_teleop.nodes.sim_user import SimUserNode
    from actionmap_teleop.nodes.study import StudyNode
    from actionmap_teleop.nodes.task_monitor import TaskMonitorNode
    from actionmap_teleop.resources import config_file
    from actionmap_teleop.ros.params import load_yaml_parameters

    if spec.interface not in INTERFACES:
        raise ValueError(f"unknown interface {spec.interface!r}; expected one of {', '.join(INTERFACES)}")
    user = {"seed": spec.seed, "time_limit": spec.time_limit}
    if spec.interface == MODE_SWITCHING:
        user["strategy"] = "mode_switching"
    else:
        mapper = load_yaml_parameters(config_file("mapper.yaml"), "mapper")
        user.update(strategy="greedy_map", speed_scale=float(mapper["speed_scale"]),
                    zero_offset=bool(mapper["zero_offset"]))
        if spec.model:
            user["model"] = spec.model
        else:
            user["default_model"] = f"{spec.interface}.pt"
        if spec.allow_list:
            user["model_allow_list"] = spec.allow_list
    user.update(spec.user_overrides)
    nodes: list = []
    try:
        nodes.append(SimRobotNode(context=context))
        args = argparse.Namespace(map=spec.interface, model=spec.model, allow_list=spec.allow_list)
        nodes += _interface_nodes(args, context)
        nodes.append(GripperButtonNode(context=context))
        nodes.append(TaskMonitorNode(context=context, overrides={"start_on_launch": False}))
        nodes.append(StudyNode(context=context))
        nodes.append(SimUserNode(context=context, overrides=user))
    except BaseException:
        for node in nodes:
            node.destroy_node()
        raise
    return nodes


def run_trial(spec: TrialSpec, bag: Path | str | None = None, quiet: bool = True) -> TrialRecord:
    """Run one trial in real time; write its bag to `bag` (a new folder) unless None."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.logging import LoggingSeverity

    from actionmap_teleop.joy.bag import write_messages
    from actionmap_teleop.nodes.study import wait_until

    if quiet:
        for name in GRAPH_LOGGERS:
            rclpy.logging.set_logger_level(name, LoggingSeverity.WARN)
    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=spec.domain_id)
    nodes: list = []
    try:
        nodes = build_graph(spec, context)
        study = next(n for n in nodes if n.get_name() == "study")
        user = next(n for n in nodes if n.get_name() == "sim_user")
        progress = _progress_listener(study, "/sim_user/progress")
        executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            if node is not user:
                executor.add_node(node)
        wait_until(executor, lambda: False, DISCOVERY_S)
        wait_until(executor, study.monitor_available, 5.0)
        study.start()
        started = study.request_start()  # the monitor's trial starts now (and resets the robot)
        wait_until(executor, lambda: False, 0.1)
        executor.add_node(user)  # the user's clock (time_limit) starts with the trial
        start = time.monotonic()
        ended_by, done_at = "time", None
        while time.monotonic() - start < spec.time_limit + SETTLE_S:
            executor.spin_once(timeout_sec=0.01)
            if study.outcome is not None:
                ended_by = "task"
                break
            if user.user.finished and done_at is None:
                done_at = time.monotonic()
            if done_at is not None and time.monotonic() - done_at > SETTLE_S:
                ended_by = "user_done" if user.user.why_finished == "plan done" else "time"
                break
        elapsed = time.monotonic() - start
        if study.outcome is None and started:
            study.request_end()
            wait_until(executor, lambda: study.outcome is not None, 3.0)
        wait_until(executor, lambda: False, 0.1)  # the last progress report
        messages = study.stop()
        record = TrialRecord(spec, study.outcome, dict(progress) or user.progress(), list(study.events),
                             elapsed, ended_by, 0, "")
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=context)
    if bag is not None and messages:
        bag = Path(bag)
        bag.parent.mkdir(parents=True, exist_ok=True)
        record.messages = write_messages(bag, messages, overwrite=True)
        record.bag = str(bag)
    return record
