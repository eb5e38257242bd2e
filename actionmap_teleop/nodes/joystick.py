"""`joystick`: a live joystick through the Linux joystick interface, without ROS's joy driver.

    joystick [--ros-args -p dev:=/dev/input/js0 | -p dev_name:="Logitech Extreme 3D"]

Publishes   `topic` (sensor_msgs/Joy) with joy_linux's conventions: axes in [-1, 1] with
            left and up = +1 (the kernel's sign is flipped), the dead zone cut out and the
            rest rescaled, buttons 0/1, header stamped with the node clock at publishing.

Like joy_linux: a button event is published at once; axis events (and the initial-state
burst the kernel sends on open) are coalesced for `coalesce_interval` s into one message;
with `autorepeat_rate` > 0 the last state is re-sent at that rate while nothing changes
(downstream nodes treat a silent stream as stale, so keep it above 1/their timeout).
`dev_name` (when set) picks the first /dev/input/js* whose JSIOCGNAME name contains it.
An unopenable or lost device is retried every second; on loss one all-zero Joy is sent.

`dev` may also be a FIFO or a regular file of recorded 8-byte js_event records (tests,
replaying a capture). A FIFO is opened read-write so that it never reads as ended while no
writer is connected; a file is read to its end once.

A reader thread blocks in select() on the device, so events are handled as they come
without a polling timer; it is stopped and joined in destroy_node().
"""

from __future__ import annotations

import select
import threading
import time

from sensor_msgs.msg import Joy

from actionmap_teleop.joy.linux_js import JoyState, JsDevice, find_device_by_name
from actionmap_teleop.joy.msgs import JOY_QOS, make_joy, zero_joy
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.runner import run_node
from actionmap_teleop.ros.throttled_log import ThrottledLogger

NODE_NAME = "joystick"

PARAMS = [
    Param("dev", str, "joystick device (or FIFO / file of js_event records)", read_only=True),
    Param("dev_name", str, "if set: use the first /dev/input/js* whose name contains this", read_only=True),
    Param("deadzone", float, "dead zone in [-1, 1] units; the rest is rescaled", (0.0, 0.9), read_only=True),
    Param(
        "autorepeat_rate",
        float,
        "re-send the unchanged state at this rate (Hz); 0 disables",
        (0.0, 1000.0),
        read_only=True,
    ),
    Param(
        "coalesce_interval",
        float,
        "axis events within this time (s) make one message",
        (0.0, 1.0),
        read_only=True,
    ),
    Param("topic", str, "Joy output topic", read_only=True),
    Param("frame_id", str, "header frame_id of the published messages", read_only=True),
]

_RETRY_S = 1.0
_EOF_WAIT_S = 0.01  # a regular file at its end is always "readable": do not spin on it


class JoystickNode(PackageNode):
    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        p = declare_parameters(self, PARAMS, f"{NODE_NAME}.yaml", overrides)
        self.dev, self.dev_name = p["dev"], p["dev_name"]
        self.deadzone = p["deadzone"]
        self.coalesce = p["coalesce_interval"]
        self.repeat = 1.0 / p["autorepeat_rate"] if p["autorepeat_rate"] > 0 else None
        if self.repeat is not None and self.coalesce > 0 and p["autorepeat_rate"] > 1.0 / self.coalesce:
            self.get_logger().warn("autorepeat_rate > 1/coalesce_interval: timing is not well defined")
        self.frame_id = p["frame_id"]
        self.pub = self.create_publisher(Joy, p["topic"], JOY_QOS)
        self.device: JsDevice | None = None
        self.state: JoyState | None = None
        self.events_read = 0
        self.published = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="joystick_reader", daemon=True)
        self._thread.start()

    # --- reader thread --------------------------------------------------------------------

    def _run(self) -> None:
        first_fault = True
        while not self._stop.is_set() and self.context.ok():
            if self.device is None:
                if not self._open(first_fault):
                    first_fault = False
                    self._stop.wait(_RETRY_S)
                    continue
                first_fault = True
            try:
                self._serve()
            except OSError as err:
                self.get_logger().error(f"joystick {self.device.path} lost ({err}); reopening")
                self._publish_zero()
                self._close()

    def _open(self, first_fault: bool) -> bool:
        path = find_device_by_name(self.dev_name) if self.dev_name else self.dev
        try:
            if path is None:
                raise FileNotFoundError(f"no /dev/input/js* named like {self.dev_name!r}")
            self.device = JsDevice(path)
        except OSError as err:
            if first_fault:
                self.get_logger().error(
                    f"cannot open joystick {path or self.dev_name}: {err}; retrying every second"
                )
            return False
        d = self.device
        self.state = JoyState.sized(self.deadzone, d.n_axes, d.n_buttons)
        self.get_logger().info(
            f"opened joystick {path} ({d.name or 'no name: not a joystick device'}; "
            f"{d.n_axes if d.n_axes is not None else '?'} axes, "
            f"{d.n_buttons if d.n_buttons is not None else '?'} buttons), deadzone {self.deadzone:g}"
        )
        return True

    def _serve(self) -> None:
        """Read and publish until stopped; raises OSError when the device goes away."""
        assert self.device is not None and self.state is not None
        next_publish: float | None = None  # monotonic time of the next due publication
        have_state = False
        while not self._stop.is_set() and self.context.ok():
            wait = 0.2 if next_publish is None else max(0.0, next_publish - time.monotonic())
            readable, _, _ = select.select([self.device.fd], [], [], min(wait, 0.2))
            publish_now = False
            if readable:
                events = self.device.read_events()
                if not events and self.device.at_end:
                    self._stop.wait(min(wait, _EOF_WAIT_S))  # end of a file: nothing will come
                for event in events:
                    self.events_read += 1
                    kind = self.state.apply(event)
                    have_state = True
                    if kind == "button":
                        publish_now = True
                    elif kind == "axis":
                        due = time.monotonic() + self.coalesce
                        next_publish = due if next_publish is None else min(next_publish, due)
                    else:
                        self.throttled.warn("unknown-event",
                            f"unknown joystick event type 0x{event.type:02x} (number {event.number})")
            if next_publish is not None and time.monotonic() >= next_publish:
                publish_now = True
            if publish_now and have_state:
                self._publish()
                next_publish = time.monotonic() + self.repeat if self.repeat is not None else None

    def _publish(self) -> None:
        self.pub.publish(
            make_joy(self.get_clock().now().to_msg(), self.state.axes, self.state.buttons, self.frame_id)
        )
        self.published += 1

    def _publish_zero(self) -> None:
        if self.state is not None and (self.state.axes or self.state.buttons):
            self.pub.publish(
                zero_joy(
                    self.get_clock().now().to_msg(),
                    len(self.state.axes),
                    len(self.state.buttons),
                    self.frame_id,
                )
            )

    def _close(self) -> None:
        if self.device is not None:
            self.device.close()
            self.device = None

    def destroy_node(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(JoystickNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
