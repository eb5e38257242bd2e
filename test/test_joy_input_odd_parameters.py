"""joy_input accepts odd but possible settings with a WARN naming the parameter and the sane
range: |scale| > 10 or max_action_norm > 10 (the maps' actions are in the unit disc), at
start-up and on a live change (`ros2 param set`); sane values give no such WARN, and
impossible ones are still refused."""

from __future__ import annotations

from fault_support import RosoutLog
from rclpy.parameter import Parameter
from ros_graph import RosGraph

from actionmap_teleop.nodes.joy_input import JoyInputNode


def test_odd_scale_and_norm_warn_at_start_up(record_property):
    with RosGraph() as g:
        log = RosoutLog(g.node("log_probe"))
        g.add(JoyInputNode(context=g.context, overrides={"scale": [1e9, 1e9], "max_action_norm": 1e6}))
        assert g.spin_until(lambda: len(log.warnings("joy_input", "sane range")) >= 2, 5.0), log.lines()
        g.spin_for(0.3)
        scale = log.warnings("joy_input", "parameter scale")
        norm = log.warnings("joy_input", "parameter max_action_norm")
        assert len(scale) == 1 and "1000000000.0" in scale[0] and "-10 to 10" in scale[0], scale
        assert len(norm) == 1 and "1000000.0" in norm[0] and "unit disc" in norm[0], norm
        record_property("observed", "scale [1e9, 1e9], max_action_norm 1e6 accepted with one WARN each "
                                    "('outside the sane range -10 to 10', '... 0.001 to 10')")


def test_odd_live_change_warns_and_sane_values_do_not(record_property):
    with RosGraph() as g:
        log = RosoutLog(g.node("log_probe"))
        node = g.add(JoyInputNode(context=g.context))
        g.spin_for(0.5)
        assert log.warnings("joy_input", "sane range") == []  # the defaults are sane
        assert node.set_parameters([Parameter("scale", value=[2.0, -50.0])])[0].successful
        assert node.set_parameters([Parameter("max_action_norm", value=20.0)])[0].successful
        assert node.set_parameters([Parameter("scale", value=[1.5, 1.5])])[0].successful  # sane again
        assert g.spin_until(lambda: len(log.warnings("joy_input", "sane range")) >= 2, 5.0), log.lines()
        g.spin_for(0.3)
        odd = log.warnings("joy_input", "sane range")
        assert len(odd) == 2, odd
        assert "scale" in odd[0] and "-50.0" in odd[0] and "max_action_norm" in odd[1], odd
        assert list(node.mapping.scale) == [1.5, 1.5] and node.mapping.max_norm == 20.0  # accepted
        refused = node.set_parameters([Parameter("max_action_norm", value=1e7)])[0]  # beyond the range
        assert not refused.successful and node.mapping.max_norm == 20.0
        record_property("observed", "live scale [2, -50] and max_action_norm 20: one WARN each; back to "
                                    "[1.5, 1.5]: none; 1e7 (beyond the range): refused")
