"""`record_demo`: records joint-state demonstrations to rosbag2 bags, one bag per demo.

    record_demo [--ros-args -p output_dir:=~/demos -p auto_segment:=true]

Subscribes  `joint_state_topic` (sensor_msgs/JointState) of the sim or of a real arm,
            e.g. one in gravity compensation moved by hand (kinesthetic teaching);
            `joy_topic` (sensor_msgs/Joy) when `record_button` >= 0.
Services    ~/start, ~/stop (std_srvs/Trigger): begin / end a demonstration.
Publishes   ~/status (diagnostic_msgs/DiagnosticStatus): IDLE, RECORDING or ERROR (write errors).

Segmentation: a demonstration starts on ~/start or a press of `record_button` (press
edges toggle: press to start, press again to stop) and ends on ~/stop or the next press.
With `auto_segment`, it also starts by itself when some joint moves faster than
`start_speed` (rad/s, measured over 50 ms windows) and ends after `idle_timeout` s
without such motion; an auto-started demo keeps the ~0.1 s before the motion (the start
pose) and drops the trailing rest. A demo started by hand only ends by hand; after any
stop, motion starts a new demo only once the arm has been at rest (so ~/stop mid-motion
does not immediately start the next one).

Files: each demonstration is its own bag directory `output_dir/demo_000`, `demo_001`, ...
(rosbag2 version 9, sqlite3; `ros2 bag info` reads it), so one demo is one file set that
can be deleted, copied or loaded (`actionmap_teleop.data.joint_bags`) on its own. The
numbering continues after the highest demo_NNN already in `output_dir`; nothing is ever
overwritten. Each bag holds the JointState messages as received (all joints, velocities,
efforts), log time = arrival on the node clock, header stamps untouched.

Writing: each message goes to the bag as it arrives, through a queue to one writer
thread (the executor never waits for the disk), and the bag's sqlite3 transaction is
committed every COMMIT_PERIOD (0.25 s) while messages come. So if the process dies
(SIGKILL, OOM, power loss) the bag keeps everything up to the last commit, well within
the last second; it lacks only metadata.yaml, and joint_bags reads it anyway, saying how
many messages it recovered. An auto-started demo holds back the samples of a rest in
memory (at most `idle_timeout` of them) until motion resumes, because a rest that ends
the demo is dropped. When a demo ends the bag is closed (metadata.yaml written):
"saved demo_003: ..." is logged once it is complete, and `saved` lists it. On shutdown
(SIGINT, SIGTERM) while recording, the current demo is saved and the node waits for the
writer before it is destroyed.

Write errors (a full disk, a read-only folder): ~/start opens the bag before it replies, so
it fails with the reason when the bag cannot be made. A write or commit that fails later
ends the demo then and there with what was committed (the bag is left unfinished, which
joint_bags reads), logs one ERROR and turns `~/status` to ERROR with the reason; the next
~/stop replies success: false with it, and the next ~/start tries again (it works once there
is room). ~/stop replies once the bag is closed, with the outcome. The writer thread
survives any error. `~/status` (diagnostic_msgs/DiagnosticStatus, on a change and every
second): IDLE or RECORDING (level OK), or ERROR until a demo starts again.

Which joints: `robot` (read-only, default panda) names the arm's profile (robot/profile.py);
with `joint_names` left at the Panda's seven (the default) on another robot, its profile's
arm joints are recorded, the columns `train --robot <robot> --data bags:...` reads.

Bad input: a message lacking one of `joint_names`, with a NaN/Inf position or with
mismatched name/position lengths is skipped with a throttled warning and counted (per
demo in the "saved" line; `skipped` in total).

Without ROS: the segmentation and the status are actionmap_teleop.data.demo_recorder's
DemoRecorder, the writer thread data.demo_writer's DemoWriter; this node holds the
parameters, the subscriptions, the services, ~/status and the tick.
"""

from __future__ import annotations

import gc
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, Joy
from std_srvs.srv import Trigger

from actionmap_teleop.data.demo_recorder import DemoRecorder, RecorderSettings, recorded_joints
from actionmap_teleop.data.demo_writer import SavedDemo
from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.bag import stamp_ns
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.runner import run_node
from actionmap_teleop.ros.status import HARDWARE_ID
from actionmap_teleop.ros.throttled_log import ThrottledLogger

NODE_NAME = "record_demo"

PARAMS = [
    Param("output_dir", str, "directory of the demo_NNN bags ('~' expanded; created if missing)",
          read_only=True),
    Param("joint_state_topic", str, "joint states in (sensor_msgs/JointState)", read_only=True),
    Param("robot", str, "the arm recorded: a robot profile's name or file (robot/profile.py)",
          read_only=True),
    Param("joint_names", list, "joints a message must carry (finite) to be recorded (the Panda's, the "
          "default, on another robot: its arm joints)", read_only=True),
    Param("best_effort", bool, "subscribe best-effort (matches sensor-data publishers too)",
          read_only=True),
    Param("joy_topic", str, "Joy topic of the record button; empty: no button", read_only=True),
    Param("record_button", int, "Joy button index that toggles recording; -1: none", (-1, 127),
          read_only=True),
    Param("auto_segment", bool, "start on motion, stop after idle_timeout at rest", read_only=True),
    Param("start_speed", float, "auto_segment: a joint faster than this (rad/s) is motion",
          (1e-4, 10.0), read_only=True),
    Param("idle_timeout", float, "auto_segment: seconds without motion that end a demo",
          (0.05, 3600.0), read_only=True),
]


class RecordDemoNode(PackageNode):
    """Parameters, the subscriptions, ~/start, ~/stop and ~/status around a DemoRecorder
    (data.demo_recorder), which decides, and its writer thread (data.demo_writer)."""

    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        self.params = p = declare_parameters(self, PARAMS, f"{NODE_NAME}.yaml", overrides)
        self.output_dir = Path(p["output_dir"]).expanduser()
        self.topic = self.resolve_topic_name(p["joint_state_topic"])  # as logged: /left/joint_states
        self.joint_names = recorded_joints(p["robot"], p["joint_names"])
        self.settings = s = RecorderSettings(
            self.output_dir, self.topic,
            topics.root_name(self.topic),  # the bag's: the demo loaders read /joint_states in any namespace
            self.joint_names, bool(p["auto_segment"]), float(p["start_speed"]), float(p["idle_timeout"]),
            int(p["record_button"]))
        self.recorder = DemoRecorder(s, self.get_logger(), self._now)  # starts the writer thread
        self._status_pub = topics.advertise(self, DiagnosticStatus, "~/status", topics.STATUS_QOS)

        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=100,  # a recorder wants every message: queue a burst rather than drop it
            reliability=ReliabilityPolicy.BEST_EFFORT if p["best_effort"] else ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self.create_subscription(JointState, self.topic, self._on_joint_state, qos)
        has_button = bool(p["joy_topic"]) and s.button >= 0
        if has_button:
            self.create_subscription(Joy, p["joy_topic"], self._on_joy, JOY_QOS)
        self.create_service(Trigger, "~/start", self._on_start)
        self.create_service(Trigger, "~/stop", self._on_stop)
        self.create_timer(0.05, self._tick)
        button = f"button {s.button} on {p['joy_topic']}" if has_button else "none"
        auto = (f"on (start above {s.start_speed:g} rad/s, stop after {p['idle_timeout']:g} s at rest)"
                if s.auto else "off")
        self.get_logger().info(
            f"ready to record {self.topic} ({len(self.joint_names)} joints) to {self.output_dir}/demo_NNN; "
            f"services {self.get_fully_qualified_name()}/start, /stop; record button: {button}; "
            f"auto-segmentation: {auto}"
        )

    # --- public state --------------------------------------------------------------------------
    @property
    def recording(self) -> str | None:
        """Name of the demo being recorded, or None."""
        return self.recorder.recording

    @property
    def saved(self) -> list[SavedDemo]:
        """The demos saved so far (appended by the writer thread once a bag is complete)."""
        return self.recorder.saved

    @property
    def received(self) -> int:
        return self.recorder.received

    @property
    def skipped(self) -> int:
        """All skipped messages since start-up."""
        return self.recorder.skipped

    def start_demo(self, trigger: str, pre_roll: list | None = None) -> tuple[bool, str]:
        return self.recorder.start(trigger, pre_roll)

    def stop_demo(self, reason: str, *, trim: bool = False) -> tuple[bool, str]:
        return self.recorder.stop(reason, trim=trim)

    # --- callbacks -------------------------------------------------------------------------------
    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_joint_state(self, msg: JointState) -> None:
        # An unstamped message (stamp 0) is timed by its arrival.
        warning = self.recorder.take_sample(msg.name, msg.position, stamp_ns(msg.header.stamp), msg)
        if warning:
            self.throttled.warn("skipped-message", warning)

    def _on_joy(self, msg: Joy) -> None:
        warning = self.recorder.take_buttons(msg.buttons)
        if warning:
            self.throttled.warn("record-button", warning)

    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.start_demo("start service")
        return response

    def _on_stop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.stop_demo("stop service")
        return response

    def _publish_status(self) -> None:
        """~/status: IDLE or RECORDING (OK), or ERROR; at once on a change, else every second."""
        status = self.recorder.status_due(time.monotonic_ns())
        if status is None:
            return
        self._status_pub.publish(DiagnosticStatus(
            level=DiagnosticStatus.ERROR if status.error else DiagnosticStatus.OK,
            name=self.get_fully_qualified_name(), message=f"{status.code}: {status.reason}",
            hardware_id=HARDWARE_ID, values=[KeyValue(key=k, value=v) for k, v in status.values.items()]))

    def _tick(self) -> None:
        now = self._now()
        self._publish_status()
        warning = self.recorder.tick(now)
        if warning:
            self.throttled.warn("stale-recording", warning, period_s=2.0)

    # --- shutdown --------------------------------------------------------------------------------
    def close(self) -> None:
        """Save the demo being recorded and wait for every pending write (idempotent)."""
        # Collect garbage here, on the main thread, before the writer thread gets busy: Ctrl-C
        # leaves the interrupted executor of run_node in reference cycles, and when a
        # collection triggered by the writer's allocations (closing the bag) finalized them
        # there, the process segfaulted in rclpy's signal-handler thread
        # (rcl_trigger_guard_condition) in 8 of 25 SIGINT shutdowns; 0 of 24 with this line.
        gc.collect()
        self.recorder.close()

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(lambda: RecordDemoNode(), args)


if __name__ == "__main__":
    raise SystemExit(main())
