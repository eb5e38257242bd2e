"""joy_player replays a bag's Joy messages in order, with the recorded timing, over real DDS."""

import numpy as np
import pytest
from ros_graph import RosGraph
from sensor_msgs.msg import Joy

from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.nodes.joy_player import JoyPlayerNode
from actionmap_teleop.ros.bag import write_joy_bag

# Irregular intervals (s), as a real recording has; old stamps (year 2001).
GAPS = [0.10, 0.05, 0.20, 0.10, 0.15, 0.05, 0.10, 0.25, 0.10]
T0 = 1_000_000_000 * 1_000_000_000


def _bag(tmp_path):
    times = T0 + np.round(np.concatenate([[0.0], np.cumsum(GAPS)]) * 1e9).astype(np.int64)
    samples = [(int(t), [0.1 * (i + 1), -0.05 * i], [i % 2, 1]) for i, t in enumerate(times)]
    write_joy_bag(tmp_path / "bag", samples)
    return tmp_path / "bag", samples


def _play(bag_path, rate, loop=False, until=None):
    received: list[Joy] = []
    with RosGraph() as g:
        sub = g.node("listener")
        sub.create_subscription(Joy, "/joy", received.append, JOY_QOS)
        player = g.add(
            JoyPlayerNode(
                context=g.context, overrides={"bag_path": str(bag_path), "rate": rate, "loop": loop}
            )
        )
        assert g.spin_until(lambda: until(received) if until else player.finished, timeout=15.0)
        g.spin_for(0.2)  # the final zero message
        now_ns = player.get_clock().now().nanoseconds
    return received, player, now_ns


@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_player_reproduces_order_values_and_timing(tmp_path, rate):
    bag_path, samples = _bag(tmp_path)
    received, player, now_ns = _play(bag_path, rate)
    assert player.finished and player.done.done()
    assert len(received) == len(samples) + 1  # every message, then one zero message
    for msg, (_, axes, buttons) in zip(received, samples, strict=False):
        assert list(msg.axes) == pytest.approx(axes, abs=1e-6)
        assert list(msg.buttons) == buttons
    last = received[-1]
    assert list(last.axes) == [0.0, 0.0] and list(last.buttons) == [0, 0]

    stamps = np.array([m.header.stamp.sec * 1e9 + m.header.stamp.nanosec for m in received[:-1]])
    # Re-stamped at publishing with the node clock: recent, not the bag's 2001 stamps.
    assert abs(now_ns - stamps[-1]) < 10e9
    # Message i goes out at its due time (t_i - t_0) / rate after the first: never early, and
    # late only by scheduling delays (a few ms; up to 0.1 s allowed on a loaded 2-core machine).
    due = np.concatenate([[0.0], np.cumsum(GAPS)]) / rate
    lateness = (stamps - stamps[0]) * 1e-9 - due
    assert lateness.min() > -0.002, lateness
    assert np.median(lateness) < 0.01 and lateness.max() < 0.1, lateness
    intervals = np.diff(stamps) * 1e-9
    assert np.median(np.abs(intervals - np.array(GAPS) / rate)) < 0.01, intervals


def test_rate_two_halves_the_playing_time(tmp_path):
    bag_path, _ = _bag(tmp_path)
    durations = {}
    for rate in (1.0, 2.0):
        received, _, _ = _play(bag_path, rate)
        stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in received[:-1]]
        durations[rate] = stamps[-1] - stamps[0]
    assert durations[2.0] == pytest.approx(durations[1.0] / 2, abs=0.08)


def test_loop_restarts_and_never_finishes(tmp_path):
    bag_path, samples = _bag(tmp_path)
    n = len(samples)
    received, player, _ = _play(bag_path, 4.0, loop=True, until=lambda got: len(got) > n + 3)
    assert not player.finished and player.passes >= 1
    assert list(received[n].axes) == pytest.approx(samples[0][1], abs=1e-6)  # second pass starts over
    assert all(list(m.axes) != [0.0, 0.0] for m in received)  # no end-of-bag zero while looping


def test_bundled_bag_is_the_default():
    with RosGraph() as g:
        player = g.add(JoyPlayerNode(context=g.context, overrides={"wait_for_subscribers": 0}))
        assert player.bag_path.name == "demo_joy"
        assert len(player.samples) > 1000
