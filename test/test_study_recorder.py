"""StudyNode: records only while a trial runs, parses the monitor's JSON, calls its services."""

from __future__ import annotations

import json

from ros_graph import RosGraph
from std_msgs.msg import String
from std_srvs.srv import Trigger

from actionmap_teleop.nodes.study import StudyNode
from actionmap_teleop.study.protocol import TESTING, Trial
from actionmap_teleop.study.session import format_status


def test_records_parses_and_calls_services() -> None:
    with RosGraph() as g:
        study = g.add(StudyNode(context=g.context))
        helper = g.node("monitor_contract")  # speaks the task monitor's topics and services
        events = helper.create_publisher(String, "/task/events", 10)
        outcome = helper.create_publisher(String, "/task/outcome", 10)
        calls: list[str] = []

        def service(name):
            def handle(request, response):
                calls.append(name)
                response.success = True
                return response

            return handle

        helper.create_service(Trigger, "/task/end_trial", service("end"))
        helper.create_service(Trigger, "/task_monitor/reset_trial", service("start"))
        helper.create_service(Trigger, "/reset", service("robot_reset"))
        assert g.spin_until(
            lambda: (
                study.monitor_available()
                and outcome.get_subscription_count() > 0
                and events.get_subscription_count() > 0
            )
        )

        events.publish(String(data=json.dumps({"event": "ignored_before_start"})))
        g.spin_for(0.2)
        assert study.log.events == [] and study.log.messages == []

        study.start()
        assert study.request_start() and study.request_reset() and study.request_end() is not None
        assert g.spin_until(lambda: len(calls) == 3)
        assert sorted(calls) == ["end", "robot_reset", "start"] and study.log.resets == 1
        events.publish(String(data=json.dumps({"event": "cup_picked", "t": 1.0})))
        events.publish(String(data="not json"))
        outcome.publish(String(data="[1, 2]"))  # JSON but not an object: ignored
        assert g.spin_until(lambda: len(study.log.events) == 2)
        g.spin_for(0.1)
        assert study.log.outcome is None
        outcome.publish(String(data=json.dumps({"outcome": "partial", "subtasks": {"picked": True}})))
        assert g.spin_until(lambda: study.log.outcome is not None)
        assert study.log.outcome["outcome"] == "partial" and study.log.events == [
            {"event": "cup_picked", "t": 1.0},
            {"raw": "not json"},
        ]
        recorded = study.stop()
        assert [t for t, *_ in recorded].count("/task/outcome") == 2  # the bag keeps even what was ignored
        assert [t for t, *_ in recorded].count("/task/events") == 2


def test_countdown_line_shows_only_the_label() -> None:
    trial = Trial(7, "scl", "B", 3, TESTING, 3, 180.0)
    line = format_status(trial, 4, 161.2, 1, "cup_picked")
    assert line == "interface B | trial 3/4 (testing) | 02:42 left | resets 1 | last: cup_picked"
    assert "scl" not in line.lower()
