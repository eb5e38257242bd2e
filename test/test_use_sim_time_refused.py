"""`use_sim_time` is refused in every node, with the reason: the package runs on the wall clock
(its timeouts compare stamps with it and nothing publishes /clock), so sim time would freeze the
timers. `ros2 param set /mapper use_sim_time true` is refused and the mapper keeps ticking;
`-p use_sim_time:=true` stops a node at start-up with one FATAL line."""

from __future__ import annotations

from pathlib import Path

from diagnostic_msgs.msg import DiagnosticStatus
from fault_support import trusted_manifest
from ros2_cli import NodeProcess, requires_ros2, ros2
from ros_graph import RosGraph

from actionmap_teleop.ros import topics

STARTUP_S = 90.0  # torch + the model on a busy 2-core machine


@requires_ros2
def test_ros2_param_set_use_sim_time_is_refused_and_the_mapper_keeps_ticking(tmp_path: Path) -> None:
    with RosGraph() as g:
        statuses: list[DiagnosticStatus] = []
        g.node("probe").create_subscription(DiagnosticStatus, "/mapper/status", statuses.append,
                                            topics.STATUS_QOS)
        mapper = NodeProcess("mapper", g.domain_id, "-p", f"model_manifest:={trusted_manifest(tmp_path)}")
        try:
            assert g.spin_until(lambda: mapper.has("loaded SCN map") and statuses, STARTUP_S), mapper.output
            answer = ros2(g, "param", "set", "/mapper", "use_sim_time", "true")
            assert "Setting parameter failed" in answer and "wall clock" in answer, answer
            assert "/clock" in answer, answer
            assert "Boolean value is: False" in ros2(g, "param", "get", "/mapper", "use_sim_time")
            seen = len(statuses)
            assert g.spin_until(lambda: len(statuses) > seen + 5, 10.0), "the mapper stopped ticking"
            assert mapper.proc.poll() is None, mapper.output
        finally:
            mapper.stop()


def test_use_sim_time_true_at_start_up_is_one_fatal_line() -> None:
    with RosGraph() as g:
        node = NodeProcess("joy_input", g.domain_id, "-p", "use_sim_time:=true")
        try:
            assert node.finish(60.0) == 1, node.output
        finally:
            node.stop()
    fatal = [line for line in node.lines if "[FATAL]" in line]
    assert len(fatal) == 1 and "Traceback" not in node.output, node.output
    assert "use_sim_time" in fatal[0] and "wall clock" in fatal[0], fatal[0]
