"""A quiet graph (the study's blinding) quietens its nodes' loggers only while it runs: logger
levels belong to the process, and a graph built after it (the next test, the next trial's
graph) logs its INFO lines again. Seen as a full-suite run under pytest-xdist whose record_demo
and sim tests, run after a study test in the same worker, never saw their INFO lines."""

from __future__ import annotations

import rclpy.logging
from fault_support import RosoutLog
from rclpy.logging import LoggingSeverity
from ros_graph import RosGraph

from actionmap_teleop.graph import GRAPH_LOGGERS, LiveGraph, NodeSpec


def test_a_quiet_graph_puts_the_logger_levels_back() -> None:
    rclpy.logging.set_logger_level("mapper", LoggingSeverity.ERROR)  # a level the user chose stays
    try:
        with LiveGraph([NodeSpec("sim_robot")], quiet=True):
            assert {rclpy.logging.get_logger_level(n) for n in GRAPH_LOGGERS} == {LoggingSeverity.WARN}
        assert rclpy.logging.get_logger_level("mapper") == LoggingSeverity.ERROR
        assert rclpy.logging.get_logger_level("sim_robot") == LoggingSeverity.UNSET
    finally:
        rclpy.logging.set_logger_level("mapper", LoggingSeverity.UNSET)

    with RosGraph([NodeSpec("sim_robot")]) as g:
        rosout = RosoutLog(g.node("rosout_probe"))
        assert g.spin_until(lambda: rosout.lines("sim_robot", 20, "Panda sim at"), timeout=10.0), (
            "the sim's start-up INFO line never reached /rosout")
