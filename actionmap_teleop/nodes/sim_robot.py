"""`sim_robot`: the MuJoCo Panda (kinematic, or dynamic) driven by joint velocity commands.

The arm is the `robot` parameter's (read-only; default panda): a bundled robot profile
(config/robots/: panda, ur5, ur10, xarm7; so101 is refused, its one-joint gripper is not
simulated) or a profile YAML file. Everything below that says Panda is then that arm's: the
command has one value per arm joint, /joint_states carries the arm joints then the finger
joints (the generic two-finger gripper of a `gripper: generic` arm: `<robot>_finger_joint1/2`,
0-0.04 m as the Panda's), /hand_pose is the profile's hand frame, frames are in the URDF's
root link (the Panda's link 0, base_link, link_base), the scene is placed for the arm (its profile's
`scene:`; an explicit `scene_file` as is) and /robot_description is its URDF (with the generic
gripper's links appended). `home_pose` left at the Panda's ready pose means the arm's own
home. At start-up, in a scene with the cup task (cup, red_container, green_bin), the task's
grasp, pour and drop poses must be reachable by IK from the profile's home
(sim/task_reach.py), else the node exits with one line naming the arm and the pose.

Subscribes to std_msgs/Float64MultiArray joint velocities (7 values, rad/s, the profile's
arm-joint order; the ros2_control forward-command controller's interface) and std_msgs/Bool
gripper commands (True = close). At `rate_hz` it integrates the newest command over
dt = 1 / rate_hz with `PandaSim` (velocity and position limits, collision refusal) and
publishes sensor_msgs/JointState (arm + finger joints) and the hand pose
(geometry_msgs/PoseStamped in the root link), both stamped with the node clock.

Modes: kinematic (the default) integrates the command exactly (q <- q + dt * qdot); with
`dynamics: true` the arm moves by what its joint velocity servos achieve over the tick
(actionmap_teleop.sim.arm_dynamics: the URDF's inertias, gravity compensated, effort-limited
velocity servos, 1 kHz physics, round(dt / 1 ms) substeps per tick), so a command is
followed with lag. The start-up line says which mode runs; in dynamic mode every status
carries `tracking_error` (rad/s: the largest |command - achieved velocity| over the joints at
the end of the latest tick) and `tracking_error_max` (the largest since start-up or the last
reset).

Lockstep (`lockstep: true`): no timer; every command received is one step of dt (a valid,
fresh one at its velocity, any other at zero) followed by the tick's messages. The arm then
moves only when commanded and exactly as far per command, however slow or loaded the
machine: with the mapper's lockstep and a lockstep Joy source (one Joy per joint state:
joy_player, sim_user) the loop is one causal chain, and a Joy recording replays to the same
run (`teleop`'s default for a learned map; actionmap_teleop.graph.live_loop). With the
viewer open, lockstep steps no faster than real time.

Safety: no command within `command_timeout` -> zero velocity; a NaN/Inf or
wrong-length command -> rejected (throttled warning) and zero velocity; the `reset`
service (std_srvs/Trigger) returns to the home pose and discards the held command and
any command sent before the reset, so nothing sent before it moves the arm after it.
One commander at a time: every command is told apart by the DDS publisher GID of the writer
that sent it (ros.topics.subscribe_with_publisher_gid), and the first to send keeps the arm
until it has been silent for `arbitration_timeout` (0.5 s); a command from any other is
refused (not held, not stepped in lockstep). While one is refused the status is
CONFLICTING_COMMANDERS (WARN), `commander` and `ignored` in its values naming the nodes
(GIDs mapped to nodes by the graph's endpoint GIDs), logged once per change of the ignored set.
`arbitration_timeout: 0` turns this off: the newest command then wins each tick. The graph
is watched too: when more than one publisher is matched on `command_topic`, a WARN names
their nodes, once per change of that set (checked at COMMANDERS_CHECK_HZ, off the control
path); an INFO when one is left.

Commands are dropped by age, not only by arrival: Float64MultiArray has no header, so the
age is taken from the DDS source timestamp (the writer's wall clock when it published,
from rclpy's message info; same machine or synchronised clocks). A command older than
`command_timeout` by that stamp is never executed — also when it is taken late, after a
burst or a pause of the executor. The plain 7-value ros2_control layout is unchanged.

The task (sim/cup.py: a weld grasp, a straight-down fall, contents that pour), at most
`cup_state_rate_hz` (every k-th tick, k = round(rate_hz / cup_state_rate_hz): every tick
at the default 100 Hz, every 5th at 500 Hz, where building and publishing it every tick took
a large share of the step: README, Benchmarks) and after every reset, with the joint state's
stamp, for the task monitor: the `cup_object`'s state as a std_msgs/String JSON object on `cup_state_topic`
(actionmap_teleop.task.snapshot.TaskSnapshot: t, cup, position, quaternion, tilt, held,
location, clearance, contents fractions by place, `resets` = how many times /reset ran,
the monitor counts them from it) and its pose as geometry_msgs/PoseStamped on
`cup_pose_topic`. An empty `cup_object` (or a scene without it) publishes neither.

Status: every tick, diagnostic_msgs/DiagnosticStatus on `~/status` ("CODE: reason", see
actionmap_teleop.ros.status; also on /diagnostics): COLLISION_REFUSED, JOINT_LIMIT,
NONFINITE_INPUT / INVALID_INPUT (rejected command), COMMAND_TIMEOUT (no fresh command),
VELOCITY_SCALED, OK.

For viewers (robot_state_publisher, RViz, Foxglove), both latched (transient local):
the URDF it simulates as std_msgs/String on `robot_description_topic` (mesh paths as
absolute file:// URIs, sim.scene.robot_description; its joints are the JointState's),
once at start-up; the scene (table, objects, the cup where it is, its contents) as a
visualization_msgs/MarkerArray in the root link on `scene_markers_topic`, at start-up, on
every reset and whenever the cup or its contents moved (checked at MARKERS_RATE_HZ).

The command rules above (intake, staleness, arbitration, reset, stepping, the status) are
sim.robot_core.SimRobotCore's (no ROS); this node is its shell.
"""

from __future__ import annotations

import os
import threading
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from actionmap_teleop.robot.profile import RobotProfile, bundled_robots, load_profile, parameter_home
from actionmap_teleop.robot.urdf import missing_meshes
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.markers import marker_array, shape_markers
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.realtime import REALTIME_PRIORITY, CycleMonitor, request_realtime
from actionmap_teleop.ros.runner import run_node
from actionmap_teleop.ros.status import StatusPublisher
from actionmap_teleop.ros.throttled_log import ThrottledLogger
from actionmap_teleop.safety.arbiter import CommandArbiter
from actionmap_teleop.sim.arm_dynamics import substeps
from actionmap_teleop.sim.panda_sim import PandaSim
from actionmap_teleop.sim.robot_core import SimRobotCore, Tick, step_warnings
from actionmap_teleop.sim.scene import load_scene_for, sim_robot
from actionmap_teleop.sim.scene import robot_description as arm_description
from actionmap_teleop.sim.scene_shapes import cup_shapes, cups_state, static_shapes
from actionmap_teleop.sim.step_result import StepResult
from actionmap_teleop.sim.task_reach import check_task_reach, has_cup_task

MARKERS_RATE_HZ = 10.0  # how often the scene markers are checked for a moved cup
MARKERS_TOLERANCE = 1e-3  # m (and quaternion components): smaller moves are not republished
COMMANDERS_CHECK_HZ = 1.0  # how often the publishers on command_topic are listed
VIEWER_CLOSE_S = 5.0  # wait this long for the viewer's window to close at shutdown

__all__ = ["PARAMS", "SimRobotNode", "main"]


PARAMS = [
    Param("robot", str, f"the simulated arm: a bundled robot profile ({', '.join(bundled_robots())}; "
          "so101 is refused: its gripper is not simulated) or the path of a profile YAML file", None, True),
    Param("rate_hz", float, "integration and publishing rate; dt = 1 / rate_hz", (1.0, 1000.0), True),
    Param("lockstep", bool, "step once per command received (dt each) instead of at rate_hz", None, True),
    REALTIME_PRIORITY,
    Param("status_rate_hz", float, "~/status at this rate, and at once when its code changes", (0.1, 1000.0),
          True),
    Param("cup_state_rate_hz", float, "the cup's state and pose at most this often (every k-th tick) and "
          "after each reset", (1.0, 1000.0), True),
    Param("command_timeout", float, "halt when no valid command came within this (s)", (0.001, 10.0), True),
    Param("arbitration_timeout", float, "the first commander (by publisher GID) keeps the arm until silent "
          "this long (s); the others' commands are refused meanwhile; 0 = off: the newest command wins",
          (0.0, 10.0), True),
    Param("home_pose", list, "the arm joint angles (rad) of start-up and reset (the Panda's 7; left at the "
          "Panda's ready pose, another robot starts at its profile's home)", None, True),
    Param("finger_speed", float, "speed of each finger towards open/closed (m/s)", (0.001, 1.0), True),
    Param("scene_file", str, "scene YAML (table, objects); empty = the package's config/scene.yaml",
          None, True),
    Param("viewer", bool, "show MuJoCo's passive viewer (needs a DISPLAY)", None, True),
    Param("dynamics", bool, "dynamic mode: the arm follows the command through its effort-limited joint "
          "velocity servos (URDF inertias, gravity compensated, 1 kHz), with lag; false: kinematic, exact",
          None, True),
    Param("command_topic", str, "joint velocity commands in (std_msgs/Float64MultiArray)", None, True),
    Param("joint_state_topic", str, "joint states out (sensor_msgs/JointState)", None, True),
    Param("hand_pose_topic", str, "hand frame pose out (geometry_msgs/PoseStamped)", None, True),
    Param("gripper_topic", str, "gripper command in (std_msgs/Bool, True = close)", None, True),
    Param("reset_service", str, "reset to the home pose (std_srvs/Trigger)", None, True),
    Param("cup_object", str, "the scene's cup whose state is published; empty: none", None, True),
    Param("cup_state_topic", str, "the cup's task state out (std_msgs/String, JSON TaskSnapshot)",
          None, True),
    Param("cup_pose_topic", str, "the cup's pose out (geometry_msgs/PoseStamped)", None, True),
    Param("robot_description_topic", str, "the simulated URDF out (std_msgs/String, latched)", None, True),
    Param("scene_markers_topic", str, "the scene out (visualization_msgs/MarkerArray, latched)", None, True),
]


class SimRobotNode(PackageNode):
    """The ROS shell of SimRobotCore (sim/robot_core.py): parameters, topics, timers, logs, viewers."""

    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__("sim_robot", context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        self.params = p = declare_parameters(self, PARAMS, "sim_robot.yaml", overrides)
        request_realtime(p["realtime_priority"], self.get_logger())
        profile = load_profile(p["robot"])
        self.sim = self._make_sim(profile, p)
        self.base_frame = self.sim.robot.root_bodies[0]
        self.dt = 1.0 / p["rate_hz"]
        self.lockstep = p["lockstep"]
        self.core = SimRobotCore(self.sim, dt=self.dt, command_timeout=p["command_timeout"],
                                 arbitration_timeout=p["arbitration_timeout"], lockstep=self.lockstep,
                                 cup_every=round(p["rate_hz"] / p["cup_state_rate_hz"]))
        self._lock = threading.Lock()  # the executor may be multi-threaded: reset vs tick vs commands
        self._next_step_s = 0.0  # lockstep with the viewer: the monotonic time of the next step
        endpoints = self._connect(p)
        self.viewers = SceneViewers(self, self.sim, self.base_frame, self._lock, p)
        self.timer = None if self.lockstep else self.create_timer(self.dt, self._tick)
        self.commanders = CommanderWatch(self, p["command_topic"], self.core.arbiter, self._lock,
                                         p["arbitration_timeout"])
        self._publish(self.sim.state())
        self._log_start(profile, p, *endpoints)

    @property
    def tracking_error(self) -> float:
        """Dynamic mode: the latest tick's (rad/s)."""
        return self.core.tracking_error

    @property
    def tracking_error_max(self) -> float:
        """Dynamic mode: the largest since start-up or the last reset (rad/s)."""
        return self.core.tracking_error_max

    @staticmethod
    def _make_sim(profile: RobotProfile, p: dict) -> PandaSim:
        """The sim of the profile's arm in its scene, the cup task's poses checked reachable."""
        sim_robot(profile)  # refuses a gripper the sim lacks before anything is built
        home = parameter_home(profile, p["home_pose"])  # its default is the Panda's ready pose
        scene = load_scene_for(profile, p["scene_file"])
        if has_cup_task(scene):
            check_task_reach(profile, scene, scene_name=p["scene_file"] or f"{profile.name}'s scene")
        return PandaSim(scene, home, p["finger_speed"], dynamics=p["dynamics"], profile=profile)

    def _connect(self, p: dict) -> tuple:
        """The state and status publishers, the command and gripper subscriptions, the reset
        service and the cup's topics; returns (command, gripper, reset) for the start-up line."""
        self.state_pub = topics.advertise(self, JointState, p["joint_state_topic"], topics.CONTROL_QOS)
        self.pose_pub = topics.advertise(self, PoseStamped, p["hand_pose_topic"], topics.CONTROL_QOS)
        self.cycles = CycleMonitor(1.0 / p["rate_hz"], self.throttled)
        self.status = StatusPublisher(self, cycles=self.cycles, min_period_s=1.0 / p["status_rate_hz"])
        command = topics.subscribe_with_publisher_gid(self, Float64MultiArray, p["command_topic"],
                                                      self._on_command, topics.CONTROL_QOS)
        gripper = topics.subscribe(self, Bool, p["gripper_topic"], self._on_gripper, topics.CONTROL_QOS)
        reset = self.create_service(Trigger, p["reset_service"], self._on_reset)
        self.cup = p["cup_object"] if p["cup_object"] in self.sim.cups else ""
        if p["cup_object"] and not self.cup:
            self.get_logger().warn(f"no graspable {p['cup_object']!r} in the scene: no cup state published")
        if self.cup:
            self.cup_state_pub = topics.advertise(self, String, p["cup_state_topic"], topics.STATUS_QOS)
            self.cup_pose_pub = topics.advertise(self, PoseStamped, p["cup_pose_topic"], topics.CONTROL_QOS)
        return command, gripper, reset

    def _log_start(self, profile: RobotProfile, p: dict, command, gripper, reset) -> None:
        rate = p["rate_hz"]
        pace = f"in lockstep (one step of 1/{rate:g} s per command)" if self.lockstep else f"at {rate:g} Hz"
        n = substeps(self.dt)
        mode = (f"dynamic: velocity servos, {n} physics steps of {self.dt / n * 1e3:g} ms per tick"
                if self.sim.dynamics else "kinematic")
        who = "Panda" if self.sim.robot.is_panda else f"{profile.name} ({profile.source.name})"
        self.get_logger().info(
            f"{who} sim {pace} ({mode}): {command.topic_name} -> {self.state_pub.topic_name}, "
            f"{self.pose_pub.topic_name}; gripper {gripper.topic_name}; reset {reset.srv_name}; "
            f"scene {p['scene_file'] or 'config/scene.yaml'}"
        )

    # --- inputs ----------------------------------------------------------------------------------
    def _on_command(self, msg: Float64MultiArray, info: dict) -> None:
        if self._take_command(msg, info) and self.lockstep:
            if self.viewers.viewer is not None:
                self._hold_to_real_time()
            self._tick()  # the held command if it was taken valid and fresh, else zero

    def _hold_to_real_time(self) -> None:
        """Lockstep with the viewer: no faster than real time, so a person watches the arm move at
        its speed (without a viewer the chain runs as fast as the machine allows)."""
        now = time.monotonic()
        self._next_step_s = max(now, self._next_step_s + self.dt)
        time.sleep(self._next_step_s - now)

    def _take_command(self, msg: Float64MultiArray, info: dict) -> bool:
        """SimRobotCore.take; False: sent before a reset, or by a commander that is not the one
        holding the arm (safety.arbiter)."""
        now = self.get_clock().now().nanoseconds
        sent = info.get("source_timestamp") or info.get("received_timestamp") or 0
        with self._lock:
            intake = self.core.take(msg.data, info.get(topics.PUBLISHER_GID), sent, now_ns=now,
                                    mono_ns=time.monotonic_ns(), wall_ns=time.time_ns())
        if intake.late_s is not None:
            self.throttled.warn("late-command",
                f"dropped a velocity command {intake.late_s:.3f} s old (its DDS source timestamp; "
                f"timeout {self.params['command_timeout']:g} s)")
        elif intake.invalid:
            self.throttled.warn("invalid-command", f"rejected velocity command: {intake.invalid.reason}")
        return intake.admitted

    def _on_gripper(self, msg: Bool) -> None:
        with self._lock:
            self.core.set_gripper(msg.data)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            result = self.core.reset(time.time_ns())
            self._publish(result)
            self.viewers.publish_markers()
        response.success = True
        response.message = "reset to the home pose " + np.array2string(self.sim.home, precision=4)
        self.get_logger().info("reset to the home pose")
        return response

    # --- control loop ----------------------------------------------------------------------------
    def _tick(self) -> None:
        if not self.lockstep:  # lockstep steps come when commands do: no period to keep
            self.cycles.tick()
        now = self.get_clock().now().nanoseconds
        with self._lock:
            tick = self.core.tick(now, time.time_ns())
            if tick.timed_out:
                self.throttled.info("command-timeout",
                    f"no joint velocity command for {self.params['command_timeout']:g} s: halting")
            self._publish(tick.result, cup=tick.cup_due)
        for level, key, text in step_warnings(tick.result):
            getattr(self.throttled, level)(key, text)
        self._publish_status(tick)
        self.viewers.sync()

    def _publish_status(self, tick: Tick) -> None:
        line = self.core.status(tick.result, tick.fresh, tick.invalid, self.commanders.conflict())
        self.status.publish(line.code, line.reason, halted=line.halted, **line.values)

    def _publish(self, r: StepResult, cup: bool = True) -> None:
        stamp = self.get_clock().now().to_msg()
        state = JointState()
        state.header.stamp = stamp
        state.name = list(self.sim.joint_names)
        state.position = r.positions.tolist()
        state.velocity = r.velocities.tolist()
        self.state_pub.publish(state)
        self.pose_pub.publish(self._pose(stamp, r.hand_position.tolist(), r.hand_quaternion.tolist()))
        if self.cup and cup:
            self._publish_cup(stamp)

    def _publish_cup(self, stamp) -> None:
        snap = self.sim.task_snapshot(stamp.sec + stamp.nanosec * 1e-9, self.cup)
        self.cup_state_pub.publish(String(data=snap.to_json()))
        self.cup_pose_pub.publish(self._pose(stamp, snap.position, snap.quaternion))

    def _pose(self, stamp, position, wxyz) -> PoseStamped:
        """A pose in the root link; the quaternion (w, x, y, z) as MuJoCo and TaskSnapshot give it."""
        pose = PoseStamped()
        pose.header.stamp = stamp
        pose.header.frame_id = self.base_frame
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = position
        o = pose.pose.orientation
        o.w, o.x, o.y, o.z = wxyz
        return pose

    def destroy_node(self) -> None:
        if getattr(self, "viewers", None) is not None:  # None when __init__ failed before the viewers
            self.viewers.close()
        super().destroy_node()


class CommanderWatch:
    """Who commands the arm, from the ROS graph: the nodes of the arbiter's publisher GIDs for the
    status, a line at each change of the refused set, and a WARN when more than one publisher is
    matched on the command topic (`check`, a timer at COMMANDERS_CHECK_HZ, off the control path)."""

    def __init__(self, node: PackageNode, topic: str, arbiter: CommandArbiter, lock: threading.Lock,
                 arbitration_timeout: float) -> None:
        self.node, self.topic, self.arbiter, self.lock = node, topic, arbiter, lock
        self.arbitration_timeout = arbitration_timeout  # s, for the log line
        self._ignored: tuple[bytes, ...] = ()  # the refused commanders, as last reported
        self._gid_names: dict[bytes, str] = {}  # publisher GID -> node name, from the graph
        self._commanders: tuple[str, ...] = ()  # the nodes publishing on the topic, as last checked
        self.timer = node.create_timer(1.0 / COMMANDERS_CHECK_HZ, self.check)

    def conflict(self) -> tuple[str, str] | None:
        """(the commander's node, the ignored ones' nodes) while one is refused; logs each change."""
        with self.lock:
            ignored, owner = self.arbiter.ignored(time.monotonic_ns()), self.arbiter.owner
        if ignored != self._ignored:
            self._log_conflict(owner, ignored)
        self._ignored = ignored
        if not ignored:
            return None
        return self._node_of(owner), ", ".join(self._node_of(g) for g in ignored)

    def _log_conflict(self, owner: bytes | None, ignored: tuple[bytes, ...]) -> None:
        if ignored:
            names = ", ".join(self._node_of(g) for g in ignored)
            self.node.get_logger().warn(
                f"conflicting commanders on {self.topic}: ignoring {names}; "
                f"{self._node_of(owner)} came first and keeps the arm until silent for "
                f"{self.arbitration_timeout:g} s")
        else:
            self.node.get_logger().info(f"no conflicting commander on {self.topic} any more: "
                                        f"{self._node_of(owner)} commands the arm")

    def _node_of(self, gid: bytes | None) -> str:
        """The node of a publisher GID, from the graph (looked up again for a GID not seen yet)."""
        if gid is not None and gid not in self._gid_names:
            topic = self.node.resolve_topic_name(self.topic)
            for i in self.node.get_publishers_info_by_topic(topic):
                self._gid_names[bytes(i.endpoint_gid)[:len(gid)]] = _node_name(i)
        return self._gid_names.get(gid, f"(a publisher not in the graph, GID {gid.hex() if gid else '?'})")

    def check(self) -> None:
        """WARN when more than one publisher commands the arm; INFO when one is left."""
        topic = self.node.resolve_topic_name(self.topic)  # as remapped, in this namespace
        names = tuple(sorted(_node_name(i) for i in self.node.get_publishers_info_by_topic(topic)))
        if names == self._commanders:
            return
        before, self._commanders = self._commanders, names
        if len(names) > 1:
            rule = ("the first to send keeps the arm, the others' commands are refused"
                    if self.arbiter.timeout_ns > 0 else
                    "they fight over the arm (arbitration off: each tick executes the latest command)")
            self.node.get_logger().warn(f"{len(names)} publishers on {topic}: {', '.join(names)}: {rule}; "
                                        "stop all but one commander")
        elif len(before) > 1:
            self.node.get_logger().info(f"one commander on {topic} again: {', '.join(names) or 'none'}")


def _node_name(info) -> str:
    """A publisher's node, namespace included, from rclpy's TopicEndpointInfo."""
    return (info.node_namespace.rstrip("/") + "/" + info.node_name) if info.node_name else "(unknown node)"


class SceneViewers:
    """What viewers see of the sim: its URDF on robot_description_topic (once), the scene as
    markers on scene_markers_topic (at start-up, on each reset, and when a cup or its contents
    moved: checked at MARKERS_RATE_HZ), and MuJoCo's passive viewer where `viewer` is set."""

    def __init__(self, node: PackageNode, sim: PandaSim, base_frame: str, lock: threading.Lock,
                 p: dict) -> None:
        self.node, self.sim, self.base_frame, self.lock = node, sim, base_frame, lock
        description = arm_description(sim.profile)
        missing = missing_meshes(description)
        if missing:
            node.get_logger().warn(f"{len(missing)} mesh file(s) of the URDF not found, e.g. {missing[0]}")
        latched = topics.LATCHED_QOS
        self.description_pub = topics.advertise(node, String, p["robot_description_topic"], latched)
        self.description_pub.publish(String(data=description))
        self.markers_pub = topics.advertise(node, MarkerArray, p["scene_markers_topic"], latched)
        self._static_markers = shape_markers(static_shapes(sim.scene), base_frame)  # built once
        self._markers_state = np.zeros(0)
        self.publish_markers()
        self.markers_timer = node.create_timer(1.0 / MARKERS_RATE_HZ, self._update_markers)
        self._threads: list[threading.Thread] = []
        self.viewer = self._open_viewer() if p["viewer"] else None

    def publish_markers(self) -> None:
        """The scene as it is now (the caller holds the lock or owns the sim)."""
        self._markers_state = cups_state(self.sim.cups)
        moving = shape_markers(cup_shapes(self.sim.scene, self.sim.cups), self.base_frame)
        self.markers_pub.publish(marker_array([*self._static_markers, *moving], self.base_frame))

    def _update_markers(self) -> None:
        """Republish the markers when the cup or its contents moved (timer at MARKERS_RATE_HZ)."""
        with self.lock:
            state = cups_state(self.sim.cups)
            if state.shape != self._markers_state.shape or np.any(np.abs(state - self._markers_state)
                                                                   > MARKERS_TOLERANCE):
                self.publish_markers()

    def _open_viewer(self):
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            self.node.get_logger().warn("viewer requested but there is no DISPLAY: running without it")
            return None
        try:
            import mujoco.viewer

            before = set(threading.enumerate())
            viewer = mujoco.viewer.launch_passive(self.sim.model, self.sim.data)
            # The viewer's render loop runs on its own thread; it must end before the process
            # exits, or glfw's atexit terminate races it (an abort in pthread_mutex_lock).
            self._threads = [t for t in threading.enumerate() if t not in before]
            return viewer
        except Exception as err:  # noqa: BLE001 - a missing GL backend must not stop the sim
            self.node.get_logger().warn(f"cannot open the MuJoCo viewer ({err}): running without it")
            return None

    def sync(self) -> None:
        if self.viewer is not None and self.viewer.is_running():
            self.viewer.sync()

    def close(self) -> None:
        """Close the viewer's window and wait for its thread (VIEWER_CLOSE_S at most)."""
        if self.viewer is not None:
            self.viewer.close()
            self.viewer = None
            for thread in self._threads:
                thread.join(VIEWER_CLOSE_S)


def main(args=None) -> int:
    return run_node(lambda: SimRobotNode(), args)


if __name__ == "__main__":
    raise SystemExit(main())
