"""`cmd_guard`: the command timeout a ros2_control forward velocity controller does not have.

ros2_control's JointGroupVelocityController (forward_command_controller) executes the last
velocity it was sent until another one comes. A commander (`mapper`, `mode_switch`) that dies
mid-motion (SIGKILL, a crash, a frozen process) sends no zero, and a real arm keeps moving.
cmd_guard runs next to the controller, between it and the commander:

    commander -p command_topic:=/cmd_guard/commands  ->  cmd_guard  ->  /forward_velocity_controller/commands

It subscribes to std_msgs/Float64MultiArray joint velocities on `input_topic` (default
`~/commands`, i.e. /cmd_guard/commands) and forwards each valid message at once, unchanged,
to `output_topic`. A message is refused — not forwarded, counted in `refused`, a throttled
WARN, and a zero sent in its place at once — when it has not `joint_count` values, holds a
NaN/Inf, or is older than `timeout` by its DDS source timestamp (the writer's wall clock when
it published, from rclpy's message info, as sim_robot judges commands; same machine or
synchronised clocks; a stamp more than `timeout` in the future is refused too: another clock).
A refused message stops the arm like the end of the stream (below), at once.

The watchdog: every 1 / `check_rate_hz` it takes the age of the last forwarded command (by
its source timestamp and by its arrival on the monotonic clock, the older of the two); past
`timeout` the stream has stopped: zero `zero_repeats` times (the first at once, then one per
check period), then silence. The arm therefore stops within timeout + one check period of the
commander's last command. A WARN "commands stopped for X s: arm stopped" when the last
forwarded command moved the arm (counted in `stops`); an INFO when it was zero already (the
commander had halted itself: a released deadman). An INFO when commands resume. The zeros
are a step: the commanders decelerate within the arm's limits on their own halts
(ros.command_output); the guard acts when they can no longer.

On its own way out the guard sends the zeros too (`on_exit`: `zero_repeats` of them, then
up to EXIT_ACK_S for the controller to take them): ros.runner calls it on SIGINT, SIGTERM or an
error in spin while the context can still publish, and destroy_node otherwise (the end of an
in-process graph). Nothing can act on SIGKILL of the guard itself: kill it only with the arm
at rest (or give the controller a timeout of its own).

Another node publishing on `output_topic` (a commander not remapped to the guard) is warned
about once per change of that set, checked at PUBLISHERS_CHECK_HZ: the guard cannot stop it.

Status: diagnostic_msgs/DiagnosticStatus on `~/status` (and /diagnostics), at once when its
code changes and at STATUS_RATE_HZ otherwise: OK while forwarding; COMMAND_TIMEOUT while
waiting for the first command or stopped; INVALID_INPUT / NONFINITE_INPUT / STALE_INPUT for
`timeout` after a refused message. Values: command_age (s, of the last forwarded command by
its source timestamp; "none" before the first), stops, refused, and the check loop's cycles
and late_cycles.

The rules above are safety.command_guard.CommandGuard's (no ROS); this node is its shell.
"""

from __future__ import annotations

import time

from rclpy.duration import Duration
from std_msgs.msg import Float64MultiArray

from actionmap_teleop.ros import topics
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.realtime import REALTIME_PRIORITY, CycleMonitor, request_realtime
from actionmap_teleop.ros.runner import run_node
from actionmap_teleop.ros.status import StatusPublisher
from actionmap_teleop.ros.throttled_log import ThrottledLogger
from actionmap_teleop.safety.command_guard import CommandGuard, Verdict

NODE_NAME = "cmd_guard"
STATUS_RATE_HZ = 20.0  # ~/status at most this often while its code stays the same
PUBLISHERS_CHECK_HZ = 1.0  # how often the other publishers on output_topic are listed
EXIT_ACK_S = 0.2  # on exit, wait at most this long for the controller to take the zeros

PARAMS = [
    Param("input_topic", str, "joint velocity commands in (std_msgs/Float64MultiArray): remap the "
          "commander's command_topic to it", read_only=True),
    Param("output_topic", str, "the controller's command topic (std_msgs/Float64MultiArray)", read_only=True),
    Param("timeout", float, "stop the arm when no valid command came within this (s); older "
          "commands (DDS source timestamp) are refused", (0.01, 5.0), live=True, sane=(0.0, 0.5),
          sane_reason="a dead commander's last velocity runs this long before the guard stops the arm"),
    Param("check_rate_hz", float, "how often the watchdog checks the command's age", (1.0, 1000.0),
          read_only=True),
    Param("zero_repeats", int, "zeros sent when the stream stops, one per check period, then nothing",
          (1, 100), live=True),
    Param("joint_count", int, "values a command must have; other lengths are refused", (1, 64),
          read_only=True),
    REALTIME_PRIORITY,
]


class CmdGuardNode(PackageNode):
    """The ROS shell of safety.command_guard.CommandGuard: parameters, topics, timers, logs, the exit."""

    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        self.params = p = declare_parameters(self, PARAMS, f"{NODE_NAME}.yaml", overrides,
                                             apply=self._apply_parameters)
        request_realtime(p["realtime_priority"], self.get_logger())
        self.input_name = self.resolve_topic_name(p["input_topic"])
        self.output_name = self.resolve_topic_name(p["output_topic"])
        if self.input_name == self.output_name:
            raise ValueError(f"input_topic and output_topic are both {self.input_name}: the guard would "
                             "forward its own output; remap the commander's command_topic to another topic")
        self.guard = CommandGuard(joint_count=p["joint_count"], timeout=p["timeout"],
                                  zero_repeats=p["zero_repeats"], input_name=self.input_name,
                                  output_name=self.output_name)
        period = 1.0 / p["check_rate_hz"]
        if period > p["timeout"]:
            self.get_logger().warn(f"check period {period:g} s is longer than the timeout "
                                   f"{p['timeout']:g} s: the arm stops up to one check period after it")
        self._zero = Float64MultiArray(data=[0.0] * p["joint_count"])
        self._others: tuple[str, ...] = ()  # other nodes publishing on output_topic, as last checked
        self.pub = topics.advertise(self, Float64MultiArray, p["output_topic"], topics.CONTROL_QOS)
        self.cycles = CycleMonitor(period, self.throttled)
        self.status = StatusPublisher(self, cycles=self.cycles, min_period_s=1.0 / STATUS_RATE_HZ)
        self.sub = topics.subscribe(self, Float64MultiArray, p["input_topic"], self._on_command,
                                    topics.CONTROL_QOS)
        self.timer = self.create_timer(period, self._check)
        self.publishers_timer = self.create_timer(1.0 / PUBLISHERS_CHECK_HZ, self._check_publishers)
        self._exited = False  # on_exit has not run: the zeros are still due on the way out
        self.get_logger().info(
            f"guarding {self.input_name} -> {self.output_name}: {p['joint_count']} joints, zeros "
            f"{p['zero_repeats']}x when no valid command for {p['timeout']:g} s (checked at "
            f"{p['check_rate_hz']:g} Hz)")

    @property
    def stops(self) -> int:
        """Times the guard stopped a moving arm."""
        return self.guard.stops

    @property
    def refused(self) -> int:
        """Messages not forwarded (wrong length, NaN/Inf, too old)."""
        return self.guard.refused

    def _apply_parameters(self, changes: dict) -> None:
        """The live parameters (ros2 param set); the rest are read-only (ros/params.py)."""
        if "timeout" in changes:
            self.guard.timeout_ns = int(changes["timeout"] * 1e9)
        if "zero_repeats" in changes:
            self.guard.zero_repeats = changes["zero_repeats"]

    def _act(self, verdict: Verdict, msg: Float64MultiArray | None = None) -> None:
        """Publish what the guard decided (the message, or a zero), then log its notes."""
        if verdict.forward:
            self.pub.publish(msg)  # unchanged, at once
        elif verdict.zero:
            self.pub.publish(self._zero)
        for level, key, text in verdict.notes:
            if key is not None:
                getattr(self.throttled, level)(key, text)
            elif level == "warn":  # one call site per severity: rclpy refuses a site that changes it
                self.get_logger().warn(text)
            else:
                self.get_logger().info(text)

    def _on_command(self, msg: Float64MultiArray, info: dict) -> None:
        wall, mono = time.time_ns(), time.monotonic_ns()
        sent = info.get("source_timestamp") or info.get("received_timestamp") or 0
        self._act(self.guard.on_command(msg.data, sent, wall, mono), msg)

    def _check(self) -> None:
        self.cycles.tick()
        wall, mono = time.time_ns(), time.monotonic_ns()
        self._act(self.guard.check(wall, mono))
        code, reason, values = self.guard.status(wall, mono)
        self.status.publish(code, reason, **values)

    def _check_publishers(self) -> None:
        """WARN when another node publishes on output_topic: the guard cannot stop it."""
        me = (self.get_namespace(), self.get_name())
        infos = self.get_publishers_info_by_topic(self.output_name)
        others = tuple(sorted(
            (i.node_namespace.rstrip("/") + "/" + i.node_name) if i.node_name else "(unknown node)"
            for i in infos if (i.node_namespace, i.node_name) != me))
        if others == self._others:
            return
        self._others = others
        if others:
            self.get_logger().warn(
                f"{', '.join(others)} also publish{'es' if len(others) == 1 else ''} on {self.output_name}: "
                f"the guard cannot stop {'it' if len(others) == 1 else 'them'}; remap the commander's "
                f"command_topic to {self.input_name}")
        else:
            self.get_logger().info(f"the guard is the only publisher on {self.output_name} again")

    # --- exit ---------------------------------------------------------------------------------------
    def on_exit(self) -> None:
        """The last barrier: zero `zero_repeats` times and wait up to EXIT_ACK_S for the controller
        to take them. ros.runner calls it on SIGINT, SIGTERM or an error in spin, while the
        context can still publish; destroy_node calls it otherwise (an in-process graph's end)."""
        if getattr(self, "_exited", True):  # done already, or the constructor did not get this far
            return
        self._exited = True
        moving = self.guard.exit()
        zero_repeats = self.guard.zero_repeats
        try:
            if not self.context.ok():
                raise RuntimeError("the ROS context is shut down")
            for _ in range(zero_repeats):
                self.pub.publish(self._zero)
            self.pub.wait_for_all_acked(Duration(seconds=EXIT_ACK_S))
        except Exception as err:  # noqa: BLE001 - the way out goes on; say what could not be done
            if moving:
                self.get_logger().error(f"exiting: no zero sent on {self.output_name} ({err}); the "
                                        "controller keeps the last command it had")
            return
        if moving:
            self.guard.stops += 1
        self.get_logger().info(f"exiting: {zero_repeats} zeros sent on {self.output_name}"
                               + (" (arm stopped)" if moving else ""))

    def destroy_node(self) -> None:
        self.on_exit()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(CmdGuardNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
