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
at the default 100 Hz, every 5th at 500 Hz, where building and publishing it every tick was
~200 µs of a 2 ms step) and after every reset, with the joint state's stamp, for the task
monitor: the `cup_object`'s state as a std_msgs/String JSON object on `cup_state_topic`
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
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field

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
from actionmap_teleop.ros.status import Problem, StatusCode, StatusPublisher
from actionmap_teleop.ros.throttled_log import ThrottledLogger
from actionmap_teleop.safety.limits import scale_text
from actionmap_teleop.sim.arm_dynamics import substeps
from actionmap_teleop.sim.panda_sim import PandaSim, StepResult
from actionmap_teleop.sim.scene import load_scene_for, sim_robot
from actionmap_teleop.sim.scene import robot_description as arm_description
from actionmap_teleop.sim.scene_shapes import cup_shapes, cups_state, static_shapes
from actionmap_teleop.sim.task_reach import check_task_reach, has_cup_task

MARKERS_RATE_HZ = 10.0  # how often the scene markers are checked for a moved cup
MARKERS_TOLERANCE = 1e-3  # m (and quaternion components): smaller moves are not republished
COMMANDERS_CHECK_HZ = 1.0  # how often the publishers on command_topic are listed
VIEWER_CLOSE_S = 5.0  # wait this long for the viewer's window to close at shutdown


@dataclass
class CommandArbiter:
    """The first commander keeps the arm until silent for `timeout_ns`; any other is refused.

    Commanders are publisher GIDs (bytes); times are monotonic ns. A timeout of 0 turns
    arbitration off (every command admitted), as does a command whose sender is unknown.
    """

    timeout_ns: int
    owner: bytes | None = None
    owner_heard_ns: int = 0
    refused: dict[bytes, int] = field(default_factory=dict)  # GID -> when it was last refused

    def admit(self, gid: bytes | None, now_ns: int) -> bool:
        if self.timeout_ns <= 0 or gid is None:
            return True
        if gid != self.owner and (self.owner is None or now_ns - self.owner_heard_ns > self.timeout_ns):
            self.owner = gid  # the first, or the owner has been silent that long: this one takes over
            self.refused.pop(gid, None)
        if gid == self.owner:
            self.owner_heard_ns = now_ns
            return True
        self.refused[gid] = now_ns
        return False

    def ignored(self, now_ns: int) -> tuple[bytes, ...]:
        """The refused commanders heard within the timeout (the others have given up)."""
        self.refused = {g: t for g, t in self.refused.items() if now_ns - t <= self.timeout_ns}
        return tuple(sorted(self.refused))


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
    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__("sim_robot", context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        self.params = p = declare_parameters(self, PARAMS, "sim_robot.yaml", overrides)
        request_realtime(p["realtime_priority"], self.get_logger())
        profile = load_profile(p["robot"])
        self.sim = self._make_sim(profile, p)
        self.base_frame = self.sim.robot.root_bodies[0]
        self.tracking_error = 0.0  # dynamic mode: of the latest tick (rad/s)
        self.tracking_error_max = 0.0  # the largest since start-up or the last reset
        self.dt = 1.0 / p["rate_hz"]
        self._cup_every = max(1, round(p["rate_hz"] / p["cup_state_rate_hz"]))  # ticks per cup state
        self._ticks = 0
        self.timeout_ns = int(p["command_timeout"] * 1e9)
        self._lock = threading.Lock()  # the executor may be multi-threaded: reset vs tick vs commands
        self._command: np.ndarray | None = None
        self._command_ns = 0  # node-clock time the held command arrived
        self._command_src_ns = 0  # its DDS source timestamp (wall clock of the sender), 0: unknown
        self._reset_wall_ns = 0  # commands sent (DDS source time) before this are discarded
        self._invalid: Problem | None = None  # why the last command was rejected, until a valid one
        self.arbiter = CommandArbiter(int(p["arbitration_timeout"] * 1e9))
        self._ignored: tuple[bytes, ...] = ()  # the refused commanders, as last reported
        self._gid_names: dict[bytes, str] = {}  # publisher GID -> node name, from the graph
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
        self._advertise_viewer_topics(p)
        self.viewer = self._open_viewer() if p["viewer"] else None
        self.lockstep = p["lockstep"]
        self._next_step_s = 0.0  # lockstep with the viewer: the monotonic time of the next step
        self.timer = None if self.lockstep else self.create_timer(self.dt, self._tick)
        self._commanders: tuple[str, ...] = ()  # the nodes publishing on command_topic, as last checked
        self.commanders_timer = self.create_timer(1.0 / COMMANDERS_CHECK_HZ, self._check_commanders)
        self._publish(self.sim.state())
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

    @staticmethod
    def _make_sim(profile: RobotProfile, p: dict) -> PandaSim:
        """The sim of the profile's arm in its scene, the cup task's poses checked reachable."""
        sim_robot(profile)  # refuses a gripper the sim lacks before anything is built
        home = parameter_home(profile, p["home_pose"])  # its default is the Panda's ready pose
        scene = load_scene_for(profile, p["scene_file"])
        if has_cup_task(scene):
            check_task_reach(profile, scene, scene_name=p["scene_file"] or f"{profile.name}'s scene")
        return PandaSim(scene, home, p["finger_speed"], dynamics=p["dynamics"], profile=profile)

    # --- inputs ----------------------------------------------------------------------------------
    def _on_command(self, msg: Float64MultiArray, info: dict) -> None:
        if self._take_command(msg, info) and self.lockstep:
            if self.viewer is not None:
                self._hold_to_real_time()
            self._tick()  # the held command if it was taken valid and fresh, else zero

    def _hold_to_real_time(self) -> None:
        """Lockstep with the viewer: no faster than real time, so a person watches the arm move at
        its speed (without a viewer the chain runs as fast as the machine allows)."""
        now = time.monotonic()
        self._next_step_s = max(now, self._next_step_s + self.dt)
        time.sleep(self._next_step_s - now)

    def _take_command(self, msg: Float64MultiArray, info: dict) -> bool:
        """Hold a valid, fresh command (or drop the held one); False: sent before a reset, or by a
        commander that is not the one holding the arm (CommandArbiter)."""
        qdot, invalid = self.sim.validate(msg.data)
        now = self.get_clock().now().nanoseconds
        with self._lock:
            if not self.arbiter.admit(info.get(topics.PUBLISHER_GID), time.monotonic_ns()):
                return False
            sent = info.get("source_timestamp") or info.get("received_timestamp") or 0
            if sent and sent < self._reset_wall_ns:
                return False  # sent before a reset that has already been done
            age = (time.time_ns() - sent) * 1e-9 if sent else 0.0
            if age > self.timeout_ns * 1e-9 and not self.lockstep:  # lockstep: the sim waited for it
                self._command = None  # a late command is never executed, nor the one before it
                self.throttled.warn("late-command",
                    f"dropped a velocity command {age:.3f} s old (its DDS source timestamp; "
                    f"timeout {self.params['command_timeout']:g} s)")
                return True
            if invalid:
                self._command, self._invalid = None, invalid  # halt now rather than keep the previous one
                self.throttled.warn("invalid-command", f"rejected velocity command: {invalid.reason}")
                return True
            self._command, self._command_ns, self._command_src_ns = qdot, now, sent
            self._invalid = None
            return True

    def _on_gripper(self, msg: Bool) -> None:
        with self._lock:
            self.sim.set_gripper(msg.data)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            self._command = None
            self._reset_wall_ns = time.time_ns()
            result = self.sim.reset()
            self.tracking_error = self.tracking_error_max = 0.0
            self._publish(result)
            self._publish_markers()
        response.success = True
        response.message = "reset to the home pose " + np.array2string(self.sim.home, precision=4)
        self.get_logger().info("reset to the home pose")
        return response

    # --- control loop ----------------------------------------------------------------------------
    def _fresh(self, now: int) -> bool:
        """The held command is younger than the timeout by arrival (node clock) and by source stamp
        (in lockstep the command just taken: the step waits for it, however long it took)."""
        if self.lockstep or self._command is None:
            return self._command is not None
        if abs(now - self._command_ns) > self.timeout_ns:
            return False
        return not self._command_src_ns or time.time_ns() - self._command_src_ns <= self.timeout_ns

    def _tick(self) -> None:
        if not self.lockstep:  # lockstep steps come when commands do: no period to keep
            self.cycles.tick()
        now = self.get_clock().now().nanoseconds
        with self._lock:
            fresh = self._fresh(now)
            if self._command is not None and not fresh:
                self._command = None
                self.throttled.info("command-timeout",
                    f"no joint velocity command for {self.params['command_timeout']:g} s: halting")
            result = self.sim.step(self._command if fresh else np.zeros(self.sim.n), self.dt)
            self.tracking_error = result.tracking_error
            self.tracking_error_max = max(self.tracking_error_max, result.tracking_error)
            self._ticks += 1
            self._publish(result, cup=self._ticks % self._cup_every == 0)
            invalid = self._invalid
        self._report(result)
        self._publish_status(result, fresh, invalid)
        if self.viewer is not None and self.viewer.is_running():
            self.viewer.sync()

    def _report(self, r: StepResult) -> None:
        if r.collision_refused:
            self.throttled.warn("collision", f"collision: {r.contact.describe()}; holding the safe pose")
        if r.gripper_contact is not None:
            self.throttled.warn("fingers-blocked", f"fingers blocked: {r.gripper_contact.describe()}")
        if r.joint_limit:
            self.throttled.warn("joint-limit", "position limit reached at " + ", ".join(r.joint_limit))
        if r.velocity_scaled:
            self.throttled.info("velocity-scaled",
                                f"command scaled by {scale_text(r.velocity_scale)} to the limits")

    def _publish_status(self, r: StepResult, fresh: bool, invalid: Problem | None) -> None:
        extra = ({"tracking_error": f"{self.tracking_error:.4f}",
                  "tracking_error_max": f"{self.tracking_error_max:.4f}"} if self.sim.dynamics else {})
        conflict = self._conflict()
        if r.collision_refused:
            self.status.publish(StatusCode.COLLISION_REFUSED, r.contact.describe(), halted=False, **extra)
        elif r.joint_limit:
            self.status.publish(StatusCode.JOINT_LIMIT, "position limit at " + ", ".join(r.joint_limit),
                                halted=False, **extra)
        elif conflict:
            owner, ignored = conflict
            self.status.publish(StatusCode.CONFLICTING_COMMANDERS,
                                f"ignoring commands from {ignored}: {owner} came first and keeps the arm",
                                halted=not fresh, commander=owner, ignored=ignored, **extra)
        elif invalid:
            self.status.publish(invalid.code, f"rejected command: {invalid.reason}", **extra)
        elif not fresh:
            limit = self.params["command_timeout"]
            self.status.publish(StatusCode.COMMAND_TIMEOUT, f"no command younger than {limit:g} s: holding",
                                **extra)
        elif r.velocity_scaled:
            self.status.publish(StatusCode.VELOCITY_SCALED,
                                f"command scaled by {scale_text(r.velocity_scale)}",
                                scale=f"{r.velocity_scale:.4f}", **extra)
        else:
            self.status.publish(StatusCode.OK, "executing the command", **extra)

    def _publish(self, r: StepResult, cup: bool = True) -> None:
        stamp = self.get_clock().now().to_msg()
        state = JointState()
        state.header.stamp = stamp
        state.name = list(self.sim.joint_names)
        state.position = r.positions.tolist()
        state.velocity = r.velocities.tolist()
        self.state_pub.publish(state)
        pose = PoseStamped()
        pose.header.stamp = stamp
        pose.header.frame_id = self.base_frame
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = r.hand_position.tolist()
        w, x, y, z = r.hand_quaternion.tolist()
        o = pose.pose.orientation
        o.w, o.x, o.y, o.z = w, x, y, z
        self.pose_pub.publish(pose)
        if self.cup and cup:
            self._publish_cup(stamp)

    def _publish_cup(self, stamp) -> None:
        snap = self.sim.task_snapshot(stamp.sec + stamp.nanosec * 1e-9, self.cup)
        self.cup_state_pub.publish(String(data=snap.to_json()))
        pose = PoseStamped()
        pose.header.stamp = stamp
        pose.header.frame_id = self.base_frame
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = snap.position
        o = pose.pose.orientation
        o.w, o.x, o.y, o.z = snap.quaternion
        self.cup_pose_pub.publish(pose)

    def _conflict(self) -> tuple[str, str] | None:
        """(the commander's node, the ignored ones' nodes) while one is refused; logs each change."""
        with self._lock:
            ignored, owner = self.arbiter.ignored(time.monotonic_ns()), self.arbiter.owner
        if ignored != self._ignored:
            self._log_conflict(owner, ignored)
        self._ignored = ignored
        if not ignored:
            return None
        return self._node_of(owner), ", ".join(self._node_of(g) for g in ignored)

    def _log_conflict(self, owner: bytes | None, ignored: tuple[bytes, ...]) -> None:
        topic = self.params["command_topic"]
        if ignored:
            names = ", ".join(self._node_of(g) for g in ignored)
            self.get_logger().warn(
                f"conflicting commanders on {topic}: ignoring {names}; "
                f"{self._node_of(owner)} came first and keeps the arm until silent for "
                f"{self.params['arbitration_timeout']:g} s")
        else:
            self.get_logger().info(f"no conflicting commander on {topic} any more: {self._node_of(owner)} "
                                   "commands the arm")

    def _node_of(self, gid: bytes | None) -> str:
        """The node of a publisher GID, from the graph (looked up again for a GID not seen yet)."""
        if gid is not None and gid not in self._gid_names:
            topic = self.resolve_topic_name(self.params["command_topic"])
            for i in self.get_publishers_info_by_topic(topic):
                name = (i.node_namespace.rstrip("/") + "/" + i.node_name) if i.node_name else "(unknown node)"
                self._gid_names[bytes(i.endpoint_gid)[:len(gid)]] = name
        return self._gid_names.get(gid, f"(a publisher not in the graph, GID {gid.hex() if gid else '?'})")

    def _check_commanders(self) -> None:
        """WARN when more than one publisher commands the arm (timer at COMMANDERS_CHECK_HZ)."""
        topic = self.resolve_topic_name(self.params["command_topic"])  # as remapped, in this namespace
        infos = self.get_publishers_info_by_topic(topic)
        names = tuple(sorted(
            (i.node_namespace.rstrip("/") + "/" + i.node_name) if i.node_name else "(unknown node)"
            for i in infos))
        if names == self._commanders:
            return
        before, self._commanders = self._commanders, names
        if len(names) > 1:
            rule = ("the first to send keeps the arm, the others' commands are refused"
                    if self.arbiter.timeout_ns > 0 else
                    "they fight over the arm (arbitration off: each tick executes the latest command)")
            self.get_logger().warn(f"{len(names)} publishers on {topic}: {', '.join(names)}: {rule}; "
                                   "stop all but one commander")
        elif len(before) > 1:
            self.get_logger().info(f"one commander on {topic} again: {', '.join(names) or 'none'}")

    # --- viewers: /robot_description, /scene_markers -----------------------------------------------
    def _advertise_viewer_topics(self, p: dict) -> None:
        description = arm_description(self.sim.profile)
        missing = missing_meshes(description)
        if missing:
            self.get_logger().warn(f"{len(missing)} mesh file(s) of the URDF not found, e.g. {missing[0]}")
        latched = topics.LATCHED_QOS
        self.description_pub = topics.advertise(self, String, p["robot_description_topic"], latched)
        self.description_pub.publish(String(data=description))
        self.markers_pub = topics.advertise(self, MarkerArray, p["scene_markers_topic"], latched)
        self._static_markers = shape_markers(static_shapes(self.sim.scene), self.base_frame)  # built once
        self._markers_state = np.zeros(0)
        self._publish_markers()
        self.markers_timer = self.create_timer(1.0 / MARKERS_RATE_HZ, self._update_markers)

    def _publish_markers(self) -> None:
        """The scene as it is now (the caller holds the lock or owns the sim)."""
        self._markers_state = cups_state(self.sim.cups)
        moving = shape_markers(cup_shapes(self.sim.scene, self.sim.cups), self.base_frame)
        self.markers_pub.publish(marker_array([*self._static_markers, *moving], self.base_frame))

    def _update_markers(self) -> None:
        """Republish the markers when the cup or its contents moved (timer at MARKERS_RATE_HZ)."""
        with self._lock:
            state = cups_state(self.sim.cups)
            if state.shape != self._markers_state.shape or np.any(np.abs(state - self._markers_state)
                                                                   > MARKERS_TOLERANCE):
                self._publish_markers()

    def _open_viewer(self):
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            self.get_logger().warn("viewer requested but there is no DISPLAY: running without it")
            return None
        try:
            import mujoco.viewer

            before = set(threading.enumerate())
            viewer = mujoco.viewer.launch_passive(self.sim.model, self.sim.data)
            # The viewer's render loop runs on its own thread; it must end before the process
            # exits, or glfw's atexit terminate races it (an abort in pthread_mutex_lock).
            self._viewer_threads = [t for t in threading.enumerate() if t not in before]
            return viewer
        except Exception as err:  # noqa: BLE001 - a missing GL backend must not stop the sim
            self.get_logger().warn(f"cannot open the MuJoCo viewer ({err}): running without it")
            return None

    def destroy_node(self) -> None:
        if getattr(self, "viewer", None) is not None:  # None too when __init__ failed before the viewer
            self.viewer.close()
            self.viewer = None
            for thread in getattr(self, "_viewer_threads", ()):
                thread.join(VIEWER_CLOSE_S)
        super().destroy_node()


def main(args=None) -> int:
    return run_node(lambda: SimRobotNode(), args)


if __name__ == "__main__":
    raise SystemExit(main())
