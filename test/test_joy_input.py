"""joy_input: Joy -> action over real DDS (axis picking, invert, scale, dead zone, deadman, bad input)."""

import math
from contextlib import contextmanager

import pytest
from rclpy.qos import QoSProfile
from ros_graph import RosGraph
from sensor_msgs.msg import Joy

from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.nodes.joy_input import JoyInputNode
from actionmap_teleop.ros import topics


@contextmanager
def joy_input(**overrides):
    """send(axes, buttons) -> the action message joy_input published for it."""
    with RosGraph() as g:
        node = g.add(JoyInputNode(context=g.context, overrides=overrides))
        test = g.node("driver")
        pub = test.create_publisher(Joy, topics.JOY, JOY_QOS)
        got: list[Joy] = []
        test.create_subscription(Joy, topics.ACTION, got.append, QoSProfile(depth=10))
        assert g.spin_until(
            lambda: pub.get_subscription_count() > 0 and node.pub.get_subscription_count() > 0
        )

        def send(axes, buttons=(), sec=42):
            msg = Joy(axes=[float(a) for a in axes], buttons=list(buttons))
            msg.header.stamp.sec, msg.header.frame_id = sec, "joy"
            n = len(got)
            pub.publish(msg)
            assert g.spin_until(lambda: len(got) > n)
            return got[-1]

        yield send, node


def test_default_axes_stamp_and_shape():
    with joy_input() as (send, _):
        out = send([0.6, -0.8, 0.9, 1.0], [1, 0, 0])
        assert len(out.axes) == 2 and len(out.buttons) == 0
        assert (out.header.stamp.sec, out.header.frame_id) == (42, "joy")  # the Joy's header
        dz = 0.05
        assert list(out.axes) == pytest.approx([(0.6 - dz) / (1 - dz), -(0.8 - dz) / (1 - dz)])


def test_axis_mapping_invert_scale_and_disabled_axis():
    with joy_input(axes=[3, -1], scale=[0.5, 2.0], invert=[True, False], deadzone=0.0) as (send, _):
        out = send([0.1, 0.2, 0.3, 0.4])
        assert list(out.axes) == pytest.approx([-0.2, 0.0])  # axis 3 inverted, halved; component 2 off


def test_deadzone_rescaling():
    with joy_input(deadzone=0.2, max_action_norm=10.0) as (send, _):
        assert list(send([0.199, -0.19]).axes) == [0.0, 0.0]  # (Joy axes are float32)
        assert list(send([0.6, -1.0]).axes) == pytest.approx([0.5, -1.0])
        assert list(send([1.7, 0.0]).axes) == pytest.approx([1.0, 0.0])  # clamped to the joy range first


def test_norm_clipping_keeps_direction():
    with joy_input(deadzone=0.0, scale=[2.0, 2.0]) as (send, _):
        out = send([1.0, 1.0])
        assert math.hypot(*out.axes) == pytest.approx(1.0)
        assert out.axes[0] == pytest.approx(out.axes[1])
        assert list(send([0.3, -0.2]).axes) == pytest.approx([0.6, -0.4])  # under the bound: unchanged


def test_deadman():
    with joy_input(enable_button=2, deadzone=0.0) as (send, _):
        held = send([0.5, 0.5], [0, 0, 1])
        assert list(held.axes) == pytest.approx([0.5, 0.5]) and list(held.buttons) == [1]
        released = send([0.5, 0.5], [1, 1, 0])
        assert list(released.axes) == [0.0, 0.0] and list(released.buttons) == [0]
        assert list(send([0.5, 0.5], [1]).axes) == [0.0, 0.0]  # too few buttons: released


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_axis_gives_zero_action(bad):
    with joy_input() as (send, node):
        out = send([0.5, bad])
        assert list(out.axes) == [0.0, 0.0] and all(math.isfinite(a) for a in out.axes)
        assert out.header.stamp.sec == 42  # still published, fresh zero for the mapper
        assert node.rejected == 1
        assert list(send([1.0, 0.0]).axes) == pytest.approx([1.0, 0.0])  # recovers at once


def test_too_few_axes_gives_zero_action():
    with joy_input() as (send, node):
        assert list(send([0.9]).axes) == [0.0, 0.0]
        assert list(send([]).axes) == [0.0, 0.0]
        assert node.rejected == 2


def test_bad_configuration_refuses_to_start():
    with RosGraph() as g:
        for bad in ({"scale": [1.0]}, {"axes": [0, -2]}, {"deadzone": 0.99}, {"max_action_norm": 0.0}):
            with pytest.raises(Exception):  # noqa: B017 - ValueError or rclpy's range error
                JoyInputNode(context=g.context, overrides=bad)
