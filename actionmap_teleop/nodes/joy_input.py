"""`joy_input`: joystick (sensor_msgs/Joy) -> the n-D action the learned map takes.

Subscribes  `joy_topic` (sensor_msgs/Joy), from the joy driver, `joystick`, `joy_player`
            or `joy_script`.
Publishes   `action_topic` (sensor_msgs/Joy with exactly n = len(axes) axes), one message
            per Joy message received. Buttons are empty without a deadman; with one,
            buttons = [1] while it is held and [0] when released (the mapper halts on 0).

Mapping (actionmap_teleop.joy.mapping, teleop_twist_joy's parameter style): component k is
Joy axis `axes[k]` (-1: always 0), clamped to [-1, 1], through the dead zone with rescaling,
negated if `invert[k]`, times `scale[k]`; then the vector's norm is clipped to
`max_action_norm`. With the defaults the action is (axis 0, axis 1) = (left +1, up +1) as
the joy driver reports the stick. If `enable_button` >= 0 and that button is not held,
the action is zero.

Stamp: the action carries the incoming Joy's header (stamp and frame_id) unchanged. The
action is a function of that joystick sample, so its age is the sample's age: the mapper's
staleness check then measures how old the operator's input really is, and a stalled or
replayed-with-old-stamps source is caught there instead of being refreshed here. A Joy
stamped 0 (`ros2 topic pub` without `stamp: now`) has no age to keep: it gets the time it was
received, with one WARN saying so.

Bad input (a picked axis NaN/Inf, fewer axes than an index needs) gets a throttled warning
and a zero action, still published: the mapper sees a fresh zero, not a silent stream.
Odd but possible settings are accepted with a WARN (ros/params.py's `sane` ranges): a
|scale| beyond 10 or a max_action_norm beyond 10 (the maps' actions are in the unit disc),
at start-up and on a live change; an `axes` index beyond the axes the joystick reports
gets one WARN when the first Joy with that many axes arrives.
"""

from __future__ import annotations

from sensor_msgs.msg import Joy

from actionmap_teleop.joy.mapping import JoyInputError, JoyMapping, button_held
from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.messages import ReceiptStamp
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.realtime import REALTIME_PRIORITY, request_realtime
from actionmap_teleop.ros.runner import run_node
from actionmap_teleop.ros.throttled_log import ThrottledLogger

NODE_NAME = "joy_input"

PARAMS = [
    Param("joy_topic", str, "sensor_msgs/Joy input", read_only=True),
    REALTIME_PRIORITY,
    Param("action_topic", str, "action output (sensor_msgs/Joy with n axes)", read_only=True),
    Param("axes", list, "Joy axis index of each action component; -1: component is 0", read_only=True),
    Param("scale", list, "per-component factor (after the dead zone)", live=True, sane=(-10.0, 10.0),
          sane_reason="the stick's range is ±1 and the maps take actions in the unit disc, so a larger "
          "factor only turns the stick into an on/off switch"),
    Param("invert", list, "per-component sign flip", live=True),
    Param(
        "deadzone", float, "|v| <= deadzone -> 0, the rest rescaled to reach ±1", (0.0, 0.95), live=True
    ),
    Param("enable_button", int, "deadman button that must be held; -1: none", (-1, 63), live=True),
    Param(
        "max_action_norm", float, "the action vector's norm is clipped to this", (1e-6, 1e6), live=True,
        sane=(1e-3, 10.0), sane_reason="the maps' actions are in the unit disc (norm 1)",
    ),
]


class JoyInputNode(PackageNode):
    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        self.params = p = declare_parameters(self, PARAMS, f"{NODE_NAME}.yaml", overrides,
                                             apply=self._apply_parameters)
        request_realtime(p["realtime_priority"], self.get_logger())
        self.mapping = self._mapping(p)
        self.rejected = 0  # Joy messages that could not be mapped
        self._axis_counts_checked: set[int] = set()  # Joy axis counts the `axes` indices were checked against
        self.pub = topics.advertise(self, Joy, p["action_topic"], topics.CONTROL_QOS)
        # Depth 10 like the Joy publishers: every sample is mapped, none silently dropped
        # (under a flood the queue keeps the newest 10, so memory stays bounded).
        joy = topics.subscribe(self, Joy, p["joy_topic"], self._on_joy, JOY_QOS)
        self.unstamped = ReceiptStamp(self.get_logger(), "Joy", joy.topic_name)
        m = self.mapping
        self.get_logger().info(  # the names as resolved (namespace, remapping), not the parameters
            f"{joy.topic_name} -> {self.pub.topic_name}: axes {list(m.axes)}, scale {list(m.scale)}, "
            f"invert {list(m.invert)}, deadzone {m.deadzone:g}, max norm {m.max_norm:g}, "
            f"enable button {m.enable_button}"
        )

    @staticmethod
    def _mapping(p: dict) -> JoyMapping:
        return JoyMapping(
            axes=tuple(int(i) for i in p["axes"]),
            scale=tuple(float(s) for s in p["scale"]),
            invert=tuple(bool(v) for v in p["invert"]),
            deadzone=p["deadzone"],
            max_norm=p["max_action_norm"],
            enable_button=p["enable_button"],
        )

    def _apply_parameters(self, changes: dict) -> None:
        """scale, invert, deadzone, enable_button, max_action_norm (ros2 param set): a new
        mapping, checked as at start-up (ValueError refuses it), replaces the old one whole."""
        self.mapping = self._mapping({**self.params, **changes})

    def _on_joy(self, msg: Joy) -> None:
        if len(msg.axes) not in self._axis_counts_checked:
            self._check_axes(len(msg.axes))
        try:
            action = self.mapping.map(msg.axes, msg.buttons)
        except JoyInputError as err:
            self.rejected += 1
            self.throttled.warn("bad-joy", f"bad Joy input, sending zero action: {err}")
            action = self.mapping.zero()
        out = Joy()
        out.header = msg.header
        self.unstamped.apply(out.header, self.get_clock().now())
        out.axes = [float(a) for a in action]
        if self.mapping.enable_button >= 0:
            out.buttons = [int(button_held(msg.buttons, self.mapping.enable_button))]
        self.pub.publish(out)


    def _check_axes(self, n_axes: int) -> None:
        """One WARN per Joy axis count that the configured `axes` indices do not fit."""
        self._axis_counts_checked.add(n_axes)
        beyond = [i for i in self.mapping.axes if i >= n_axes]
        if beyond:
            self.get_logger().warn(
                f"parameter axes := {list(self.mapping.axes)}: axis index {beyond[0]} is beyond the {n_axes} "
                f"axes the Joy on {self.params['joy_topic']} has (indices 0 to {n_axes - 1}): every action "
                "is zero until the joystick has that axis; check axes against `ros2 topic echo` of the Joy")


def main(args: list[str] | None = None) -> int:
    return run_node(JoyInputNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
