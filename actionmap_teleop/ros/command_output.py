"""The one way a commander's joint velocities reach the command topic (mapper, mode_switch).

A ros2_control JointGroupVelocityController keeps the last velocity it was sent until the
next message, and a real arm refuses a stream whose velocity jumps. So every command goes
through safety.shaper's OutputStage, and this publishes what it returns:

- **moving**: the request is shaped (the velocity, acceleration and jerk limits of the
  robot times `shaper_limit_scale`, the whole vector by one factor) and published;
- **halting** (once per period, or once per action in lockstep): while the last command is
  not zero, the next step of a deceleration within the same limits; then zero
  `zero_repeats` times (one per period), then nothing, so a halted node never competes
  with another command source (safety.halt);
- **exiting** (`stop()`, from ros.runner on SIGINT, SIGTERM or an error in spin, while the
  context can still publish): the same deceleration in real time, one period per step,
  then the zeros. The last message on the topic after any way out that can publish is
  zero; for SIGKILL, `cmd_guard` beside the controller publishes it.

With `shaper: false` requests go out as they are and a halt is a step to zero (the
experiments and the lockstep replays, whose recorded runs had no shaper).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from actionmap_teleop.robot.limits import MotionLimits
from actionmap_teleop.robot.profile import bundled_robots, default_profile
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.messages import velocity_command
from actionmap_teleop.ros.params import Param
from actionmap_teleop.safety.shaper import OutputStage, Shaped

SHAPER_PARAMS = [
    Param("shaper", bool, "bound each command's change by the robot's acceleration and jerk limits "
          "(a halt decelerates); false: requests and halts go out as they are", live=True),
    Param("shaper_limit_scale", float, "fraction of the robot's velocity, acceleration and jerk limits "
          "the shaper allows", (0.01, 1.0), live=True),
]
# The arm a commander drives (mapper, mode_switch): its joints, limits and kinematics.
ROBOT_PARAM = Param("robot", str, "robot profile the node drives: one of the bundled "
                    f"{', '.join(bundled_robots())} (config/robots/), or the path of a profile YAML file",
                    read_only=True)
EXIT_STOP_MAX_S = 2.0  # the longest deceleration on exit


class CommandOutput:
    """Publishes a commander's OutputStage on its command topic (module docstring).

    `limits`: the robot's (RobotProfile.motion_limits(), one entry per arm joint); default
    the Panda's."""

    def __init__(self, node: Node, topic: str, dt: float, params: dict,
                 limits: MotionLimits | None = None) -> None:
        self.node = node
        self.dt = dt
        self.pub = topics.advertise(node, Float64MultiArray, topic, topics.CONTROL_QOS)
        self.topic_name = self.pub.topic_name
        limits = limits or default_profile().motion_limits()
        self.stage = OutputStage(limits, dt, params["zero_repeats"], params["shaper"],
                                 params["shaper_limit_scale"])
        self._msg = Float64MultiArray()  # refilled every period: publish serialises it at once
        self._limited = False

    @property
    def halted(self) -> bool:
        return self.stage.halted

    @property
    def shaping(self) -> bool:
        return self.stage.shaping

    def apply(self, changes: dict) -> None:
        """The live parameters of SHAPER_PARAMS and zero_repeats (the node's on-set hook)."""
        if "shaper" in changes:
            self.stage.shaping = bool(changes["shaper"])
        if "shaper_limit_scale" in changes:
            self.stage.set_limit_scale(changes["shaper_limit_scale"])
        if "zero_repeats" in changes:
            self.stage.latch.repeats = int(changes["zero_repeats"])

    def move(self, request: Sequence[float]) -> tuple[Shaped, bool]:
        """Publish the (shaped) command towards `request`; (what was sent, whether it ended a halt)."""
        shaped, resumed = self.stage.move(request)
        self._log_change(shaped.scale < 1.0)
        self.pub.publish(velocity_command(shaped.velocity, self._msg))
        return shaped, resumed

    def halt(self, answer: bool = False) -> bool:
        """Once per period while halted; True while the halt is still decelerating (OutputStage)."""
        velocity, decelerating = self.stage.halt(answer)
        if velocity is not None:
            self.pub.publish(velocity_command(velocity, self._msg))
        return decelerating

    def reset(self) -> None:
        """The robot is at rest (it was reset): the next command starts from zero."""
        self.stage.shaper.reset()

    def stop(self) -> float:
        """On the way out: the stage's exit commands in real time, one period apart; the
        seconds it took."""
        start = time.monotonic()
        commands = self.stage.exit_commands(max_steps=int(EXIT_STOP_MAX_S / self.dt))
        for i, velocity in enumerate(commands):
            self.pub.publish(velocity_command(velocity, self._msg))
            if i + 1 < len(commands):
                time.sleep(self.dt)
        return time.monotonic() - start

    def _log_change(self, limited: bool) -> None:
        if limited != self._limited:
            self._limited = limited
            self.node.get_logger().debug(
                "shaper: holding the command change to the acceleration limits" if limited
                else "shaper: command follows the request")
