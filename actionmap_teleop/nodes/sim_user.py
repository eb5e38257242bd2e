"""`sim_user`: a simulated person with a joystick doing the cup task (sensor_msgs/Joy out).

Subscribes  `joint_state_topic` (sensor_msgs/JointState: the arm and the fingers),
            `cup_state_topic` (std_msgs/String, JSON TaskSnapshot from sim_robot: the cup,
            its contents, the reset counter) and `mode_topic` (std_msgs/String: what the
            mode-switching interface shows). That is what the person sees, each
            `reaction_delay` s late.
Publishes   `joy_topic` (sensor_msgs/Joy, `joy_axes` axes and `joy_buttons` buttons) at
            `rate_hz`, stamped with the node clock, like the joy driver with autorepeat;
            `~/progress` (std_msgs/String, JSON, latched): the plan's progress
            {"strategy", "finished", "why", "target", "log": [[t, what], ...]} on every change.

The plan (actionmap_teleop.sim_user.plan): the scripted demos' via-points of the grip point
(pre-grasp, grasp, lift, over the red container, pour, untilt, over the green bin, release),
the gripper button (`gripper_button`, for the gripper_button node) pressed at the grasp
and the release. Strategies (`strategy`):
- `greedy_map`: METHOD §6's greedy user through the learned map: K sampled actions, each
  predicted through the SAME model file the mapper loads (`model` / `default_model`, with
  the mapper's `speed_scale` and `zero_offset`), the one that brings the grip point closest
  to the target wins; the stick is set so joy_input (its mapping read from
  `joy_input_config`) outputs exactly that action, plus `stick_noise`.
- `mode_switching`: picks the mode whose two DOFs hold most of the error (hysteresis; at
  the pour it lines the cup up before it tips it), presses mode_switch's next/previous
  buttons (read from `mode_switch_config`) one at a time, waiting until the mode topic shows
  the new mode, and deflects the stick along the error's projection on the mode's axes.
Lockstep (`lockstep`, for a sim in lockstep; actionmap_teleop.ros.lockstep): no timer; the
first Joy goes out once /joy has a subscriber, then one in answer to each joint state, and
the user's clock is the sim's: `tick_period` s per joint state. The run then does not depend
on the machine's speed, and its /joy is a recording that joy_player replays to the same run.
The arm is the `robot` parameter's (read-only, default panda; = sim_robot's): its profile's
joints are read from /joint_states (then its fingers: the Panda's, or the sim's generic
gripper's `<robot>_finger_joint1/2`), its grip point and hand frame are what the plan and
the policies steer, the scene is placed for it as sim_robot places it (an explicit
`scene_file` as is), and `home_pose` left at the Panda's ready pose means its profile's home.
A greedy user's map must be a map of that arm (refused otherwise, as by the mapper).
Actions and deflections are bounded by `action_norm`. After `time_limit` s from its first
decision, or when the plan is done, the user lets go of the stick (zero axes, still published).

A model file is code: it is loaded only if its SHA-256 is trusted (models/MANIFEST.json or
`model_allow_list`), as in the mapper (read once: the bytes checked are the bytes loaded).
Bad input (a joint state without the arm joints or with NaN, an unreadable cup state) is
ignored with a throttled warning; the user then acts on what it saw last, and never
publishes a non-finite axis.
"""

from __future__ import annotations

import json
import math

import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import String

from actionmap_teleop.maps.model_file import ActionMap, load_node_map
from actionmap_teleop.resources import bundled_map_file
from actionmap_teleop.robot.profile import RobotProfile, bundled_robots, load_profile, parameter_home
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.lockstep import LockstepTicks
from actionmap_teleop.ros.messages import joint_problem
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.runner import run_node
from actionmap_teleop.ros.throttled_log import ThrottledLogger
from actionmap_teleop.sim.scene import load_scene_for, sim_robot
from actionmap_teleop.sim_user.plan import PlanConfig, PlanTracker, cup_task_plan
from actionmap_teleop.sim_user.policies import GreedyConfig, GreedyMapPolicy, ModeConfig, ModeSwitchingPolicy
from actionmap_teleop.sim_user.stick import StickModel, joy_input_mapping, mode_switch_settings
from actionmap_teleop.sim_user.user import GREEDY, STRATEGIES, SimUser, UserConfig
from actionmap_teleop.task.snapshot import TaskSnapshot

NODE_NAME = "sim_user"
PROGRESS_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)

PARAMS = [
    Param("robot", str, f"the arm (= sim_robot's): a bundled robot profile ({', '.join(bundled_robots())}) "
          "or the path of a profile YAML file", read_only=True),
    Param("strategy", str, "greedy_map (through the learned map) or mode_switching", read_only=True),
    Param("model", str, "the map file the mapper uses; empty = default_model from models/", read_only=True),
    Param("default_model", str, "bundled map used when `model` is empty", read_only=True),
    Param("verify_model", bool, "load only models whose SHA-256 is in the manifest or allow list",
          read_only=True),
    Param("model_manifest", str, "manifest of trusted digests; empty = models/MANIFEST.json", read_only=True),
    Param("model_allow_list", str, "extra trusted digests; empty = none", read_only=True),
    Param("speed_scale", float, "the mapper's speed_scale (for the prediction)", (0.0, 2.0), read_only=True),
    Param("zero_offset", bool, "the mapper's zero_offset (AE: f(q, a) - f(q, 0))", read_only=True),
    Param("joy_input_config", str, "joy_input params file to invert; empty = config/joy_input.yaml",
          read_only=True),
    Param("mode_switch_config", str, "mode_switch params file (buttons, axes, speeds); empty = the package's",
          read_only=True),
    Param("scene_file", str, "the scene (where the cup and containers are); empty = the robot's (the "
          "Panda's: config/scene.yaml)", read_only=True),
    Param("home_pose", list, "the robot's home pose (rad): where the plan starts (left at the Panda's ready "
          "pose, another robot starts at its profile's home)", read_only=True),
    Param("rate_hz", float, "Joy publishing rate", (1.0, 1000.0), read_only=True),
    Param("lockstep", bool, "one Joy per joint state, the clock in ticks (a sim in lockstep)",
          read_only=True),
    Param("tick_period", float, "lockstep: s of the user's time per joint state (the sim's dt)", (1e-4, 1.0),
          read_only=True),
    Param("decision_hz", float, "how often the user decides (the stick is held in between)", (0.5, 200.0),
          read_only=True),
    Param("reaction_delay", float, "s between an observation and acting on it", (0.0, 2.0), read_only=True),
    Param("stick_noise", float, "std of the noise on each raw stick axis", (0.0, 1.0), read_only=True),
    Param("action_norm", float, "the largest action / stick vector norm the user gives", (0.01, 1.0),
          read_only=True),
    Param("samples", int, "greedy_map: K sampled actions per decision", (1, 10000), read_only=True),
    Param("horizon", float, "greedy_map: look-ahead ν (s)", (0.001, 5.0), read_only=True),
    Param("steps", int, "greedy_map: Euler steps of the look-ahead, each scored", (1, 100), read_only=True),
    Param("compensate_delay", bool, "greedy_map: extrapolate the seen state by the actions given since",
          read_only=True),
    Param("rotation_weight", float, "m per rad when weighing rotation against position errors", (0.0, 10.0),
          read_only=True),
    Param("mode_gain", float, "mode_switching: stick = gain · error / speed (1/s)", (0.01, 100.0),
          read_only=True),
    Param("mode_hysteresis", float, "mode_switching: switch when another mode's share is this many times "
          "the current one's", (1.0, 100.0), read_only=True),
    Param("pour_angle_deg", float, "how far the user tips the cup to pour", (10.0, 120.0), read_only=True),
    Param("via_point_timeout", float, "s at one target before going on as if reached", (0.5, 600.0),
          read_only=True),
    Param("time_limit", float, "s from the first decision; then the user lets go", (0.1, 36000.0),
          read_only=True),
    Param("seed", int, "random seed (samples, stick noise)", None, read_only=True),
    Param("gripper_button", int, "the button the gripper_button node toggles on", (0, 63), read_only=True),
    Param("press_s", float, "a button press: held this long, then released this long", (0.005, 2.0),
          read_only=True),
    Param("joy_axes", int, "axes in the published Joy", (1, 64), read_only=True),
    Param("joy_buttons", int, "buttons in the published Joy", (1, 64), read_only=True),
    Param("joy_topic", str, "sensor_msgs/Joy out", read_only=True),
    Param("joint_state_topic", str, "sensor_msgs/JointState in", read_only=True),
    Param("cup_state_topic", str, "the sim's cup state in (std_msgs/String, JSON)", read_only=True),
    Param("mode_topic", str, "the mode-switching interface's mode in (std_msgs/String)", read_only=True),
]


class SimUserNode(PackageNode):
    """The ROS shell of sim_user.user.SimUser: parameters, topics, the clock (timer or lockstep)."""

    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        self.params = p = declare_parameters(self, PARAMS, f"{NODE_NAME}.yaml", overrides)
        if p["strategy"] not in STRATEGIES:
            raise ValueError(f"strategy must be one of {', '.join(STRATEGIES)}, got {p['strategy']!r}")
        self.robot = profile = load_profile(p["robot"])
        arm = sim_robot(profile)  # the joints the sim publishes; refuses a gripper it lacks
        self.arm_joints, self.finger_joints = arm.arm_joints, arm.finger_joints
        self.user, what = self._make_user(p, profile)
        self._log_len = -1
        self._logged = 0  # plan notes already in the log
        self.joy_pub = topics.advertise(self, Joy, p["joy_topic"], topics.JOY_QOS)
        self.progress_pub = self.create_publisher(String, "~/progress", PROGRESS_QOS)
        topics.subscribe(self, JointState, p["joint_state_topic"], self._on_joints, topics.SENSOR_QOS)
        topics.subscribe(self, String, p["cup_state_topic"], self._on_cup, topics.STATUS_QOS)
        topics.subscribe(self, String, p["mode_topic"], self._on_mode, topics.MODE_QOS)
        self._last_joy: Joy | None = None
        self.lockstep: LockstepTicks | None = None
        if p["lockstep"]:
            self.lockstep = LockstepTicks(self, p["joint_state_topic"], lambda _k: self._tick(),
                                          self._resend)
            self._kick = self.create_timer(0.01, self._start_lockstep)
        else:
            self.create_timer(1.0 / p["rate_hz"], self._tick)
        self.get_logger().info(
            f"simulated user ({p['strategy']}, {what}) of {profile.name}: delay {p['reaction_delay']:g} s, "
            f"noise {p['stick_noise']:g}, action norm {p['action_norm']:g}, "
            f"time limit {p['time_limit']:g} s, seed {p['seed']} -> {p['joy_topic']}"
        )

    def _make_user(self, p: dict, profile: RobotProfile) -> tuple[SimUser, str]:
        """The user (its plan in the scene, its policy and stick) and what drives it, for the log."""
        scene = load_scene_for(profile, p["scene_file"])
        home = self._home(profile, p["home_pose"])
        plan_config = PlanConfig(pour_angle=math.radians(p["pour_angle_deg"]), timeout=p["via_point_timeout"])
        tracker = PlanTracker(cup_task_plan(scene, home, plan_config, profile), plan_config,
                              cup_height=scene.object("cup").size[2])
        user_config = dict(decision_hz=p["decision_hz"], reaction_delay=p["reaction_delay"],
                           stick_noise=p["stick_noise"], press_s=p["press_s"], time_limit=p["time_limit"],
                           gripper_button=p["gripper_button"], n_buttons=p["joy_buttons"], seed=p["seed"],
                           compensate_delay=p["compensate_delay"])
        if p["strategy"] == GREEDY:
            policy, stick, what = self._greedy(p, profile, user_config)
        else:
            policy, stick, what = self._mode_switching(p, profile, user_config)
        return SimUser(tracker, policy, stick, UserConfig(**user_config), profile), what

    def _greedy(self, p: dict, profile: RobotProfile,
                user_config: dict) -> tuple[GreedyMapPolicy, StickModel, str]:
        """Greedy through the learned map, the stick inverted from joy_input's mapping."""
        path = p["model"] or str(bundled_map_file(p["default_model"], self.robot.name))
        action_map = self._load_model(path)
        policy = GreedyMapPolicy(action_map, GreedyConfig(
            samples=p["samples"], horizon=p["horizon"], steps=p["steps"], action_norm=p["action_norm"],
            rotation_weight=p["rotation_weight"], speed_scale=p["speed_scale"],
            zero_offset=p["zero_offset"]), profile)
        stick = StickModel(joy_input_mapping(p["joy_input_config"]), n_axes=p["joy_axes"])
        if stick.mapping.enable_button >= 0:  # a deadman: the user holds it all along
            user_config["hold_buttons"] = (stick.mapping.enable_button,)
        return policy, stick, f"map {action_map.path}"

    @staticmethod
    def _mode_switching(p: dict, profile: RobotProfile,
                        user_config: dict) -> tuple[ModeSwitchingPolicy, StickModel, str]:
        """Mode switching with mode_switch's buttons, axes and speeds."""
        ms = mode_switch_settings(p["mode_switch_config"])
        policy = ModeSwitchingPolicy(ModeConfig(
            hysteresis=p["mode_hysteresis"], gain=p["mode_gain"], action_norm=p["action_norm"],
            rotation_weight=p["rotation_weight"], scale_linear=ms.scale_linear,
            scale_angular=ms.scale_angular), profile)
        stick = StickModel(ms.mapping, n_axes=p["joy_axes"])
        user_config.update(next_mode_button=ms.next_button, previous_mode_button=ms.previous_button)
        if ms.enable_button >= 0:  # a deadman: the user holds it all along
            user_config["hold_buttons"] = (ms.enable_button,)
        return policy, stick, "mode switching"

    @staticmethod
    def _home(profile: RobotProfile, value: list) -> np.ndarray:
        """The plan's start: `home_pose`, or the profile's home where it is left at the Panda's
        ready pose (sim_robot's rule)."""
        home = parameter_home(profile, value)
        if home.shape != (profile.n_joints,) or not np.all(np.isfinite(home)):
            raise ValueError(f"home_pose must be {profile.n_joints} finite joint angles ({profile.name}), "
                             f"got {value}")
        return home

    def _load_model(self, path: str) -> ActionMap:
        """Read the model file once; check the digest of those bytes and load the map from them
        (a map of another robot is refused)."""
        return load_node_map(path, self.params, self.get_logger(), self.robot.arm_joints, robot=self.robot,
                             driver="this simulated user")

    def now(self) -> float:
        if self.lockstep is not None:
            return self.lockstep.ticks * self.params["tick_period"]
        return self.get_clock().now().nanoseconds * 1e-9

    def _start_lockstep(self) -> None:
        """The first Joy, once someone listens; then the joint states drive (LockstepTicks)."""
        if self.joy_pub.get_subscription_count() < 1:
            return
        self._kick.cancel()
        self.lockstep.start()
        self._tick()

    def _resend(self) -> None:
        if self._last_joy is not None:
            self.joy_pub.publish(self._last_joy)

    # --- what the user sees ----------------------------------------------------------------------
    def _on_joints(self, msg: JointState) -> None:
        q, problem = joint_problem(msg, self.arm_joints)
        if q is None:
            self.throttled.warn("bad-joint-state", f"ignored a joint state: {problem.reason}")
            return
        fingers, _ = joint_problem(msg, self.finger_joints)  # None: the gripper is not seen
        self.user.observe_joints(self.now(), q, fingers)

    def _on_cup(self, msg: String) -> None:
        try:
            snap = TaskSnapshot.from_json(msg.data)
        except ValueError as err:
            self.throttled.warn("bad-cup-state", f"ignored a bad cup state: {err}")
            return
        self.user.observe_cup(self.now(), snap)

    def _on_mode(self, msg: String) -> None:
        self.user.observe_mode(self.now(), msg.data)

    # --- what the user does ----------------------------------------------------------------------
    def _tick(self) -> None:
        axes, buttons = self.user.joy(self.now())
        msg = Joy()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.axes = [float(a) if math.isfinite(a) else 0.0 for a in axes]
        msg.buttons = [int(b) for b in buttons]
        self.joy_pub.publish(msg)
        self._last_joy = msg
        self._publish_progress()

    def progress(self) -> dict:
        u = self.user
        target = u.tracker.target
        return {"strategy": u.strategy, "finished": u.finished, "why": u.why_finished,
                "target": target.name if target is not None else None,
                "mode_presses": sum(v for k, v in u.stats.presses.items() if k != u.config.gripper_button),
                "gripper_presses": u.stats.presses.get(u.config.gripper_button, 0),
                "log": [list(e) for e in u.tracker.log]}

    def _publish_progress(self) -> None:
        log = self.user.tracker.log
        n = len(log) + (1000000 if self.user.finished else 0)
        if n != self._log_len:
            self._log_len = n
            self._logged = min(self._logged, len(log))  # a new plan starts a new log
            for t, what in log[self._logged:]:  # into ros.log too: a failed trial's story
                self.get_logger().info(f"plan at {t:.1f} s: {what}")
            self._logged = len(log)
            self.progress_pub.publish(String(data=json.dumps(self.progress(), separators=(",", ":"))))


def main(args: list[str] | None = None) -> int:
    return run_node(SimUserNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
