"""`mapper`: a learned action map turning a 2-D action into joint velocities.

Subscribes to the action (sensor_msgs/Joy with exactly n axes, from `joy_input`; a
button 0 of 0 means the deadman is released), to sensor_msgs/JointState and to the
sim's status, and at `rate_hz` publishes std_msgs/Float64MultiArray joint velocities
(rad/s, the model's joint order) on the sim's command topic, and its status
(diagnostic_msgs/DiagnosticStatus, "CODE: reason", see actionmap_teleop.ros.status) on
`~/status`.

Every command goes through ros.command_output: shaped (`shaper`: each period's change
within the arm's acceleration and jerk limits, the whole vector by one factor,
safety.shaper; status ACCEL_LIMITED while it holds the change back), and on SIGINT, SIGTERM
or an error the node decelerates and sends zeros before it exits.

It halts — decelerates within those limits, then publishes zero `zero_repeats` times (one
per period), then nothing — when the
action or the joint state is older than `input_timeout` by header stamp (a stamp from the
future or from another clock counts as stale), when the deadman is released, when an
input is non-finite or malformed, or when the model returns a non-finite value. Of
several inputs only the latest to arrive is used. Near a position limit the whole
command is scaled so no joint moves towards its bound (actionmap_teleop.safety.limits).

Lockstep (`lockstep: true`, for a sim_robot in lockstep): no timer; every action received
is answered with exactly one command (a halt with one zero), so each Joy moves the sim one
step (actionmap_teleop.graph.live_loop), and inputs are not judged by their age on the wall
clock (the sim waits for the answer; a slow source must not change the run).

The model file is loaded only after its SHA-256 is found in the bundled
models/MANIFEST.json or in `model_allow_list` (actionmap_teleop.safety.model_check);
`verify_model: false` skips that, with an error-level log line, for development only (loading
then runs the file's code). An untrusted file stops the node with one FATAL line that says how
to trust it (untrusted_hint: `sha256sum ... >> my_maps.txt`, `model_allow_list`). A file
over `model_max_bytes` or a folder is refused from its stat, unread. A map must also be
plausible (maps.model_file.check_plausible: scales in range, probed velocities within a
multiple of the limits, zero at a = 0 as its kind promises), trusted or
not; `map_plausibility_check: false` skips that, loudly.
The file is read once: the digest checked and the map loaded are of the same bytes, and
the log names the real path (symlinks resolved) of the file they came from.

`robot` (read-only, default panda) names the arm's profile (robot/profile.py): the joint
states are read by its joint names, the command has one value per arm joint, in its order,
and its position, velocity, acceleration and jerk limits bound it. A map trained for
another robot (its file records the profile's name and chain hash; maps saved before
profiles count as Panda maps) is refused at start-up, in one FATAL line naming both, before
anything is published (exit code 1).
"""

from __future__ import annotations

import numpy as np
import torch
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.time import Time
from sensor_msgs.msg import JointState, Joy

from actionmap_teleop.control.map_command import MapCommand
from actionmap_teleop.maps.model_file import ActionMap, load_node_map
from actionmap_teleop.resources import bundled_map_file
from actionmap_teleop.robot.profile import load_profile
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.command_output import ROBOT_PARAM, SHAPER_PARAMS, CommandOutput
from actionmap_teleop.ros.messages import ReceiptStamp, joint_problem, stamp_problem
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.realtime import REALTIME_PRIORITY, CycleMonitor, request_realtime
from actionmap_teleop.ros.runner import run_node
from actionmap_teleop.ros.status import StatusCode, StatusPublisher, fresh_refusal, read_status
from actionmap_teleop.ros.throttled_log import ThrottledLogger
from actionmap_teleop.safety.model_check import ModelCheckError
from actionmap_teleop.safety.motion_status import motion_status

PARAMS = [
    ROBOT_PARAM,
    Param("model", str, "TorchScript action-map file; empty = the bundled default_model"),
    Param("default_model", str, "bundled map (in models/) used when `model` is empty"),
    Param("verify_model", bool, "load only models whose SHA-256 is in the manifest or allow list"),
    Param("model_manifest", str, "manifest of trusted digests; empty = the bundled models/MANIFEST.json"),
    Param("model_allow_list", str, "extra trusted digests (manifest JSON or sha256sum lines); empty = none"),
    Param("model_max_bytes", int, "a model file larger than this is refused from its stat, unread",
          (1, 1 << 40)),
    Param("map_plausibility_check", bool, "refuse maps whose scales or probed velocities are implausible "
          "(maps.model_file.check_plausible); false = development only, logged as an error"),
    Param("rate_hz", float, "control rate of the published joint velocities", (1.0, 1000.0)),
    REALTIME_PRIORITY,
    Param("lockstep", bool, "one command per action received, none from a timer (a sim_robot in lockstep)"),
    Param("step_on_input", bool, "also step as soon as a valid action arrives (lower latency; "
          "not while the shaper is on: its commands stay one period apart)",
          live=True),
    Param("input_timeout", float, "halt when the action or joint state is older than this (s)", (0.01, 5.0),
          live=True),
    Param("zero_repeats", int, "zero commands sent on each transition to halted, one per period", (1, 100),
          live=True),
    Param("joint_limit_margin", float, "within this of a position limit (rad) the command slows", (0.0, 1.0),
          live=True),
    Param("speed_scale", float, "multiplies the map's velocity before the limits", (0.0, 2.0), live=True),
    Param("zero_offset", bool, "subtract f(x, 0) for maps not odd by construction (AE)", live=True),
    *SHAPER_PARAMS,
    Param("action_topic", str, "input action (sensor_msgs/Joy with n axes)"),
    Param("joint_state_topic", str, "robot joint states (sensor_msgs/JointState)"),
    Param("command_topic", str, "joint velocity commands (std_msgs/Float64MultiArray)"),
    Param("robot_status_topic", str, "the robot's status (diagnostic_msgs/DiagnosticStatus)"),
]

Halt = tuple[StatusCode, str]


def untrusted_hint(path: str) -> str:
    """How to trust a map of one's own (`train` prints its sha256), for the refusal's FATAL line."""
    return (f"to trust it, list its digest: `sha256sum {path} >> my_maps.txt` (train printed it; "
            "a `train --all-kinds` folder's MANIFEST.json also serves), then "
            "`-p model_allow_list:=my_maps.txt`; `-p verify_model:=false` skips the check (development only)")


class MapperNode(PackageNode):
    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__("mapper", context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        self.params = p = declare_parameters(self, PARAMS, "mapper.yaml", overrides,
                                                  apply=self._apply_parameters)
        request_realtime(p["realtime_priority"], self.get_logger())
        # One state per step: extra intra-op threads only spin and steal the other nodes' CPU.
        torch.set_num_threads(1)
        self.robot = load_profile(p["robot"])
        path = p["model"] or str(bundled_map_file(p["default_model"], self.robot.name))
        self.get_logger().debug(f"model {path}: " + ("the `model` parameter" if p["model"] else
                                f"`model` is empty, so the bundled default_model {p['default_model']}"))
        self.map = self._load_model(path)  # refuses another robot's map: nothing published yet
        self.joints = list(self.robot.arm_joints)  # the map's too (checked on load)
        self.command = MapCommand(self.map, p["speed_scale"], p["zero_offset"],
                                  limits=self.robot.joint_limits(), limit_margin=p["joint_limit_margin"],
                                  dt=1.0 / p["rate_hz"], joint_names=self.joints)
        self.timeout = p["input_timeout"]
        self.action: Joy | None = None
        self.state: JointState | None = None
        self.robot_status: tuple[StatusCode | None, str, Time] | None = None
        self.halt_reason, self.halt_code = "waiting for input", None
        # Halted until fresh input; shaped within the acceleration limits; zeros on the way out.
        self.output = CommandOutput(self, p["command_topic"], 1.0 / p["rate_hz"], p,
                                    self.robot.motion_limits())
        self.cycles = CycleMonitor(1.0 / p["rate_hz"], self.throttled)
        self.status = StatusPublisher(self, cycles=self.cycles)
        action = topics.subscribe(self, Joy, p["action_topic"], self._on_action, topics.CONTROL_QOS)
        state = topics.subscribe(self, JointState, p["joint_state_topic"], self._on_state, topics.CONTROL_QOS)
        self.unstamped = ReceiptStamp(self.get_logger(), "action", action.topic_name)
        self.action_received: Time | None = None
        topics.subscribe(self, DiagnosticStatus, p["robot_status_topic"], self._on_robot_status,
                         topics.STATUS_QOS)
        self.lockstep = p["lockstep"]
        self.timer = None if self.lockstep else self.create_timer(1.0 / p["rate_hz"], self._tick)
        meta = self.map.metadata
        self.get_logger().info(
            f"loaded {meta.kind.upper()} map {self.map.path} ({self.map.parameter_count} parameters, "
            f"Lipschitz bound {meta.lipschitz_bound:.3g}); {action.topic_name} + "
            f"{state.topic_name} -> {self.output.topic_name} "
            + ("in lockstep (one command per action)" if self.lockstep else f"at {p['rate_hz']:g} Hz")
            + ("; shaped to " + f"{p['shaper_limit_scale']:g} x the acceleration limits" if p["shaper"]
               else "; shaper off")
        )

    def _apply_parameters(self, changes: dict) -> None:
        """The live parameters (ros2 param set); the rest are read-only (ros/params.py)."""
        if "speed_scale" in changes:
            self.command.speed_scale = changes["speed_scale"]
        if "joint_limit_margin" in changes:
            self.command.limit_margin = changes["joint_limit_margin"]
        if "zero_offset" in changes:
            self.command.subtract_zero = changes["zero_offset"] and self.map.metadata.kind == "ae"
        if "input_timeout" in changes:
            self.timeout = changes["input_timeout"]
        self.output.apply(changes)
        self.get_logger().debug(f"applied {', '.join(changes)} to the command and its output")
        # step_on_input is read from self.params, which declare_parameters keeps current.

    @property
    def halted(self) -> bool:
        return self.output.halted

    def on_exit(self) -> None:
        """ros.runner, before the context goes: decelerate, then zeros (ros.command_output).
        A node refused in __init__ (a bad or another robot's map) has no output yet: it never
        published, so there is nothing to stop."""
        output = getattr(self, "output", None)
        if output is not None:
            output.stop()

    def _load_model(self, path: str) -> ActionMap:
        """Read the model file once; check the digest of those bytes and load the map from them,
        if it was trained for this robot (maps.model_file.check_robot)."""
        try:
            return load_node_map(path, self.params, self.get_logger(), robot=self.robot, driver="this mapper")
        except ModelCheckError as err:  # name the way out: the allow list (or, for development, no check)
            raise ModelCheckError(f"{err}; {untrusted_hint(path)}") from None

    def _on_action(self, msg: Joy) -> None:
        # The latest to arrive wins; its stamp, and the time it arrived, decide whether it is used.
        self.action_received = self.get_clock().now()
        self.unstamped.apply(msg.header, self.action_received)
        self.action = msg
        if self.lockstep:
            self._step()
        elif self.params["step_on_input"] and not self.output.halted and not self.output.shaping:
            # Answer the stick now instead of at the next tick, and restart the period so
            # the rate stays what it was. Halting stays with the timer: one zero a period.
            # Not with the shaper: its bounds are per period, so commands stay one period
            # apart (a step on input lands at any time after the last tick).
            self._tick()
            self.timer.reset()

    def _on_state(self, msg: JointState) -> None:
        self.state = msg

    def _on_robot_status(self, msg: DiagnosticStatus) -> None:
        code, reason = read_status(msg)
        self.robot_status = (code, reason, self.get_clock().now())

    def _inputs(self, now: Time) -> tuple[np.ndarray, np.ndarray] | Halt:
        """(q, a) when both inputs are fresh and valid, else (code, reason) to halt."""
        if self.action is None:
            return StatusCode.STALE_INPUT, "no action received yet"
        if self.state is None:
            return StatusCode.STALE_STATE, "no joint state received yet"
        # In lockstep the sim waits for this answer: the state is its latest however long the
        # source took to act on it, and age by the wall clock would make the run the machine's.
        problem = None if self.lockstep else self._stale(now)
        if problem:
            return problem
        if len(self.action.buttons) > 0 and self.action.buttons[0] == 0:
            return StatusCode.DEADMAN_RELEASED, "deadman released"
        a = np.asarray(self.action.axes, dtype=float)
        if a.shape != (self.map.metadata.action_dim,):
            return StatusCode.INVALID_INPUT, f"action has {a.size} axes, the map takes {self.map.action_dim}"
        if not np.all(np.isfinite(a)):
            return StatusCode.NONFINITE_INPUT, f"non-finite action {a.tolist()}"
        q, problem = joint_problem(self.state, self.joints)
        if q is None:
            return problem
        return q, a

    def _stale(self, now: Time) -> Halt | None:
        """Why the action or the joint state is too old by its stamp or arrival, if it is."""
        problem = stamp_problem(now, self.action.header.stamp, self.timeout, "action")
        if problem:
            return problem
        received = (now - self.action_received).nanoseconds * 1e-9
        if received > self.timeout:  # a stamp from the future does not buy time
            return StatusCode.STALE_INPUT, f"no action for {received:.3f} s (timeout {self.timeout:g} s)"
        return stamp_problem(now, self.state.header.stamp, self.timeout, "joint state",
                             StatusCode.STALE_STATE)

    def _tick(self) -> None:
        self.cycles.tick()
        self._step()

    def _step(self) -> None:
        now = self.get_clock().now()  # one read per step: each is a call into rcl (README, Benchmarks)
        inputs = self._inputs(now)
        if isinstance(inputs[0], StatusCode):
            self._halt(*inputs)
            return
        command = self.command(*inputs)
        if command is None:
            self._halt(StatusCode.NONFINITE_MODEL_OUTPUT, "the model returned a non-finite velocity")
            return
        shaped, resumed = self.output.move(command.velocity)
        if resumed:
            self.get_logger().info("input fresh: commanding motion")
        self._report_motion(command, shaped.scale, now)
        self.debug_every("move", lambda: self._motion_debug(inputs[1], shaped.scale, now))

    def _motion_debug(self, action: np.ndarray, accel_scale: float, now: Time) -> str:
        """Why the mapper moves: fresh inputs (their ages against the timeout) and the command's scales."""
        age = "" if self.lockstep else (
            f"action {(now - Time.from_msg(self.action.header.stamp)).nanoseconds * 1e-9:.3f} s old, "
            f"joint state {(now - Time.from_msg(self.state.header.stamp)).nanoseconds * 1e-9:.3f} s old "
            f"(timeout {self.timeout:g} s), ")
        return (f"moving: inputs fresh, {age}a = {np.round(action, 3).tolist()}, "
                f"shaper scale {accel_scale:.3g}")

    def _report_motion(self, command, accel_scale: float, now: Time) -> None:
        refused = fresh_refusal(self.robot_status, now, self.timeout)
        status = motion_status(command.limit_scale, command.joint_limit, command.scale, refused=refused,
                               accel_scale=accel_scale)
        if status.warning is not None:
            self.throttled.warn(*status.warning)
        self.status.publish(status.code, status.reason, **status.values)

    def _halt(self, code: StatusCode, reason: str) -> None:
        """Decelerate within the limits, then zero `zero_repeats` times, then nothing (in
        lockstep one command per action: the sim steps only when answered)."""
        was_halted = self.output.halted
        decelerating = self.output.halt(answer=self.lockstep)
        if not was_halted:
            self.get_logger().warn(f"halted: {reason}")
        elif code != self.halt_code:  # once per change of why, not per new age in the same reason
            self.get_logger().info(f"halted: {reason}")
        self.halt_reason, self.halt_code = reason, code
        self.debug_every("halt", lambda: f"halted ({code.name}): {reason}"
                         + ("; decelerating" if decelerating else ""))
        if decelerating:
            self.status.publish(code, reason, decelerating="true")
        else:
            self.status.publish(code, reason)


def main(args: list[str] | None = None) -> int:
    return run_node(MapperNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
