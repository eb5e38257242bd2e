"""`task_monitor`: scores trials of the cup task from the sim's cup state.

Subscribes  `snapshot_topic` (std_msgs/String, JSON TaskSnapshot from sim_robot's
            `cup_state_topic`: the cup, its contents, the sim's reset counter) and
            `mode_topic` (std_msgs/String: the interface's mode; changes are mode switches).
Publishes   `events_topic` (std_msgs/String, one JSON object per event:
            {"event": name, "t": s, "trial": n, ...}): trial_started, cup_picked,
            contents_poured (fraction), cup_released (location), cup_in_bin, reset (count),
            mode_switch (mode, previous, count), trial_ended (reason), trial_aborted;
            `outcome_topic` (std_msgs/String, JSON, latched) when a trial ends: outcome
            full | partial | failure, subtasks {picked, poured, in_bin}, completed, missing,
            pour_fraction, spilled_fraction, resets, mode_switches, t_start, t_end, duration,
            times (s from the start to each sub-task), reason.
Services    `end_trial_service` (std_srvs/Trigger): end the running trial and publish its
            outcome (the response's message is the outcome JSON too; after the end it
            repeats the last outcome); `reset_trial_service` (std_srvs/Trigger, default
            `~/reset_trial`): reset the robot (`robot_reset_service`, unless empty) and start a
            new trial; a running trial is dropped (a trial_aborted event, no outcome).

Trials are numbered from `first_trial` (the study passes its own trial number, so the
events' "trial" field is the study's). When reset_trial resets the robot, the set-up reset
is known exactly (the last cup state's reset counter + 1): every later reset is counted,
however soon after the start (the study counts the participant's resets the same way).

A trial also ends by itself when the cup stands in the bin (`end_when_binned`) or after
`max_duration` s (0: never). Times are the sim's stamps (snapshots) and this node's clock
(services). The scoring is actionmap_teleop.task.monitor (see there: sub-tasks, attempts,
resets); a bad or stale snapshot stream gets a throttled warning and is never scored.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from std_srvs.srv import Trigger

from actionmap_teleop.ros import topics
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.runner import run_node
from actionmap_teleop.ros.throttled_log import ThrottledLogger
from actionmap_teleop.task.monitor import MonitorConfig, TaskEvent, TaskMonitor
from actionmap_teleop.task.snapshot import TaskSnapshot

NODE_NAME = "task_monitor"

EVENTS_QOS = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE
)
OUTCOME_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)  # a late logger gets the last one

PARAMS = [
    Param("snapshot_topic", str, "the sim's cup state in (std_msgs/String, JSON)", read_only=True),
    Param("mode_topic", str, "interface mode in (std_msgs/String, latched)", read_only=True),
    Param("events_topic", str, "sub-task events out (std_msgs/String, JSON)", read_only=True),
    Param("outcome_topic", str, "trial outcome out (std_msgs/String, JSON, latched)", read_only=True),
    Param(
        "end_trial_service", str, "end the trial and publish its outcome (std_srvs/Trigger)", read_only=True
    ),
    Param(
        "reset_trial_service", str, "reset the robot, start a new trial (std_srvs/Trigger)", read_only=True
    ),
    Param(
        "robot_reset_service",
        str,
        "the sim's reset (std_srvs/Trigger); empty: reset_trial leaves it",
        read_only=True,
    ),
    Param("start_on_launch", bool, "start the first trial at start-up", read_only=True),
    Param("first_trial", int, "number of the first trial (events' and outcome's \"trial\")", (1, 100000),
          read_only=True),
    Param("pour_target", str, "the object the contents are poured into", read_only=True),
    Param("bin", str, "the object the cup is dropped into", read_only=True),
    Param(
        "lift_height",
        float,
        "held cup this high above the surface under it: picked up (m)",
        (0.0, 0.5),
        read_only=True,
    ),
    Param(
        "pour_fraction",
        float,
        "fraction of the contents in the pour target: poured",
        (0.01, 1.0),
        read_only=True,
    ),
    Param("end_when_binned", bool, "end the trial when the cup stands in the bin", read_only=True),
    Param(
        "max_duration", float, "end the trial after this long (s); 0: never", (0.0, 36000.0), read_only=True
    ),
    Param(
        "start_grace",
        float,
        "resets this soon after a trial starts are set-up, not counted (s)",
        (0.0, 10.0),
        read_only=True,
    ),
    Param(
        "snapshot_timeout",
        float,
        "warn when no cup state came for this long in a trial (s)",
        (0.05, 60.0),
        read_only=True,
    ),
]


class TaskMonitorNode(PackageNode):
    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        self.params = p = declare_parameters(self, PARAMS, f"{NODE_NAME}.yaml", overrides)
        self.monitor = TaskMonitor(
            MonitorConfig(
                pour_target=p["pour_target"],
                bin=p["bin"],
                lift_height=p["lift_height"],
                pour_fraction=p["pour_fraction"],
                end_when_binned=p["end_when_binned"],
                max_duration=p["max_duration"],
                start_grace=p["start_grace"],
            )
        )
        self.monitor.trial = p["first_trial"] - 1
        self.rejected = 0  # snapshots that could not be read
        self._last_resets: int | None = None  # the sim's reset counter in the last cup state
        self._last_snapshot_s: float | None = None
        self.events_pub = self.create_publisher(String, p["events_topic"], EVENTS_QOS)
        self.outcome_pub = self.create_publisher(String, p["outcome_topic"], OUTCOME_QOS)
        self.create_subscription(String, p["snapshot_topic"], self._on_snapshot, topics.STATUS_QOS)
        self.create_subscription(String, p["mode_topic"], self._on_mode, topics.MODE_QOS)
        self.create_service(Trigger, p["end_trial_service"], self._on_end_trial)
        self.create_service(Trigger, p["reset_trial_service"], self._on_reset_trial)
        self.robot_reset = (
            self.create_client(Trigger, p["robot_reset_service"]) if p["robot_reset_service"] else None
        )
        self.create_timer(0.5, self._check_stream)
        if p["start_on_launch"]:
            self._emit(self.monitor.start(self._now()))
        self.get_logger().info(
            f"scoring {p['snapshot_topic']} (+ modes {p['mode_topic']}) -> {p['events_topic']}, "
            f"{p['outcome_topic']}; pour into {p['pour_target']} (>= {p['pour_fraction']:g}), "
            f"drop in {p['bin']}"
        )

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _emit(self, events: list[TaskEvent]) -> None:
        for event in events:
            self.events_pub.publish(String(data=event.to_json()))
            self.get_logger().info(f"task event: {event.to_json()}")

    def _finish(self, t: float, reason: str) -> str:
        self._emit([self.monitor.event("trial_ended", t, reason=reason)])
        outcome = self.monitor.end(t, reason)
        text = outcome.to_json()
        self.outcome_pub.publish(String(data=text))
        self.get_logger().info(f"trial {outcome.trial}: {outcome.outcome} ({reason}); {text}")
        return text

    # --- inputs ----------------------------------------------------------------------------------
    def _on_snapshot(self, msg: String) -> None:
        try:
            snap = TaskSnapshot.from_json(msg.data)
        except ValueError as err:
            self.rejected += 1
            self.throttled.warn("bad-cup-state", f"ignored a bad cup state: {err}")
            return
        self._last_snapshot_s = self._now()
        self._last_resets = snap.resets
        if not self.monitor.running:
            return
        self._emit(self.monitor.update(snap))
        reason = self.monitor.should_end()
        if reason:
            self._finish(snap.t, reason)

    def _on_mode(self, msg: String) -> None:
        self._emit(self.monitor.mode(msg.data, self._now()))

    def _check_stream(self) -> None:
        if not self.monitor.running:
            return
        limit = self.params["snapshot_timeout"]
        last = self._last_snapshot_s
        if last is None or self._now() - last > limit:
            self.throttled.warn("no-cup-state",
                f"no cup state on {self.params['snapshot_topic']} for {limit:g} s: the trial is not being "
                "scored (is sim_robot running with cup_object set?)", period_s=5.0)

    # --- services --------------------------------------------------------------------------------
    def _on_end_trial(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.monitor.running:
            response.success, response.message = True, self._finish(self._now(), "end_trial")
        elif self.monitor.outcome is not None:
            response.success, response.message = True, self.monitor.outcome.to_json()
        else:
            response.success, response.message = False, "no trial has been started"
        return response

    def _on_reset_trial(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        now = self._now()
        if self.monitor.running:
            dropped = self.monitor.end(now, "reset_trial")
            self._emit([self.monitor.event("trial_aborted", now, outcome=dropped.to_dict())])
        robot, base = "", None
        if self.robot_reset is not None:
            if self.robot_reset.service_is_ready():
                self.robot_reset.call_async(Trigger.Request())
                robot = "robot reset requested; "
                if self._last_resets is not None:  # the set-up reset is the next one
                    base = self._last_resets + 1
            else:
                robot = f"no robot reset service {self.params['robot_reset_service']}; "
                self.get_logger().warn(robot.rstrip("; "))
        self._emit(self.monitor.start(now, resets_base=base))
        response.success = True
        response.message = f"{robot}trial {self.monitor.trial} started"
        return response


def main(args: list[str] | None = None) -> int:
    return run_node(TaskMonitorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
