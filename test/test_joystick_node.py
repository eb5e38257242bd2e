"""joystick node: recorded js_event records through a FIFO as `dev` -> sensor_msgs/Joy over DDS."""

import os
from contextlib import contextmanager

import pytest
from ros_graph import RosGraph
from sensor_msgs.msg import Joy

from actionmap_teleop.joy.linux_js import JS_EVENT_AXIS, JS_EVENT_BUTTON, JS_EVENT_INIT, pack_event
from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.nodes.joystick import JoystickNode

INIT = [
    pack_event(0, 0, JS_EVENT_AXIS | JS_EVENT_INIT, 0),
    pack_event(0, 0, JS_EVENT_AXIS | JS_EVENT_INIT, 1),
    pack_event(0, 0, JS_EVENT_BUTTON | JS_EVENT_INIT, 0),
    pack_event(0, 0, JS_EVENT_BUTTON | JS_EVENT_INIT, 1),
]


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "js0"
    os.mkfifo(path)
    return path


@contextmanager
def joystick_graph(path, **overrides):
    """(graph, node, received) with a listener on /joy; `w` is opened by the test after the node."""
    with RosGraph() as g:
        received: list[Joy] = []
        g.node("listener").create_subscription(Joy, "/joy", received.append, JOY_QOS)
        node = g.add(JoystickNode(context=g.context, overrides={"dev": str(path), **overrides}))
        assert g.spin_until(lambda: node.device is not None and node.pub.get_subscription_count() > 0, 5.0)
        yield g, node, received


@contextmanager
def writer(path):
    w = os.open(path, os.O_WRONLY)
    try:
        yield w
    finally:
        os.close(w)


def test_events_through_a_fifo(fifo):
    with joystick_graph(fifo, autorepeat_rate=0.0, deadzone=0.1) as (g, _, received), writer(fifo) as w:
        os.write(w, b"".join(INIT))  # the burst on open: one message
        assert g.spin_until(lambda: len(received) >= 1)
        g.spin_for(0.1)
        assert len(received) == 1
        assert list(received[0].axes) == [0.0, 0.0] and list(received[0].buttons) == [0, 0]

        # Stick fully up and halfway left (kernel: negative): +1 and +0.5 after the dead zone.
        half = round(0.1 * 32767 + 0.5 * 0.9 * 32767)
        os.write(w, pack_event(10, -32767, JS_EVENT_AXIS, 1) + pack_event(11, -half, JS_EVENT_AXIS, 0))
        assert g.spin_until(lambda: len(received) >= 2 and received[-1].axes[0] != 0.0)
        assert list(received[-1].axes) == pytest.approx([0.5, 1.0], abs=1e-4)

        # Inside the dead zone -> exactly 0; right / down are negative.
        os.write(w, pack_event(20, 3000, JS_EVENT_AXIS, 0) + pack_event(21, 32767, JS_EVENT_AXIS, 1))
        assert g.spin_until(lambda: received[-1].axes[1] < 0)
        assert list(received[-1].axes) == pytest.approx([0.0, -1.0], abs=1e-6)

        # A button press is published at once, with the axes unchanged.
        n = len(received)
        os.write(w, pack_event(30, 1, JS_EVENT_BUTTON, 1))
        assert g.spin_until(lambda: len(received) > n)
        assert list(received[-1].buttons) == [0, 1] and received[-1].axes[1] == pytest.approx(-1.0)
        assert received[-1].header.frame_id == "joy"
        # No autorepeat: nothing more without events.
        n = len(received)
        g.spin_for(0.3)
        assert len(received) == n


def test_autorepeat_republishes_the_last_state(fifo):
    with joystick_graph(fifo, autorepeat_rate=20.0) as (g, _, received), writer(fifo) as w:
        os.write(w, b"".join(INIT) + pack_event(5, -32767, JS_EVENT_AXIS, 0))
        assert g.spin_until(lambda: len(received) >= 1)
        g.spin_for(0.5)
        assert len(received) >= 5  # ~10 expected at 20 Hz
        assert all(m.axes[0] == pytest.approx(1.0) for m in received)
        stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in received]
        assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)  # fresh stamps


def test_recorded_file_as_device(tmp_path):
    path = tmp_path / "capture.bin"
    path.write_bytes(
        b"".join(INIT) + pack_event(5, 32767, JS_EVENT_AXIS, 0) + pack_event(6, 1, JS_EVENT_BUTTON, 0)
    )
    with joystick_graph(path, autorepeat_rate=0.0) as (g, node, received):
        assert g.spin_until(lambda: len(received) >= 1 and received[-1].axes[0] != 0.0)
        assert list(received[-1].axes) == pytest.approx([-1.0, 0.0]) and list(received[-1].buttons) == [1, 0]
        assert node.events_read == 6


def test_missing_device_is_retried_not_fatal(tmp_path):
    with RosGraph() as g:
        node = g.add(JoystickNode(context=g.context, overrides={"dev": str(tmp_path / "nothing")}))
        g.spin_for(0.2)
        assert node.device is None and node._thread.is_alive()
