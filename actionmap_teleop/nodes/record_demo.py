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
"""

from __future__ import annotations

import gc
import queue
import shutil
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, Joy
from std_srvs.srv import Trigger

from actionmap_teleop.data.joint_bags import MotionDetector, demo_name, next_demo_index
from actionmap_teleop.joy.bag import JOINT_STATE_TYPE, BagStream, stamp_ns
from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.robot.profile import default_profile, load_profile
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.runner import run_node
from actionmap_teleop.ros.status import HARDWARE_ID
from actionmap_teleop.ros.throttled_log import ThrottledLogger

NODE_NAME = "record_demo"
SPEED_WINDOW = 0.05  # s over which auto-segmentation measures joint speed
STALE_WARNING = 1.0  # s without a usable joint state while recording -> warn
COMMIT_PERIOD = 0.25  # s between commits of the bag being recorded: what a crash can lose
WRITER_WAIT = 30.0  # s a start or stop waits for the writer to open or close its bag
STATUS_PERIOD = 1.0  # s between ~/status messages that repeat the state (a change goes at once)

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


@dataclass(frozen=True)
class SavedDemo:
    name: str
    path: Path
    samples: int
    duration: float  # s, first to last sample (header stamps, else arrival)
    skipped: int  # messages skipped while it was recorded


@dataclass
class _Segment:
    index: int
    name: str
    trigger: str  # "start service", "button", "motion"
    samples: int = 0  # sent to the writer
    first_t: int = 0  # sample time (ns) of the first and the last of them
    last_t: int = 0
    skipped: int = 0
    held: list | None = None  # auto: samples since a rest began, (arrival ns, JointState, sample ns)
    started_ns: int = 0  # node clock
    failed: bool = field(default=False, compare=False)  # writer thread: the bag could not be written
    error: str = ""  # why, for the service reply and ~/status
    opened: threading.Event = field(default_factory=threading.Event, compare=False)  # writer: open tried
    done: threading.Event = field(default_factory=threading.Event, compare=False)  # writer: closed
    result: tuple[bool, str] = (False, "")  # the close's outcome, once done


def _rejection(msg: JointState, names: tuple[str, ...]) -> str | None:
    """Why a message cannot be recorded, or None."""
    if len(msg.position) != len(msg.name):
        return f"{len(msg.name)} names but {len(msg.position)} positions"
    index = {n: i for i, n in enumerate(msg.name)}
    missing = [n for n in names if n not in index]
    if missing:
        return "missing joint(s) " + ", ".join(missing)
    bad = [n for n in names if not np.isfinite(msg.position[index[n]])]
    if bad:
        return "non-finite position of " + ", ".join(bad)
    return None


def recorded_joints(robot: str, joint_names) -> tuple[str, ...]:
    """The joints to record: `joint_names`, or the robot's arm joints where they are left at
    the Panda's default and the robot is another arm."""
    names = tuple(str(n) for n in joint_names)
    if names == default_profile().arm_joints and robot != default_profile().name:
        return load_profile(robot).arm_joints
    return names


class RecordDemoNode(PackageNode):
    def __init__(self, *, context=None, overrides: dict | None = None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        self.params = p = declare_parameters(self, PARAMS, f"{NODE_NAME}.yaml", overrides)
        self.output_dir = Path(p["output_dir"]).expanduser()
        self.topic = self.resolve_topic_name(p["joint_state_topic"])  # as logged: /left/joint_states
        self.bag_name = topics.root_name(self.topic)  # the demo loaders read /joint_states in any namespace
        self.joint_names = recorded_joints(p["robot"], p["joint_names"])
        if not self.joint_names:
            raise ValueError("record_demo: joint_names is empty")
        self.auto = bool(p["auto_segment"])
        self.start_speed = float(p["start_speed"])
        self.idle_ns = int(p["idle_timeout"] * 1e9)
        self.button = int(p["record_button"])

        self._lock = threading.Lock()
        self._segment: _Segment | None = None
        self._reserved: set[int] = set()  # indices being written
        self._queue: queue.SimpleQueue = queue.SimpleQueue()  # to the writer thread, in order
        self._writer = threading.Thread(target=self._write_loop, name="record_demo_writer", daemon=True)
        self._detector = MotionDetector(SPEED_WINDOW)
        self._last_motion_ns = 0
        self._last_valid_ns: int | None = None
        self._button_prev: bool | None = None
        self._armed = True  # auto: may start on motion (after any stop, only once at rest again)
        self._closed = False
        self.saved: list[SavedDemo] = []  # appended by the writer thread once a bag is complete
        self._writer.start()
        self.skipped = 0  # all skipped messages since start-up
        self.received = 0
        self.error = ""  # the last write error, until a demo starts again: ~/status says ERROR
        self._status_pub = topics.advertise(self, DiagnosticStatus, "~/status", topics.STATUS_QOS)
        self._status_sent: tuple[str, str, int] | None = None  # (code, reason, monotonic ns)

        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=100,  # a recorder wants every message: queue a burst rather than drop it
            reliability=ReliabilityPolicy.BEST_EFFORT if p["best_effort"] else ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self.create_subscription(JointState, self.topic, self._on_joint_state, qos)
        has_button = bool(p["joy_topic"]) and self.button >= 0
        if has_button:
            self.create_subscription(Joy, p["joy_topic"], self._on_joy, JOY_QOS)
        self.create_service(Trigger, "~/start", self._on_start)
        self.create_service(Trigger, "~/stop", self._on_stop)
        self.create_timer(0.05, self._tick)
        button = f"button {self.button} on {p['joy_topic']}" if has_button else "none"
        auto = (f"on (start above {self.start_speed:g} rad/s, stop after {p['idle_timeout']:g} s at rest)"
                if self.auto else "off")
        self.get_logger().info(
            f"ready to record {self.topic} ({len(self.joint_names)} joints) to {self.output_dir}/demo_NNN; "
            f"services {self.get_fully_qualified_name()}/start, /stop; record button: {button}; "
            f"auto-segmentation: {auto}"
        )

    # --- public state --------------------------------------------------------------------------
    @property
    def recording(self) -> str | None:
        """Name of the demo being recorded, or None."""
        seg = self._segment
        return seg.name if seg is not None else None

    # --- segment control -------------------------------------------------------------------------
    def start_demo(self, trigger: str, pre_roll: list | None = None) -> tuple[bool, str]:
        with self._lock:
            if self._closed:
                return False, "shutting down"
            if self._segment is not None:
                return False, f"already recording {self._segment.name}"
            try:
                self.output_dir.mkdir(parents=True, exist_ok=True)
            except OSError as err:
                self.get_logger().error(f"cannot create {self.output_dir}: {err}")
                return False, f"cannot create {self.output_dir}: {err}"
            index = next_demo_index(self.output_dir, self._reserved)
            self._reserved.add(index)
            now = self._now()
            self._segment = seg = _Segment(index, demo_name(index), trigger, started_ns=now)
            self._queue.put(("open", seg))  # before any write of it
            for item in pre_roll or ():
                self._emit(seg, item)
            self._last_motion_ns = now
        if not seg.opened.wait(WRITER_WAIT):
            self._write_failed(seg, None, f"the writer did not open {seg.name} in {WRITER_WAIT:g} s")
        if seg.failed:
            with self._lock:
                self._reserved.discard(index)
                self._armed = False  # auto: try again after the next rest, not on every moving sample
            return False, f"cannot record {seg.name}: {seg.error}"
        text = f"recording {demo_name(index)} ({trigger})"
        self.get_logger().info(text)
        return True, text

    def stop_demo(self, reason: str, *, trim: bool = False) -> tuple[bool, str]:
        with self._lock:
            seg, self._segment = self._segment, None
            if seg is None:
                return False, f"not recording: {self.error}" if self.error else "not recording"
            self._armed = False  # a demo stopped mid-motion must not restart by itself at once
            held, seg.held = seg.held or [], None
            if not trim:  # the rest held back is part of the demo after all
                for item in held:
                    self._emit(seg, item)
            if seg.samples < 2:
                self._queue.put(("discard", seg))
                text = (f"discarded {seg.name}: {seg.samples} sample(s), a demonstration needs at least 2 "
                        f"(is anything publishing {self.topic}?)")
                self.get_logger().warn(text)
                return False, text
            duration = (seg.last_t - seg.first_t) * 1e-9
            self._queue.put(("close", seg, duration))
        self.get_logger().info(f"stopped {seg.name} ({reason}): writing {seg.samples} samples, "
                               f"{duration:.1f} s")
        if not seg.done.wait(WRITER_WAIT):
            return False, f"stopped {seg.name} ({reason}): the writer did not finish it in {WRITER_WAIT:g} s"
        ok, outcome = seg.result
        return ok, f"stopped {seg.name} ({reason}): {outcome}"

    def _emit(self, seg: _Segment, item: tuple) -> None:
        """Send one sample to the writer (under the lock)."""
        if seg.samples == 0:
            seg.first_t = item[2]
        seg.samples += 1
        seg.last_t = item[2]
        self._queue.put(("write", seg, item))

    # --- writer thread ---------------------------------------------------------------------------
    def _write_loop(self) -> None:
        """Open, write, commit and close bags in queue order; commit at least every COMMIT_PERIOD.

        Writes commit when a commit is due; the node's tick (every 0.05 s) sends a "tick"
        while recording, so a bag is committed on time when messages stop coming too. A
        write or commit that fails ends that demo (`_write_failed`); nothing ends the loop
        but the None of close().
        """
        streams: dict[str, tuple[_Segment, BagStream]] = {}
        while True:
            op = self._queue.get()
            if op is None:
                return
            try:
                if op[0] == "tick":
                    for seg, st in list(streams.values()):
                        self._disk(seg, st, streams, st.commit_if_due)
                else:
                    self._handle(op, streams)
            except Exception as err:  # noqa: BLE001 - the writer thread must keep going
                self.get_logger().error(f"record_demo writer: {op[0]}: {err!r}")

    def _handle(self, op: tuple, streams: dict[str, tuple[_Segment, BagStream]]) -> None:
        kind, seg = op[0], op[1]
        if kind == "open":
            try:
                stream = self._open_stream(seg)
                if stream is not None:
                    streams[seg.name] = (seg, stream)
                    with self._lock:
                        self.error = ""  # a bag opened: recording again (a later failure says so)
            finally:
                seg.opened.set()
            return
        if kind == "write":
            entry = streams.get(seg.name)
            if entry is not None and not seg.failed:
                t_ns, msg, _ = op[2]
                self._disk(seg, entry[1], streams, entry[1].write, self.bag_name, JOINT_STATE_TYPE, t_ns, msg)
            return
        entry = streams.pop(seg.name, None)
        try:
            if kind == "discard":
                if entry is not None:
                    entry[1].discard()
                return
            seg.result = self._finish(seg, entry[1] if entry else None, op[2])
        finally:
            with self._lock:
                self._reserved.discard(seg.index)
            seg.done.set()

    def _disk(self, seg: _Segment, stream: BagStream, streams: dict, action, *args) -> None:
        """Run a write or commit of `seg`'s bag; one that fails ends the demo with what was committed."""
        try:
            action(*args)
        except Exception as err:  # noqa: BLE001 - sqlite3/OSError: disk full, read-only, gone
            streams.pop(seg.name, None)
            stream.abandon()
            self._write_failed(seg, stream, f"{err}")

    def _open_stream(self, seg: _Segment) -> BagStream | None:
        path = self.output_dir / seg.name
        try:
            return BagStream(path, COMMIT_PERIOD)
        except Exception as err:  # noqa: BLE001 - a failed open must be reported, not kill the thread
            shutil.rmtree(path, ignore_errors=True)  # nothing was committed to it
            self._write_failed(seg, None, f"cannot create a bag in {path}: {err}")
            return None

    def _write_failed(self, seg: _Segment, stream: BagStream | None, why: str) -> None:
        """End `seg` for good: ERROR on ~/status, the reason for the next service reply and the log."""
        if stream is not None:
            why = (f"writing {seg.name} failed: {why}; the demo ended with its {stream.committed} committed "
                   f"sample(s), kept in {stream.path} (an unfinished bag: train's bags: source reads it)")
        with self._lock:
            seg.failed, seg.error = True, why
            if self._segment is seg:
                self._segment = None
                self._armed = False
            self.error = why
        self.get_logger().error(why)

    def _finish(self, seg: _Segment, stream: BagStream | None, duration: float) -> tuple[bool, str]:
        """Close `seg`'s bag: (saved, what to reply)."""
        if stream is None or seg.failed:
            return False, seg.error or f"{seg.name} has no bag"
        try:
            samples = stream.close()
        except Exception as err:  # noqa: BLE001 - a failed write must be reported, not kill the thread
            stream.abandon()
            self._write_failed(seg, stream, f"closing it: {err}")
            return False, seg.error
        skipped = f", {seg.skipped} message(s) skipped" if seg.skipped else ""
        self.saved.append(SavedDemo(seg.name, stream.path, samples, duration, seg.skipped))
        text = f"saved {seg.name}: {samples} samples, {duration:.1f} s{skipped} -> {stream.path}"
        self.get_logger().info(text)
        return True, text

    # --- callbacks -------------------------------------------------------------------------------
    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_joint_state(self, msg: JointState) -> None:
        now = self._now()
        self.received += 1
        why = _rejection(msg, self.joint_names)
        if why is not None:
            with self._lock:
                self.skipped += 1
                if self._segment is not None:
                    self._segment.skipped += 1
            self.throttled.warn("skipped-message",
                f"skipping a {self.topic} message: {why} ({self.skipped} skipped so far)")
            return
        t_ns = stamp_ns(msg.header.stamp) or now  # an unstamped message is timed by its arrival
        item = (now, msg, t_ns)
        self._last_valid_ns = now
        speed = None
        if self.auto:
            index = {n: i for i, n in enumerate(msg.name)}
            q = np.array([msg.position[index[n]] for n in self.joint_names])
            speed = self._detector.update(t_ns * 1e-9, q, item)
        moving = speed is not None and speed > self.start_speed
        with self._lock:
            seg = self._segment
            if seg is not None:
                if seg.held is not None:  # auto, at rest: kept only if motion resumes
                    seg.held.append(item)
                    if moving:
                        for held in seg.held:
                            self._emit(seg, held)
                        seg.held = None
                else:
                    self._emit(seg, item)
                    if seg.trigger == "motion" and speed is not None and not moving:
                        seg.held = []  # rest began: this sample is the last one kept for now
            if moving:
                self._last_motion_ns = now
            elif speed is not None:
                self._armed = True
            start = moving and seg is None and self._armed
        if start:
            # The pre-roll already holds this message: it is the demo's last sample so far.
            self.start_demo("motion", self._detector.pre_roll())

    def _on_joy(self, msg: Joy) -> None:
        if self.button >= len(msg.buttons):
            self.throttled.warn("record-button",
                f"record_button {self.button} but the Joy message has {len(msg.buttons)} buttons")
            return
        pressed = bool(msg.buttons[self.button])
        prev, self._button_prev = self._button_prev, pressed
        if prev is None or not pressed or prev:
            return  # only press edges count; a button already held at start-up is no press
        if self._segment is None:
            self.start_demo("button")
        else:
            self.stop_demo("button")

    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.start_demo("start service")
        return response

    def _on_stop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.stop_demo("stop service")
        return response

    def _publish_status(self) -> None:
        """~/status: IDLE or RECORDING (OK), or ERROR with the last write error until a demo
        starts again; at once on a change, else every STATUS_PERIOD."""
        seg = self._segment
        if self.error:
            level, code, reason = DiagnosticStatus.ERROR, "ERROR", self.error
        elif seg is not None:
            level, code, reason = DiagnosticStatus.OK, "RECORDING", f"recording {seg.name} ({seg.trigger})"
        else:
            level, code, reason = DiagnosticStatus.OK, "IDLE", f"{len(self.saved)} demo(s) saved"
        now = time.monotonic_ns()
        sent = self._status_sent
        if sent is not None and sent[:2] == (code, reason) and now - sent[2] < STATUS_PERIOD * 1e9:
            return
        self._status_sent = (code, reason, now)
        values = {"code": code, "recording": seg.name if seg is not None else "",
                  "saved": str(len(self.saved))}
        self._status_pub.publish(DiagnosticStatus(
            level=level, name=self.get_fully_qualified_name(), message=f"{code}: {reason}",
            hardware_id=HARDWARE_ID, values=[KeyValue(key=k, value=v) for k, v in values.items()]))

    def _tick(self) -> None:
        now = self._now()
        self._publish_status()
        seg = self._segment
        if seg is None:
            return
        self._queue.put(("tick",))  # the writer commits the bag if its commit is due
        if seg.trigger == "motion" and now - self._last_motion_ns > self.idle_ns:
            self.stop_demo(f"{self.params['idle_timeout']:g} s at rest", trim=True)
            return
        last = max(self._last_valid_ns or 0, seg.started_ns)
        if now - last > STALE_WARNING * 1e9:
            self.throttled.warn("stale-recording", f"recording {seg.name} but no usable message on "
                                f"{self.topic} for {STALE_WARNING:g} s", period_s=2.0)

    # --- shutdown --------------------------------------------------------------------------------
    def close(self) -> None:
        """Save the demo being recorded and wait for every pending write (idempotent)."""
        # Collect garbage here, on the main thread, before the writer thread gets busy: Ctrl-C
        # leaves the interrupted executor of run_node in reference cycles, and when a
        # collection triggered by the writer's allocations (closing the bag) finalized them
        # there, the process segfaulted in rclpy's signal-handler thread
        # (rcl_trigger_guard_condition) in 8 of 25 SIGINT shutdowns; 0 of 24 with this line.
        gc.collect()
        if self._segment is not None:
            self.stop_demo("shutdown", trim=self._segment.trigger == "motion")
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._queue.put(None)
        self._writer.join()

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(lambda: RecordDemoNode(), args)


if __name__ == "__main__":
    raise SystemExit(main())
