"""load_joint_state_bags on bags written directly with rosbags (ros/bag.py): joints picked by
name from reordered/extra joints, NaN and incomplete samples dropped, header stamps used (receive
time when unstamped), linear resampling onto an exact period, stable fingerprints."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from actionmap_teleop.data.joint_bags import (
    find_bags,
    load_joint_state_bags,
    next_demo_index,
    read_joint_state_bag,
    resample,
)
from actionmap_teleop.robot.panda import ARM_JOINTS
from actionmap_teleop.ros import bag

T0 = 1_700_000_000_000_000_000  # ns, a wall-clock-like epoch: float64 seconds would lose precision here
OFFSET = np.linspace(-1.0, 1.0, 7)
RATE = np.array([0.5, -0.2, 0.1, 0.0, 0.3, -0.4, 0.25])  # rad/s: linear motion interpolates exactly


def joint_state(t_ns: int, names, positions) -> object:
    types = bag.typestore().types
    header = types["std_msgs/msg/Header"](stamp=bag.make_stamp(t_ns), frame_id="")
    return types[bag.JOINT_STATE_TYPE](
        header=header, name=list(names), position=np.asarray(positions, dtype=np.float64),
        velocity=np.zeros(0), effort=np.zeros(0),
    )


def arm(t: float) -> np.ndarray:
    return OFFSET + RATE * t


def write_bag(path, samples, topic="/joint_states") -> None:
    """samples: (log time ns, message)."""
    bag.write_messages(path, [(topic, bag.JOINT_STATE_TYPE, t, m) for t, m in samples])


def test_reordered_extra_joints_nan_and_stamps(tmp_path) -> None:
    rng = np.random.default_rng(3)
    names = ["panda_finger_joint1", *reversed(ARM_JOINTS), "panda_finger_joint2"]
    times = np.cumsum(rng.uniform(0.004, 0.016, 120))  # irregular, like a loaded publisher
    times -= times[0]
    samples = []
    for i, t in enumerate(times):
        stamp = T0 + int(round(t * 1e9))
        log = stamp + int(rng.uniform(0, 5e6))  # arrival jitter the loader must ignore
        pos = [0.04, *reversed(arm(t)), 0.04]
        if i % 10 == 5:
            pos[3] = np.nan  # a NaN arm joint: dropped
        samples.append((log, joint_state(stamp, names, pos)))
        if i % 17 == 3:  # a message without the arm (a gripper publisher on the same topic): dropped
            samples.append((log + 1, joint_state(stamp + 1000, ["panda_finger_joint1"], [0.01])))
    write_bag(tmp_path / "demo_000", samples)

    track = read_joint_state_bag(tmp_path / "demo_000")
    assert track.skipped == 12 + 7  # 12 NaN samples, 7 arm-less messages
    assert track.times[0] == 0.0 and np.all(np.diff(track.times) > 0)

    demos = load_joint_state_bags(tmp_path)
    assert len(demos) == 1 and demos.joint_names == ARM_JOINTS and demos.sample_period == 0.01
    q = demos.trajectories[0]
    n = int(np.floor(times[-1] / 0.01)) + 1
    assert q.shape == (n, 7)
    np.testing.assert_allclose(q, np.stack([arm(0.01 * k) for k in range(n)]), atol=1e-9)
    # Another joint order gives the same numbers, reordered.
    sub = load_joint_state_bags(tmp_path / "demo_000", joint_names=["panda_joint7", "panda_joint2"])
    np.testing.assert_allclose(sub.trajectories[0], q[:, [6, 1]], atol=1e-12)


def test_unstamped_messages_use_receive_time(tmp_path) -> None:
    samples = [(T0 + 20_000_000 * i, joint_state(0, ARM_JOINTS, arm(0.02 * i))) for i in range(11)]
    write_bag(tmp_path / "b", samples)
    q = load_joint_state_bags(tmp_path / "b", sample_period=0.005).trajectories[0]
    assert q.shape == (41, 7)  # 0.2 s at 5 ms, both ends included
    np.testing.assert_allclose(q, np.stack([arm(0.005 * k) for k in range(41)]), atol=1e-9)


def test_out_of_order_and_repeated_stamps(tmp_path) -> None:
    stamps = [0, 30, 10, 20, 20, 40]  # ms
    samples = [(T0 + i, joint_state(T0 + s * 1_000_000, ARM_JOINTS, arm(s / 1000)))
               for i, s in enumerate(stamps)]
    write_bag(tmp_path / "b", samples)
    track = read_joint_state_bag(tmp_path / "b")
    assert track.skipped == 1
    np.testing.assert_allclose(track.times, [0.0, 0.01, 0.02, 0.03, 0.04], atol=1e-12)
    q = load_joint_state_bags(tmp_path / "b").trajectories[0]
    np.testing.assert_allclose(q, np.stack([arm(0.01 * k) for k in range(5)]), atol=1e-9)


def test_resample_is_linear_between_samples() -> None:
    t = np.array([0.0, 0.1, 0.25])
    x = np.array([[0.0], [1.0], [-2.0]])
    np.testing.assert_allclose(resample(t, x, 0.05)[:, 0], [0.0, 0.5, 1.0, 0.0, -1.0, -2.0], atol=1e-12)
    assert resample(t, x, 0.1).shape == (3, 1)  # 0, 0.1, 0.2: never past the last sample


def test_directory_order_and_fingerprints(tmp_path) -> None:
    for index, length in [(2, 30), (10, 50), (9, 40)]:
        samples = [(T0 + 10_000_000 * i, joint_state(T0 + 10_000_000 * i, ARM_JOINTS, arm(0.01 * i + index)))
                   for i in range(length)]
        write_bag(tmp_path / "demos" / f"demo_{index:03d}", samples)
    (tmp_path / "demos" / "notes").mkdir()  # not a bag: ignored
    bags = find_bags(tmp_path / "demos")
    assert [b.name for b in bags] == ["demo_002", "demo_009", "demo_010"]
    assert next_demo_index(tmp_path / "demos") == 11 and next_demo_index(tmp_path / "nothing") == 0

    demos = load_joint_state_bags(tmp_path / "demos")
    assert [len(t) for t in demos.trajectories] == [30, 40, 50]
    np.testing.assert_allclose(demos.trajectories[1][0], arm(9), atol=1e-12)

    shutil.copytree(tmp_path / "demos", tmp_path / "elsewhere")
    assert load_joint_state_bags(tmp_path / "elsewhere").fingerprint == demos.fingerprint  # not the paths
    assert load_joint_state_bags(bags).fingerprint == demos.fingerprint  # a list of bags works too
    assert load_joint_state_bags(tmp_path / "demos", sample_period=0.02).fingerprint != demos.fingerprint
    two = load_joint_state_bags(bags[:2])
    assert len(two) == 2 and two.fingerprint != demos.fingerprint
    sub = load_joint_state_bags(tmp_path / "demos", joint_names=ARM_JOINTS[:6])
    assert sub.fingerprint != demos.fingerprint


@pytest.mark.parametrize("period", [0.0, -0.01, float("nan")])
def test_bad_period_is_refused(tmp_path, period) -> None:
    write_bag(tmp_path / "b", [(T0 + i, joint_state(T0 + i * 10**7, ARM_JOINTS, arm(0))) for i in range(3)])
    with pytest.raises(ValueError, match="sample_period"):
        load_joint_state_bags(tmp_path / "b", sample_period=period)
