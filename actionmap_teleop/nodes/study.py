"""`StudyNode`: the study session's own node in each trial's graph (not an executable).

It records the topics as they arrive: streamed to the trial's bag (`start(bag)`, a
BagStreamThread: each message written at once, committed every 0.25 s, so an interrupted
trial keeps its recording) or kept in memory (`start()`, `stop()` returns them). The bag
holds everything needed to replay and render the trial: /joy, /action, the joint velocity
commands, the gripper command, joint states, hand and cup pose, the cup's state, the mode,
the sim's status, the monitor's events and outcome, after a /run_info record. It listens to the
task monitor's events and outcome, starts the monitor's trial when the countdown starts
(its reset-trial service) and ends it when the time is up (its end-trial service, which
publishes the outcome). A participant's reset is the sim's /reset: the monitor sees it,
counts it and scores the attempt after the last reset (actionmap_teleop.task.monitor).
Protocol defaults (maps, trial counts and durations, seed) and the topic/service names are
parameters in config/study.yaml. The `study` command is actionmap_teleop.cli.study.
What it keeps of the trial (counts, the stick, holds, events, outcome) is ROS-free:
actionmap_teleop.ros.trial_log.TrialLog, the node's `log`.
"""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Bool, Float64MultiArray, String
from std_srvs.srv import Trigger

from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.nodes.participant_view import VIEW_QOS, view_message
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.bag import BagStreamThread
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.status import StatusCode, read_status
from actionmap_teleop.ros.throttled_log import ThrottledLogger
from actionmap_teleop.ros.trial_log import TrialLog
from actionmap_teleop.sim.run_log import run_info_message

NODE_NAME = "study"
SHOWN_HOLDS = (StatusCode.COLLISION_REFUSED, StatusCode.JOINT_LIMIT)  # on the experimenter's screen

PARAMS = [
    Param("maps", list, "data-driven maps, randomised and blinded per participant", read_only=True),
    Param("baseline", str, "interface of the first block (not blinded); empty: none", read_only=True),
    Param("training_trials", int, "training trials per interface", (0, 20), True),
    Param("training_s", float, "duration of a training trial (s)", (1.0, 3600.0), True),
    Param("testing_trials", int, "testing trials per interface", (0, 20), True),
    Param("testing_s", float, "duration of a testing trial (s)", (1.0, 3600.0), True),
    Param("seed", int, "randomisation seed of the study (same seed: same schedules)", None, True),
    Param("joy_topic", str, "recorded: joystick input (sensor_msgs/Joy)", read_only=True),
    Param("action_topic", str, "recorded: the map's 2-D input (sensor_msgs/Joy)", read_only=True),
    Param("command_topic", str, "recorded: joint velocity commands (std_msgs/Float64MultiArray)",
          read_only=True),
    Param("gripper_topic", str, "recorded: gripper command (std_msgs/Bool)", read_only=True),
    Param("cup_pose_topic", str, "recorded: the cup's pose (geometry_msgs/PoseStamped)", read_only=True),
    Param("joint_state_topic", str, "recorded: robot joint states (sensor_msgs/JointState)", read_only=True),
    Param("hand_pose_topic", str, "recorded: hand pose (geometry_msgs/PoseStamped)", read_only=True),
    Param("mode_topic", str, "recorded: mode-switching mode (std_msgs/String)", read_only=True),
    Param("cup_state_topic", str, "recorded: the cup's task state (std_msgs/String, JSON)", read_only=True),
    Param("robot_status_topic", str, "recorded: the sim's status (diagnostic_msgs/DiagnosticStatus)",
          read_only=True),
    Param("events_topic", str, "recorded: task monitor events (std_msgs/String, JSON)", read_only=True),
    Param("outcome_topic", str, "recorded: trial outcome (std_msgs/String, JSON)", read_only=True),
    Param("view_topic", str, "out: the blind label and time left, for the participant view (latched)",
          read_only=True),
    Param(
        "end_trial_service", str, "task monitor: end the trial, publish the outcome (Trigger)", read_only=True
    ),
    Param(
        "reset_trial_service",
        str,
        "task monitor: start a new trial, at the countdown's start (Trigger)",
        read_only=True,
    ),
    Param(
        "robot_reset_service",
        str,
        "reset to the home pose, any time in a trial: the sim's (Trigger)",
        read_only=True,
    ),
    Param("service_timeout", float, "wait this long for a service to appear (s)", (0.0, 60.0), True),
    Param(
        "outcome_timeout", float, "wait this long for the outcome after ending a trial (s)", (0.0, 60.0), True
    ),
    Param("dead_zone", float, "a stick within this of centre (every axis) is no input", (0.0, 0.9), True),
    Param("start_wait_s", float, "a trial whose stick does not move this long after 'go' is no_input (s)",
          (1.0, 3600.0), True),
    Param("silence_limit_s", float, "a trial whose joystick goes silent this long is no_input (s)",
          (0.1, 3600.0), True),
]

# Recording keeps every message (the bag is the record), so queues are deep; reliable and
# volatile match the publishers' profiles (CONTROL_QOS, JOY_QOS) and latched ones alike.
RECORD_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# Recorded as they arrive: (type, the topic's parameter, type name, QoS).
RECORDED = (
    (Joy, "joy_topic", "sensor_msgs/msg/Joy", JOY_QOS),
    (Joy, "action_topic", "sensor_msgs/msg/Joy", RECORD_QOS),
    (Float64MultiArray, "command_topic", "std_msgs/msg/Float64MultiArray", RECORD_QOS),
    (Bool, "gripper_topic", "std_msgs/msg/Bool", RECORD_QOS),
    (JointState, "joint_state_topic", "sensor_msgs/msg/JointState", RECORD_QOS),
    (PoseStamped, "hand_pose_topic", "geometry_msgs/msg/PoseStamped", RECORD_QOS),
    (PoseStamped, "cup_pose_topic", "geometry_msgs/msg/PoseStamped", RECORD_QOS),
    (String, "mode_topic", "std_msgs/msg/String", topics.MODE_QOS),
    (String, "cup_state_topic", "std_msgs/msg/String", RECORD_QOS),
    (DiagnosticStatus, "robot_status_topic", "diagnostic_msgs/msg/DiagnosticStatus", RECORD_QOS),
)


class StudyNode(PackageNode):
    """Recorder and task-monitor client of one trial: the ROS shell over `log` (ros.trial_log)."""

    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        self.params = p = declare_parameters(self, PARAMS, f"{NODE_NAME}.yaml", overrides)
        self.log = TrialLog(p["dead_zone"], lambda: self.get_clock().now().nanoseconds)
        self._pending: list = []  # service futures, kept so their results can be read
        for msg_type, key, type_name, qos in RECORDED:
            self.create_subscription(msg_type, p[key], self._recorder(p[key], type_name), qos)
        self.create_subscription(String, p["events_topic"], self._on_event, RECORD_QOS)
        self.create_subscription(String, p["outcome_topic"], self._on_outcome, RECORD_QOS)
        self.view_pub = self.create_publisher(String, p["view_topic"], VIEW_QOS)
        self.end_client = self.create_client(Trigger, p["end_trial_service"])
        self.reset_trial_client = self.create_client(Trigger, p["reset_trial_service"])
        self.robot_reset_client = self.create_client(Trigger, p["robot_reset_service"])

    # --- recording -------------------------------------------------------------------------------
    def start(self, bag=None, info: dict[str, Any] | None = None) -> None:
        """Start recording: streamed to a new bag folder `bag`, or into `log.messages` (bag None).

        info: a /run_info record (JSON) written first, for the render tool.
        """
        self.log.begin(BagStreamThread(bag) if bag is not None else None)
        if info is not None:
            topic, msgtype, text = run_info_message(info)
            self._record(topic, msgtype, String(data=text))
        if self.log.mode is not None:  # latched, so it came before the start: the trial's first mode
            self._record(self.params["mode_topic"], "std_msgs/msg/String", String(data=self.log.mode))
        self.log.recording = True

    def stop(self) -> list[tuple[str, str, int, Any]]:
        """Stop recording (a bag is finished: metadata.yaml); the messages kept in memory."""
        return self.log.end()

    def _record(self, topic: str, type_name: str, msg) -> None:
        # the bag's name in any namespace (analyze reads /joint_states)
        self.log.record(topic, topics.root_name(topic), type_name, msg)

    def _recorder(self, topic: str, type_name: str):
        p, log = self.params, self.log
        kind = next((k for k in ("joy_topic", "robot_status_topic", "joint_state_topic", "mode_topic")
                     if topic == p[k]), None)

        def on_message(msg) -> None:
            if kind == "joy_topic":
                log.on_joy(msg.axes)
            elif kind == "robot_status_topic":
                self._on_robot_status(msg)
            elif kind == "joint_state_topic":
                log.joint_states_received += 1
            elif kind == "mode_topic":
                log.mode = msg.data
            if log.recording:
                self._record(topic, type_name, msg)

        return on_message

    def _on_robot_status(self, msg: DiagnosticStatus) -> None:
        """Track the sim's holds the experimenter should see: refused collisions, joint limits."""
        code, _ = read_status(msg)
        self.log.on_hold(code.name if code in SHOWN_HOLDS else None)
        if not self.log.recording:  # the loop's counts matter during a trial only
            return
        values = {kv.key: kv.value for kv in msg.values}
        if values.get("cycles", "").isdigit() and values.get("late_cycles", "").isdigit():
            self.log.on_cycles(int(values["cycles"]), int(values["late_cycles"]))

    def _on_event(self, msg: String) -> None:
        if not self.log.recording:
            return
        self._record(self.params["events_topic"], "std_msgs/msg/String", msg)
        if not self.log.on_event(msg.data):
            self.throttled.warn("bad-event", f"task event is not a JSON object: {msg.data[:80]!r}")

    def _on_outcome(self, msg: String) -> None:
        if not self.log.recording:
            return
        self._record(self.params["outcome_topic"], "std_msgs/msg/String", msg)
        if not self.log.on_outcome(msg.data):
            self.throttled.warn("bad-outcome",
                f"trial outcome is not a JSON object: {msg.data[:80]!r}; ignored")

    def show(self, label: str, left_s: float, running: bool) -> None:
        """Tell the participant view what to show: the blind label and the time left (nothing else)."""
        self.view_pub.publish(view_message(label, left_s, running))

    # --- services --------------------------------------------------------------------------------
    def monitor_available(self) -> bool:
        return self.end_client.service_is_ready()

    def destroy_node(self) -> None:
        if self.log.stream is not None:
            self.log.stream.close()
        super().destroy_node()

    def request_reset(self) -> bool:
        """Ask the robot to go back to the home pose (the task monitor counts it as a reset)."""
        if not self.robot_reset_client.service_is_ready():
            self.throttled.warn("reset-unavailable",
                f"reset requested but {self.robot_reset_client.srv_name} is not available")
            return False
        self._pending.append(self.robot_reset_client.call_async(Trigger.Request()))
        self.log.resets += 1
        return True

    def request_start(self) -> bool:
        """Start the task monitor's trial now (so its clock matches the countdown); False if it has none."""
        if not self.reset_trial_client.service_is_ready():
            return False
        self._pending.append(self.reset_trial_client.call_async(Trigger.Request()))
        return True

    def request_end(self):
        """Ask the task monitor to end the trial (it then publishes the outcome); the future or None."""
        if not self.end_client.service_is_ready():
            return None
        future = self.end_client.call_async(Trigger.Request())
        self._pending.append(future)
        return future
