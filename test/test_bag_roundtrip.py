"""rosbag2 bags written and read back through actionmap_teleop.ros.bag (rosbags, real files)."""

import math

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState, Joy

from actionmap_teleop.ros import bag


def test_joy_bag_round_trip(tmp_path):
    samples = [(1_000_000_000 + 20_000_000 * i, [0.01 * i, -0.5, 1.0], [i % 2, 0, 1]) for i in range(30)]
    assert bag.write_joy_bag(tmp_path / "b", samples) == 30
    assert bag.bag_topics(tmp_path / "b") == {"/joy": bag.JOY_TYPE}
    back = bag.read_joy_bag(tmp_path / "b")
    assert len(back) == 30
    for (t, axes, buttons), s in zip(samples, back, strict=True):
        t_ns, axes_b, buttons_b, stamp = s  # plain tuple unpacking works too
        assert t_ns == t and stamp == t
        assert axes_b == pytest.approx(axes, abs=1e-6)  # float32 in the message
        assert buttons_b == buttons


def test_read_rejects_missing_or_wrong_topic(tmp_path):
    bag.write_joy_bag(tmp_path / "b", [(1, [0.0], [])], topic="/other")
    with pytest.raises(ValueError, match="no topic /joy"):
        bag.read_joy_bag(tmp_path / "b")
    assert len(bag.read_joy_bag(tmp_path / "b", topic="/other")) == 1


def test_overwrite_only_replaces_a_bag(tmp_path):
    path = tmp_path / "b"
    bag.write_joy_bag(path, [(1, [0.0], [])])
    with pytest.raises(Exception, match="exists"):
        bag.write_joy_bag(path, [(1, [0.0], [])])
    bag.write_joy_bag(path, [(5, [1.0], [])], overwrite=True)
    assert bag.read_joy_bag(path)[0].t_ns == 5
    (tmp_path / "not_a_bag").mkdir()
    with pytest.raises(FileExistsError):
        bag.write_joy_bag(tmp_path / "not_a_bag", [(1, [0.0], [])], overwrite=True)


def test_generic_messages_with_rclpy_serialisation(tmp_path):
    """rclpy JointState next to typestore Joy (what a recorder writes); raw bytes back to rclpy."""
    states = []
    for i in range(5):
        js = JointState(name=["a", "b"], position=[0.1 * i, -0.2], velocity=[], effort=[])
        js.header.stamp.sec, js.header.stamp.nanosec = 10, i * 1000
        states.append(("/joint_states", bag.JOINT_STATE_TYPE, 10 * i + 1, js))
    joy = [("/joy", bag.JOY_TYPE, 10 * i + 2, bag.joy_message(10 * i + 2, [0.5], [1])) for i in range(5)]
    merged = [m for pair in zip(states, joy, strict=True) for m in pair]
    assert bag.write_messages(tmp_path / "b", merged) == 10
    assert bag.bag_topics(tmp_path / "b") == {"/joint_states": bag.JOINT_STATE_TYPE, "/joy": bag.JOY_TYPE}

    got = list(bag.iter_messages(tmp_path / "b"))
    assert [m.t_ns for m in got] == sorted(m.t_ns for m in got)  # log-time order across topics
    js_raw = [m for m in bag.iter_raw(tmp_path / "b", ["/joint_states"])]
    assert len(js_raw) == 5
    back = deserialize_message(js_raw[3].msg, JointState)
    assert list(back.name) == ["a", "b"] and math.isclose(back.position[0], 0.3)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (10, 3000)
    typed = [m for m in got if m.topic == "/joint_states"]
    assert bag.stamp_ns(typed[2].msg.header.stamp) == 10 * 1_000_000_000 + 2000
    assert list(bag.iter_messages(tmp_path / "b", ["/nothing"])) == []
    # Raw bytes pass through unchanged into another bag.
    assert bag.write_messages(tmp_path / "copy", bag.iter_raw(tmp_path / "b")) == 10
    assert [m.msg for m in bag.iter_raw(tmp_path / "copy")] == [m.msg for m in bag.iter_raw(tmp_path / "b")]


def test_from_rclpy_matches_rclpy_wire_format():
    """The converted message serialises to what rclpy decodes as the same message."""
    joy = Joy(axes=[0.25, -1.0], buttons=[0, 1, 1])
    joy.header.frame_id, joy.header.stamp.sec = "joy", 7
    data = bytes(bag.typestore().serialize_cdr(bag.from_rclpy(joy), bag.JOY_TYPE))
    assert deserialize_message(data, Joy) == joy
    assert serialize_message(joy)  # rclpy itself can serialise it (sanity)
