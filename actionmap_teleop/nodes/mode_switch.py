"""Mode-switching baseline: a 2-axis stick drives two Cartesian DOFs of the hand at a time.

Subscribes  /joy (sensor_msgs/Joy), /joint_states (sensor_msgs/JointState).
Publishes   joint velocities (std_msgs/Float64MultiArray, one per arm joint of the `robot`
            profile, rad/s, in its order; the Panda's 7) on the velocity controller's
            command topic at `rate_hz`, and the
            current mode (std_msgs/String: xy, xz, yz, yaw_pitch, pitch_roll, yaw_roll)
            latched (transient local), on every change and once a second.
Calls       the reset service (std_srvs/Trigger) on the reset button, asynchronously.

Buttons act on press edges, as joy_teleop counts them: a press is the first message with the
button down, so one already held in the first Joy counts. `next_mode_button` /
`previous_mode_button` cycle through the six modes (wrapping around), `reset_button` resets
the robot. After a reset the node holds still until the stick has been centred, so a stick
that is still deflected does not drive the freshly reset robot away. `enable_button` (-1: none) is a deadman.
The stick-to-twist mapping of each mode is documented in `actionmap_teleop.cartesian.modes`.
What is decided from the inputs (mode, press edges, the reset hold, freshness, the Cartesian
step) is `actionmap_teleop.cartesian.mode_switch.ModeSwitcher`, without ROS; this node holds
the parameters, the topics, the reset call and the shaped output.

Stopping: when the joystick input goes stale (no Joy for `input_timeout` s, by arrival
on the node clock, or a Joy whose header stamp is further than that from the node clock:
late, from the future or from another clock), the joint state goes stale
(`joint_state_timeout`), a message is invalid, the DLS solve is not finite, or the
deadman is released, the node decelerates within the arm's acceleration limits, publishes
zero `zero_repeats` times (one per period) and then nothing until input is fresh again.
Every command goes through ros.command_output: shaped (`shaper`: each period's change
within the acceleration and jerk limits, the whole vector by one factor; status
ACCEL_LIMITED while it holds the change back), and on SIGINT, SIGTERM or an error the node
decelerates and sends zeros before it exits. The joy driver must therefore repeat its message
while the stick is held (joy's `autorepeat_rate`, 20 Hz by default).

Lockstep (`lockstep: true`, for a sim_robot in lockstep; actionmap_teleop.graph.live_loop):
no timer; every Joy received is answered with exactly one command (a halt with one zero),
and inputs are not judged by their age on the wall clock: one sim step per Joy, the same run
however slow the machine.

While the stick is deflected the DOFs it does not drive are held in closed loop (gain
`hold_gain`), and motion towards a singularity slows down and stops between the Jacobian
condition numbers `lower_singularity_threshold` and `hard_stop_singularity_threshold`
(actionmap_teleop.cartesian.hold). Near a position limit the whole command is scaled so
no joint moves towards its bound (actionmap_teleop.safety.limits). Every period the node publishes its status
(diagnostic_msgs/DiagnosticStatus, "CODE: reason", actionmap_teleop.ros.status) on
`~/status`, and it relays the sim's COLLISION_REFUSED from `robot_status_topic`.

`robot` (read-only, default panda) names the arm's profile (robot/profile.py): its joints,
limits and kinematics. An arm of fewer than 6 joints (the SO-101's 5) cannot hold a mode's 4
held DOFs while moving its 2: the start-up log names those modes, and the damped least
squares holds what it can.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.time import Time
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import String
from std_srvs.srv import Trigger

from actionmap_teleop.cartesian import HoldSettings, Mode, Scales
from actionmap_teleop.cartesian.mode_switch import (
    BUTTON_PARAMS,
    HOLD_TUNING,
    Buttons,
    JoySettings,
    ModeSwitcher,
    arm_warning,
)
from actionmap_teleop.joy.mapping import JoyInputError
from actionmap_teleop.robot.profile import RobotProfile, load_profile
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.command_output import ROBOT_PARAM, SHAPER_PARAMS, CommandOutput
from actionmap_teleop.ros.messages import ReceiptStamp, joint_problem, stamp_problem
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.realtime import REALTIME_PRIORITY, CycleMonitor, request_realtime
from actionmap_teleop.ros.runner import run_node
from actionmap_teleop.ros.status import StatusCode, StatusPublisher, fresh_refusal, read_status
from actionmap_teleop.ros.throttled_log import ThrottledLogger
from actionmap_teleop.status_codes import Problem

NODE_NAME = "mode_switch"
RESET_TIMEOUT_S = 5.0  # a reset call unanswered this long is given up (the sim may have died)

MODE_QOS = topics.MODE_QOS  # latched: a late subscriber (a GUI, a logger) learns the mode at once

_INDEX = (-1, 63)
PARAMS = [
    ROBOT_PARAM,
    Param("joy_topic", str, "sensor_msgs/Joy input", read_only=True),
    Param("joint_state_topic", str, "sensor_msgs/JointState input", read_only=True),
    Param("command_topic", str, "joint velocity command output (Float64MultiArray)", read_only=True),
    Param("mode_topic", str, "current mode output (std_msgs/String, latched)", read_only=True),
    Param("reset_service", str, "std_srvs/Trigger service that resets the robot", read_only=True),
    Param("axis_horizontal", int, "Joy axis of stick left/right (left = +1); -1 disables", _INDEX, live=True),
    Param("axis_vertical", int, "Joy axis of stick forward/back (forward = +1); -1 disables", _INDEX,
          live=True),
    Param("deadzone", float, "dead zone on each axis; the rest is rescaled to [0, 1]", (0.0, 0.95),
          live=True),
    Param("scale_linear", float, "hand speed at full deflection in translation modes, m/s", (0.0, 1.0),
          live=True),
    Param("scale_angular", float, "hand angular speed at full deflection in rotation modes, rad/s",
          (0.0, 3.0), live=True),
    Param("enable_button", int, "deadman button that must be held to move; -1: none", _INDEX, live=True),
    Param("next_mode_button", int, "button that switches to the next mode; -1 disables", _INDEX, live=True),
    Param("previous_mode_button", int, "button that switches to the previous mode; -1 disables", _INDEX,
          live=True),
    Param("reset_button", int, "button that calls the reset service; -1 disables", _INDEX, live=True),
    Param("initial_mode", str, "mode at start: xy, xz, yz, yaw_pitch, pitch_roll or yaw_roll",
          read_only=True),
    Param("rate_hz", float, "command publishing rate", (1.0, 1000.0), read_only=True),
    Param("lockstep", bool, "one command per Joy received, none from a timer (a sim_robot in lockstep)",
          read_only=True),
    REALTIME_PRIORITY,
    Param("input_timeout", float, "Joy older than this (s, by arrival) stops the robot", (0.01, 5.0),
          live=True),
    Param("joint_state_timeout", float, "joint state older than this (s) stops the robot", (0.01, 5.0),
          live=True),
    Param("damping", float, "damped least-squares lambda^2 away from singularities", (0.0, 1.0), live=True),
    Param("singularity_threshold", float, "manipulability below which the damping rises", (0.0, 1.0),
          live=True),
    Param("singularity_damping", float, "extra lambda^2 reached at manipulability 0", (0.0, 10.0), live=True),
    Param("zero_repeats", int, "zero commands sent on each transition to halted, one per period", (1, 100),
          read_only=True),
    Param("joint_limit_margin", float, "within this of a position limit (rad) the command slows", (0.0, 1.0),
          live=True),
    Param("hold_gain", float, "1/s: gain pulling the DOFs the stick does not drive back to where they "
          "were when motion started; 0: open loop", (0.0, 50.0), live=True),
    Param("lower_singularity_threshold", float, "Jacobian condition number from which motion towards a "
          "singularity slows down", (1.0, 1000.0), live=True),
    Param("hard_stop_singularity_threshold", float, "Jacobian condition number at which motion towards a "
          "singularity stops", (1.0, 1000.0), live=True),
    Param("robot_status_topic", str, "the robot's status (diagnostic_msgs/DiagnosticStatus)", read_only=True),
    *SHAPER_PARAMS,
]


class ResetCall:
    """The reset service (std_srvs/Trigger) called asynchronously, one call at a time; a call
    unanswered for RESET_TIMEOUT_S is given up. `on_reset` runs when a call succeeds."""

    def __init__(self, node: PackageNode, service: str, on_reset: Callable[[], None]) -> None:
        self.node = node
        self.client = node.create_client(Trigger, service)
        self.on_reset = on_reset
        self._future = None
        self._sent: Time | None = None

    def pending(self) -> bool:
        """A call is on its way (one unanswered too long is cancelled here, and logged)."""
        if self._future is None:
            return False
        if (self.node.get_clock().now() - self._sent).nanoseconds * 1e-9 > RESET_TIMEOUT_S:
            self.node.get_logger().error(f"reset call unanswered after {RESET_TIMEOUT_S:g} s: giving up")
            self._future.cancel()
            self._future = None
            return False
        return True

    def call(self) -> None:
        self._sent = self.node.get_clock().now()
        self._future = self.client.call_async(Trigger.Request())
        self._future.add_done_callback(self._done)

    def _done(self, future) -> None:
        if future is not self._future:
            return  # a call given up on
        self._future = None
        if future.cancelled():
            return
        try:
            result = future.result()
        except Exception as err:  # noqa: BLE001 - any failure of the call is only logged
            self.node.get_logger().error(f"reset failed: {err}")
            return
        if result is not None and result.success:
            self.on_reset()
        else:
            self.node.get_logger().error(f"reset refused: {getattr(result, 'message', 'no response')}")


class ModeSwitchNode(PackageNode):
    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        p = declare_parameters(self, PARAMS, "mode_switch.yaml", overrides, apply=self._apply_parameters)
        request_realtime(p["realtime_priority"], self.get_logger())
        self._p = p
        mode = Mode.from_label(p["initial_mode"])
        Buttons.from_params(p)

        self._robot = load_profile(p["robot"])
        self._kin = self._robot.kinematics()  # of the hand frame
        self._dt = 1.0 / p["rate_hz"]
        self._lockstep = p["lockstep"]
        self._core = ModeSwitcher(self._kin, mode, self._dt, self._lockstep)  # what is decided (cartesian)
        self._robot_status = None

        # Halted until fresh input; shaped within the acceleration limits; zeros on the way out.
        self._output = CommandOutput(self, p["command_topic"], self._dt, p, self._robot.motion_limits())
        self._mode_pub = topics.advertise(self, String, p["mode_topic"], MODE_QOS)
        self.cycles = CycleMonitor(1.0 / p["rate_hz"], self.throttled)
        self.status = StatusPublisher(self, cycles=self.cycles)
        self._reset = ResetCall(self, p["reset_service"], self._on_reset)
        joy = topics.subscribe(self, Joy, p["joy_topic"], self._on_joy, topics.JOY_QOS)
        self.unstamped = ReceiptStamp(self.get_logger(), "Joy", joy.topic_name)
        # Best effort matches any publisher's reliability; only the newest state matters.
        topics.subscribe(self, JointState, p["joint_state_topic"], self._on_joint_state, topics.SENSOR_QOS)
        topics.subscribe(self, DiagnosticStatus, p["robot_status_topic"], self._on_robot_status,
                         topics.STATUS_QOS)
        if not self._lockstep:
            self.create_timer(1.0 / p["rate_hz"], self._on_tick)
        self.create_timer(1.0, self._publish_mode)
        self._publish_mode()
        self.get_logger().info(
            f"mode {mode.label}; next={p['next_mode_button']} previous={p['previous_mode_button']} "
            f"reset={p['reset_button']} enable={p['enable_button']}; {joy.topic_name} -> "
            f"{self._output.topic_name}, mode on {self._mode_pub.topic_name}"
        )
        self._log_robot(self._robot)

    @property
    def mode(self) -> Mode:
        return self._core.mode

    @property
    def robot(self) -> RobotProfile:
        return self._robot

    def _log_robot(self, robot: RobotProfile) -> None:
        """The arm, and the modes it cannot hold every DOF of (fewer than 6 joints)."""
        log = self.get_logger()
        log.info(f"robot {robot.name}: {robot.n_joints} joints ({', '.join(robot.arm_joints)}), "
                 f"hand frame {robot.hand_frame}")
        warning = arm_warning(robot, self._kin)
        if warning:
            log.warn(warning)

    def _apply_parameters(self, changes: dict) -> None:
        """The live parameters are read where they are used (`_param`); check the buttons, pass
        the shaper's on (ros.command_output)."""
        Buttons.from_params({**self._p, **changes})
        self._output.apply(changes)
        self.get_logger().debug(f"applied {', '.join(changes)} (read where used, from the next message)")

    def on_exit(self) -> None:
        """ros.runner, before the context goes: decelerate, then zeros (ros.command_output).
        A node refused in __init__ (an unknown robot, a bad parameter) never published."""
        output = getattr(self, "_output", None)
        if output is not None:
            output.stop()

    def _param(self, name: str):
        # Tunable parameters are read live so `ros2 param set` takes effect.
        return self.get_parameter(name).value

    # --- input -----------------------------------------------------------------------------

    def _on_joy(self, msg: Joy) -> None:
        self._take_joy(msg)
        if self._lockstep:
            self._step()  # the one answer to this Joy

    def _take_joy(self, msg: Joy) -> None:
        now = self.get_clock().now()
        self.unstamped.apply(msg.header, now)
        timeout = self._param("input_timeout")
        problem = None if self._lockstep else stamp_problem(now, msg.header.stamp, timeout, "Joy")
        if problem:  # late, from the future or from another clock: untrusted, like no input
            self.throttled.warn("stale-joy", f"{problem.reason}: stopping")
            self._core.lose_joy(problem)
            return
        try:
            update = self._core.take_joy(msg.axes, msg.buttons, now.nanoseconds, self._joy_settings(),
                                         self._reset.pending)
        except JoyInputError as err:  # too few axes (INVALID_INPUT), NaN/Inf (NONFINITE_INPUT)
            self.throttled.warn("bad-joy", f"{err}: stopping")
            self._core.lose_joy(err.problem)
            return
        if update.reset:
            self._request_reset()
        if update.pressed:
            self.get_logger().debug(f"buttons pressed: {sorted(update.pressed)}")
        if update.mode_step:
            which = "next" if update.mode_step > 0 else "previous"
            self.get_logger().debug(f"mode {update.before.label} -> {self._core.mode.label}: "
                                    f"{which}_mode_button pressed")
            self.get_logger().info(f"mode {self._core.mode.label}")
            self._publish_mode()

    def _joy_settings(self) -> JoySettings:
        """The live parameters a Joy is read with (button roles checked when they are set)."""
        axes = (self._param("axis_horizontal"), self._param("axis_vertical"))
        buttons = Buttons(*(self._param(name) for name in BUTTON_PARAMS))
        return JoySettings(axes, self._param("deadzone"), buttons)

    def _on_joint_state(self, msg: JointState) -> None:
        q, problem = joint_problem(msg, self._robot.arm_joints)
        if q is None:
            self.throttled.warn("bad-joint-state", f"{problem.reason}: stopping")
            self._core.lose_joint_state(problem)
            return
        self._core.take_joint_state(q, self.get_clock().now().nanoseconds)

    def _on_robot_status(self, msg: DiagnosticStatus) -> None:
        code, reason = read_status(msg)
        self._robot_status = (code, reason, self.get_clock().now())

    # --- reset -----------------------------------------------------------------------------

    def _request_reset(self) -> None:
        if self._reset.pending():
            return  # one reset at a time; the pending one will do
        if not self._reset.client.service_is_ready():
            self.throttled.warn("reset-unavailable",
                f"reset service {self._p['reset_service']} is not available")
            return
        self._core.begin_reset()
        # A reset puts the (simulated) arm at rest at home: no deceleration to carry over, or its
        # steps, arriving after the reset, would move the fresh arm. The sim has no limits to keep.
        self._output.reset()
        self._stop()
        self._reset.call()

    def _on_reset(self) -> None:
        self._output.reset()  # the robot is at rest at home: the next command starts from zero
        self.get_logger().info("robot reset; centre the stick to move again")

    # --- output ----------------------------------------------------------------------------

    def _on_tick(self) -> None:
        self.cycles.tick()
        self._step()

    def _step(self) -> None:
        """One period: halt when the core says why, else command its motion (in lockstep ages
        on the wall clock do not apply: the sim waits for this answer)."""
        core = self._core
        now_ns = self.get_clock().now().nanoseconds
        motion = (core.inactive(now_ns, self._param("input_timeout"), self._param("joint_state_timeout"))
                  or core.step(*self._motion_settings()))
        if isinstance(motion, Problem):
            self._halt(*motion)
            return
        shaped, resumed = self._output.move(motion.hold.velocity)
        if resumed:
            self.get_logger().info("input fresh: commanding motion")
        refused = fresh_refusal(self._robot_status, self.get_clock().now(), self._param("input_timeout"))
        status = core.status(motion, shaped.scale, refused)
        if status.warning is not None:
            self.throttled.warn(*status.warning)
        self.status.publish(status.code, status.reason, **status.values)
        self.debug_every("move", lambda: f"moving in mode {core.mode.label}: inputs fresh, stick "
                         f"({core.h:.3f}, {core.v:.3f}), twist {np.round(motion.twist, 3).tolist()}, "
                         f"status {status.code.name}")

    def _motion_settings(self) -> tuple[Scales, HoldSettings]:
        """The live parameters of a moving period (the scales also cap the hold's correction)."""
        scales = Scales(self._param("scale_linear"), self._param("scale_angular"))
        return scales, HoldSettings(max_correction=(scales.linear, scales.angular),
                                    **{name: self._param(name) for name in HOLD_TUNING})

    def _halt(self, code: StatusCode, reason: str) -> None:
        """Decelerate within the limits, then zero `zero_repeats` times (one per period), then
        nothing."""
        if not self._output.halted:
            self.get_logger().info(f"stopping: {reason}")
        self.debug_every("halt", lambda: f"halted ({code.name}): {reason}")
        self._core.halt()  # moving again latches a fresh reference
        if self._stop():
            self.status.publish(code, reason, decelerating="true")
        else:
            self.status.publish(code, reason)

    def _stop(self) -> bool:
        """One period of the halt; True while still decelerating (lockstep: every Joy gets its
        one answer)."""
        return self._output.halt(answer=self._lockstep)

    def _publish_mode(self) -> None:
        self._mode_pub.publish(String(data=self._core.mode.label))


def main(args: list[str] | None = None) -> int:
    return run_node(ModeSwitchNode, args)


if __name__ == "__main__":
    sys.exit(main())
