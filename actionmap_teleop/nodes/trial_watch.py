"""`TrialWatchNode`: the task monitor's client and a status tally for a run (not an executable).

`teleop` adds it to its graph: `request_start` starts the monitor's trial (its reset-trial
service: the robot goes home, the clock starts), `request_end` ends it (its end-trial
service, which publishes the outcome); `outcome` is the last outcome on /task/outcome and
`events` the task events. From /diagnostics (every node that commands motion puts its
status there, a new code at once) it tallies how long each node held each status code
(ros.status.StatusTally): a joint-limit stall or a refused collision shows up there.
"""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import String
from std_srvs.srv import Trigger

from actionmap_teleop.nodes.task_monitor import EVENTS_QOS, OUTCOME_QOS
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.messages import parse_json_message
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.status import StatusTally, read_status

NODE_NAME = "trial_watch"
RESET_TRIAL_SERVICE = "task_monitor/reset_trial"  # config/task_monitor.yaml's ~/reset_trial
END_TRIAL_SERVICE = "task/end_trial"
EVENTS_TOPIC = topics.TASK_EVENTS
OUTCOME_TOPIC = topics.TASK_OUTCOME


class TrialWatchNode(PackageNode):
    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.outcome: dict[str, Any] | None = None
        self.events: list[dict[str, Any]] = []
        self.tally = StatusTally()
        self._pending: list = []
        self.create_subscription(String, EVENTS_TOPIC, self._on_event, EVENTS_QOS)
        self.create_subscription(String, OUTCOME_TOPIC, self._on_outcome, OUTCOME_QOS)
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, topics.STATUS_QOS)
        self.reset_trial = self.create_client(Trigger, RESET_TRIAL_SERVICE)
        self.end_trial = self.create_client(Trigger, END_TRIAL_SERVICE)

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_event(self, msg: String) -> None:
        doc = parse_json_message(msg.data)
        if doc is not None:
            self.events.append(doc)

    def _on_outcome(self, msg: String) -> None:
        doc = parse_json_message(msg.data)
        if doc is not None:
            self.outcome = doc

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        # /diagnostics is one topic for the whole system: tally only this graph's namespace
        # (a status is named by its node's fully qualified name), not an arm beside it.
        t, namespace = self.now(), self.get_namespace()
        for status in msg.status:
            if (status.name.rpartition("/")[0] or "/") != namespace:
                continue
            code, _ = read_status(status)
            if code is not None:
                self.tally.add(status.name, code, t)

    def monitor_available(self) -> bool:
        return self.reset_trial.service_is_ready() and self.end_trial.service_is_ready()

    def request_start(self) -> bool:
        """Start the monitor's trial now (it resets the robot); False if the monitor is not there."""
        if not self.reset_trial.service_is_ready():
            return False
        self.outcome, self.events = None, []
        self._pending.append(self.reset_trial.call_async(Trigger.Request()))
        return True

    def request_end(self) -> bool:
        """Ask the monitor to end the trial (it publishes the outcome); False if it is not there."""
        if not self.end_trial.service_is_ready():
            return False
        self._pending.append(self.end_trial.call_async(Trigger.Request()))
        return True
