"""`joy_script`: publishes a scripted joystick sequence as sensor_msgs/Joy.

    joy_script --ros-args -p script:="'[[1.0, [0.0, 1.0], []], [0.5, [0.0, 0.0], [0, 1]]]'"
    joy_script --ros-args -p script_file:=my_script.yaml

Publishes   `topic` (sensor_msgs/Joy) at `rate_hz`, header stamped with the node clock.

The script is a list of segments [duration_s, axes, buttons] (see actionmap_teleop.joy.script).
On the command line, quote it twice as above: ROS parses a bare `[[...]]` as a YAML array
and flattens its nesting (rcl reads `[[1.0, [0.0, 1.0], []]]` as `[0.0, 1.0]`), so the
script is lost before the node sees it; such a value is refused with the quoted form to use
(SCRIPT_FORM). Timing runs on the node clock from the first message; a segment
lasts until its share of the script has elapsed, so each message shows the segment of its
time. At the end it publishes one all-zero Joy, logs "finished", sets `finished` and
completes `done` (the executable exits), unless `loop` restarts it.
"""

from __future__ import annotations

from rclpy.exceptions import InvalidParameterTypeException
from sensor_msgs.msg import Joy

from actionmap_teleop.joy.msgs import JOY_QOS, make_joy
from actionmap_teleop.joy.script import ScriptedJoy, load_script_file, parse_script
from actionmap_teleop.ros.finite_joy_source import FiniteJoySource
from actionmap_teleop.ros.params import Param, ParameterError, declare_parameters
from actionmap_teleop.ros.runner import run_node

NODE_NAME = "joy_script"
SCRIPT_FORM = ("the script is YAML in one string: quote it twice, "
               "-p script:=\"'[[1.0, [0.0, 1.0], []], [0.5, [0.0, 0.0], [1]]]'\", "
               "or put it in a file: -p script_file:=my_script.yaml")

PARAMS = [
    Param("script", str, "YAML/JSON list of [duration_s, axes, buttons]", read_only=True),
    Param(
        "script_file", str, "YAML/JSON file with the script; when set, used instead of script", read_only=True
    ),
    Param("rate_hz", float, "publishing rate", (1.0, 1000.0), read_only=True),
    Param("topic", str, "Joy output topic", read_only=True),
    Param("loop", bool, "restart at the end instead of finishing", read_only=True),
    Param(
        "wait_for_subscribers",
        int,
        "start once this many subscriptions matched; 0: at once",
        (0, 100),
        read_only=True,
    ),
    Param("frame_id", str, "header frame_id of the published messages", read_only=True),
]


class JoyScriptNode(FiniteJoySource):
    def __init__(
        self, *, context=None, overrides: dict | None = None, shutdown_when_finished: bool = False
    ) -> None:
        super().__init__(NODE_NAME, context=context, shutdown_when_finished=shutdown_when_finished)
        try:
            p = declare_parameters(self, PARAMS, f"{NODE_NAME}.yaml", overrides)
        except ParameterError as err:
            if err.name != "script":
                raise
            # rcl has already flattened a bare [[...]]: what arrived is not the script, so no
            # guess at it; say how to pass it.
            raise ValueError(f"parameter script is not a string (ROS read it as {err.value!r}): "
                             f"{SCRIPT_FORM}") from None
        except InvalidParameterTypeException as err:
            raise ValueError(f"{err}; {SCRIPT_FORM}") from None
        # A script file, when given, wins over the `script` string (which has a demo default).
        segments = load_script_file(p["script_file"]) if p["script_file"] else parse_script(p["script"])
        self.script = ScriptedJoy(segments)
        self.loop, self.frame_id = p["loop"], p["frame_id"]
        self.wait_for = p["wait_for_subscribers"]
        self._start_ns: int | None = None
        self._waiting_logged = False
        self.pub = self.create_publisher(Joy, p["topic"], JOY_QOS)
        self._timer = self.create_timer(1.0 / p["rate_hz"], self._tick)
        self.get_logger().info(
            f"scripted Joy: {len(segments)} segments, {self.script.duration_s:.2f} s, on {p['topic']} "
            f"at {p['rate_hz']:g} Hz{', looping' if self.loop else ''}"
        )

    def _tick(self) -> None:
        if self.finished:
            return
        now = self.get_clock().now()
        if self._start_ns is None:
            if self.pub.get_subscription_count() < self.wait_for:
                if not self._waiting_logged:
                    self.get_logger().info(
                        f"waiting for {self.wait_for} subscriber(s) on {self.pub.topic_name}"
                    )
                    self._waiting_logged = True
                return
            self._start_ns = now.nanoseconds
        t = (now.nanoseconds - self._start_ns) * 1e-9
        if t >= self.script.duration_s and self.loop:
            periods = int(t // self.script.duration_s)
            self._start_ns += int(periods * self.script.duration_s * 1e9)
            t -= periods * self.script.duration_s
        state = self.script.state(t)
        if state is None:
            self._finish()
            return
        self.debug_every("segment", lambda: f"t = {t:.2f} s: axes {state[0]}, buttons {state[1]}")
        self.pub.publish(make_joy(now.to_msg(), *state, self.frame_id))
        self.published += 1

    def _finish(self) -> None:
        summary = f"published {self.published} scripted messages"
        self.finish(self.script.n_axes, self.script.n_buttons, summary)


def main(args: list[str] | None = None) -> int:
    return run_node(lambda: JoyScriptNode(shutdown_when_finished=True), args)


if __name__ == "__main__":
    raise SystemExit(main())
