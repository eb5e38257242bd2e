"""A Joy button toggles recording of the real sim's joint states: press starts, the next press
stops; holding is no press, nor is a button already held when the node starts. Numbering
continues after what output_dir already holds."""

from __future__ import annotations

from ros_graph import RosGraph
from sensor_msgs.msg import Joy

from actionmap_teleop.data.joint_bags import load_joint_state_bags
from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.nodes.record_demo import RecordDemoNode
from actionmap_teleop.nodes.sim_robot import SimRobotNode

BUTTON = 2


def test_button_toggles_demos_and_numbering_continues(tmp_path) -> None:
    (tmp_path / "demo_004").mkdir()  # e.g. from an earlier session, even a half-written one
    with RosGraph() as g:
        sim = g.add(SimRobotNode(context=g.context))
        rec = g.add(RecordDemoNode(context=g.context, overrides={
            "output_dir": str(tmp_path), "joy_topic": "/joy", "record_button": BUTTON}))
        test = g.node("joy_test")
        joy = test.create_publisher(Joy, "/joy", JOY_QOS)
        assert g.spin_until(lambda: rec.received > 0 and joy.get_subscription_count() > 0, timeout=10.0)

        def press(held: int, seconds: float = 0.1) -> None:
            joy.publish(Joy(axes=[0.0, 0.0], buttons=[0, 1, held]))  # button 1 is someone else's
            g.spin_for(seconds)

        press(1)  # held when first seen: not a press
        press(1)
        assert rec.recording is None
        press(0)
        press(1)  # press: start
        assert rec.recording == "demo_005"
        for _ in range(3):
            press(1)  # still held: no toggle
        assert rec.recording == "demo_005"
        press(0)
        press(1)  # press: stop
        assert rec.recording is None
        press(0)
        press(1)  # and again
        assert rec.recording == "demo_006"
        press(0, 0.2)
        press(1)
        assert rec.recording is None
        assert g.spin_until(lambda: len(rec.saved) == 2, timeout=10.0)
        assert sim is not None

    assert [d.name for d in rec.saved] == ["demo_005", "demo_006"]
    assert all(d.samples >= 20 for d in rec.saved), rec.saved  # >= 0.4 s at 100 Hz
    demos = load_joint_state_bags(tmp_path)
    assert len(demos) == 2
