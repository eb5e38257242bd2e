"""mapper, mode_switch and sim_robot publish their status on /diagnostics too
(diagnostic_msgs/DiagnosticArray, as diagnostic_updater does: about once a second and at
once on a change of level or code), the same DiagnosticStatus as on their ~/status, so
diagnostic_aggregator and rqt_robot_monitor see them, halts included."""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fault_support import RECORD_QOS, Feeder, StatusLog, mapper_overrides
from ros_graph import RosGraph

from actionmap_teleop.nodes.mapper import MapperNode
from actionmap_teleop.nodes.mode_switch import ModeSwitchNode
from actionmap_teleop.nodes.sim_robot import SimRobotNode
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.status import DIAGNOSTICS_PERIOD_S, HARDWARE_ID, LEVELS, StatusCode, read_status

NODES = ("/mapper", "/mode_switch", "/sim_robot")


class DiagnosticsLog:
    """(monotonic arrival, the array, its one status) of every /diagnostics message."""

    def __init__(self, node) -> None:
        self.entries: list[tuple[float, DiagnosticArray, DiagnosticStatus]] = []
        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on, RECORD_QOS)

    def _on(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            self.entries.append((time.monotonic(), msg, status))

    def of(self, name: str, since: float = 0.0) -> list[DiagnosticStatus]:
        return [s for t, _, s in self.entries if s.name == name and t >= since]

    def last_code(self, name: str) -> StatusCode | None:
        statuses = self.of(name)
        return read_status(statuses[-1])[0] if statuses else None


def test_motion_nodes_report_on_diagnostics_like_on_their_status(tmp_path) -> None:
    with RosGraph() as g:
        g.add(SimRobotNode(context=g.context))
        g.add(MapperNode(context=g.context, overrides=mapper_overrides(tmp_path)))
        g.add(ModeSwitchNode(context=g.context))
        node = g.node("monitor")
        diagnostics = DiagnosticsLog(node)
        status = {name: StatusLog(node, f"{name}/status") for name in NODES}
        feed = Feeder(node)  # the action only: the joint states come from the sim
        feed.send_state = False
        feed.axes = [0.0, 0.0]  # stick centred: the mapper runs (OK), the arm stays put

        def agree() -> bool:
            return all(status[n].last() is not None and diagnostics.last_code(n) == status[n].last()
                       for n in NODES)

        assert g.spin_until(lambda: agree() and status["/mapper"].last() == StatusCode.OK, 10.0), \
            {n: (diagnostics.last_code(n), status[n].last()) for n in NODES}

        # Steady codes: about one message a second per node, not one per control period.
        t0 = time.monotonic()
        g.spin_for(3.0)
        for name in NODES:
            steady = diagnostics.of(name, t0)
            assert 3.0 / DIAGNOSTICS_PERIOD_S - 1 <= len(steady) <= 3.0 / DIAGNOSTICS_PERIOD_S + 2, \
                (name, len(steady))
            assert len(status[name].codes(t0)) > 2 * len(steady), name  # ~/status keeps its own rate
            assert {read_status(s)[0] for s in steady} <= set(status[name].codes(t0)), name
        assert agree()

        for _, array, msg in diagnostics.entries:
            code = read_status(msg)[0]
            assert len(array.status) == 1 and array.header.stamp.sec > 0
            assert msg.name in NODES and msg.hardware_id == HARDWARE_ID
            assert code is not None and msg.level == LEVELS[code]
            assert {kv.key for kv in msg.values} >= {"code", "halted", "cycles", "late_cycles"}

        # A halt (the action goes stale) is on /diagnostics at once, not at the next heartbeat.
        feed.send_action = False
        stopped = time.monotonic()
        assert g.spin_until(lambda: diagnostics.last_code("/mapper") == StatusCode.STALE_INPUT, 1.0), \
            [read_status(s)[0] for s in diagnostics.of("/mapper", stopped)]
        stale = StatusCode.STALE_INPUT
        halt = next(s for s in diagnostics.of("/mapper", stopped) if read_status(s)[0] == stale)
        assert halt.level == DiagnosticStatus.STALE
        assert {kv.key: kv.value for kv in halt.values}["halted"] == "true"
        # The same message as the first STALE_INPUT on ~/status (one publish call sends both).
        assert g.spin_until(lambda: status["/mapper"].last() == stale, 1.0)
        first = next(r for t, c, r in status["/mapper"].entries if t >= stopped and c == stale)
        assert read_status(halt)[1] == first
        # With no command any more, the sim holds: its COMMAND_TIMEOUT shows there too.
        assert g.spin_until(lambda: diagnostics.last_code("/sim_robot") == StatusCode.COMMAND_TIMEOUT, 1.5)
        arrival = next(t for t, _, s in diagnostics.entries
                       if t >= stopped and s.name == "/mapper" and read_status(s)[0] == stale)
        assert arrival - stopped < 0.6, "the halt waited for the heartbeat"
