"""load_joint_state_bags refuses clearly: no bags, a bag without the topic (or of another type),
fewer than 2 usable samples, a joint no message carries."""

from __future__ import annotations

import numpy as np
import pytest

from actionmap_teleop.data.joint_bags import load_joint_state_bags
from actionmap_teleop.robot.panda import ARM_JOINTS
from actionmap_teleop.ros import bag

T0 = 5_000_000_000


def joint_state(t_ns: int, names, positions) -> object:
    types = bag.typestore().types
    header = types["std_msgs/msg/Header"](stamp=bag.make_stamp(t_ns), frame_id="")
    return types[bag.JOINT_STATE_TYPE](
        header=header, name=list(names), position=np.asarray(positions, dtype=np.float64),
        velocity=np.zeros(0), effort=np.zeros(0),
    )


def write_states(path, positions, names=ARM_JOINTS, topic="/joint_states") -> None:
    bag.write_messages(path, [
        (topic, bag.JOINT_STATE_TYPE, T0 + i * 10**7, joint_state(T0 + i * 10**7, names, p))
        for i, p in enumerate(positions)
    ])


def test_no_bags(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_joint_state_bags(tmp_path / "missing")
    (tmp_path / "empty" / "demo_000").mkdir(parents=True)  # a half-written bag has no metadata.yaml
    with pytest.raises(FileNotFoundError, match="no rosbag2 bag"):
        load_joint_state_bags(tmp_path / "empty")
    with pytest.raises(FileNotFoundError, match="no rosbag2 bag"):
        load_joint_state_bags([])
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(FileNotFoundError, match="neither a bag"):
        load_joint_state_bags(tmp_path / "file.txt")


def test_bag_without_the_topic(tmp_path) -> None:
    write_states(tmp_path / "b", [np.zeros(7)] * 3, topic="/robot/joint_states")
    with pytest.raises(ValueError, match=r"no topic /joint_states \(topics: /robot/joint_states\)"):
        load_joint_state_bags(tmp_path / "b")
    assert len(load_joint_state_bags(tmp_path / "b", topic="/robot/joint_states")) == 1


def test_topic_of_another_type(tmp_path) -> None:
    bag.write_joy_bag(tmp_path / "b", [(T0, [0.0], [0])], topic="/joint_states")
    with pytest.raises(ValueError, match="is sensor_msgs/msg/Joy, not sensor_msgs/msg/JointState"):
        load_joint_state_bags(tmp_path / "b")


def test_fewer_than_two_usable_samples(tmp_path) -> None:
    nan = np.full(7, np.nan)
    write_states(tmp_path / "one", [np.zeros(7), nan, nan])
    with pytest.raises(ValueError, match=r"one: 1 usable /joint_states sample\(s\) of 3 message\(s\)"):
        load_joint_state_bags(tmp_path / "one")
    write_states(tmp_path / "single", [np.zeros(7)])
    with pytest.raises(ValueError, match="at least 2"):
        load_joint_state_bags(tmp_path / "single")


def test_missing_joint(tmp_path) -> None:
    write_states(tmp_path / "b", [np.zeros(6)] * 3, names=ARM_JOINTS[:6])
    with pytest.raises(ValueError, match="joint\\(s\\) panda_joint7 appear in no /joint_states message"):
        load_joint_state_bags(tmp_path / "b")


def test_one_bad_bag_refuses_the_set(tmp_path) -> None:
    write_states(tmp_path / "d" / "demo_000", [np.zeros(7)] * 3)
    write_states(tmp_path / "d" / "demo_001", [np.zeros(7)])
    with pytest.raises(ValueError, match="demo_001"):
        load_joint_state_bags(tmp_path / "d")
