"""What record_demo decides, without ROS: when a demonstration starts and ends, which
samples it keeps, and what its status says.

`DemoRecorder` takes the joint-state samples (names, positions, the sample time and the
message itself, which goes to the bag as received), the record button's state, start and
stop requests and a tick every 0.05 s; a `DemoWriter` thread (data.demo_writer) writes the
bags. A demonstration starts on a request or a press of the record button (a button already
held at start-up is no press) and ends on the next. With `auto`, it also starts when some
joint moves faster than `start_speed` (over SPEED_WINDOW windows, data.joint_bags'
MotionDetector) and ends after `idle_timeout` s without such motion; an auto-started demo
keeps the pre-roll before the motion, holds back the samples of a rest until motion resumes,
and drops the rest that ends it. After any stop, motion starts a new demo only once the arm
has been at rest. The caller (nodes/record_demo) logs the warnings returned here, throttled.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from actionmap_teleop.data.demo_writer import DemoWriter, Log, Sample, SavedDemo, Segment
from actionmap_teleop.data.joint_bags import MotionDetector, demo_name, next_demo_index
from actionmap_teleop.robot.profile import default_profile, load_profile

SPEED_WINDOW = 0.05  # s over which auto-segmentation measures joint speed
STALE_WARNING = 1.0  # s without a usable joint state while recording -> warn
WRITER_WAIT = 30.0  # s a start or stop waits for the writer to open or close its bag
STATUS_PERIOD = 1.0  # s between statuses that repeat the state (a change goes at once)


def rejection(names: Sequence[str], positions: Sequence[float], wanted: Sequence[str]) -> str | None:
    """Why a joint state (its names and positions) cannot be recorded, or None."""
    if len(positions) != len(names):
        return f"{len(names)} names but {len(positions)} positions"
    index = {n: i for i, n in enumerate(names)}
    missing = [n for n in wanted if n not in index]
    if missing:
        return "missing joint(s) " + ", ".join(missing)
    bad = [n for n in wanted if not np.isfinite(positions[index[n]])]
    if bad:
        return "non-finite position of " + ", ".join(bad)
    return None


def recorded_joints(robot: str, joint_names: Sequence[Any]) -> tuple[str, ...]:
    """The joints to record: `joint_names`, or the robot's arm joints where they are left at
    the Panda's default and the robot is another arm."""
    names = tuple(str(n) for n in joint_names)
    if names == default_profile().arm_joints and robot != default_profile().name:
        return load_profile(robot).arm_joints
    return names


@dataclass(frozen=True)
class RecorderSettings:
    output_dir: Path  # of the demo_NNN bags
    topic: str  # the joint-state topic, as the messages name it
    bag_topic: str  # its name inside the bags
    joint_names: tuple[str, ...]  # a sample must carry these, finite
    auto: bool = False  # auto-segmentation
    start_speed: float = 0.05  # rad/s: faster is motion
    idle_timeout: float = 2.0  # s at rest that end an auto-started demo
    button: int = -1  # the record button's index; -1: none


class DemoStatus(NamedTuple):
    error: bool  # ERROR (the last write error), else IDLE or RECORDING
    code: str
    reason: str
    values: dict[str, str]


class DemoRecorder:
    """The segmentation state; thread-safe (the writer thread reports through WriterEvents).

    `clock` gives the node-clock time in ns (arrivals, the idle timeout)."""

    def __init__(self, settings: RecorderSettings, log: Log, clock: Callable[[], int]) -> None:
        if not settings.joint_names:
            raise ValueError("record_demo: joint_names is empty")
        self.settings = settings
        self._idle_ns = int(settings.idle_timeout * 1e9)
        self.log = log
        self.clock = clock
        self._lock = threading.Lock()
        self._segment: Segment | None = None
        self._reserved: set[int] = set()  # indices being written
        self._detector = MotionDetector(SPEED_WINDOW)
        self._last_motion_ns = 0
        self._last_valid_ns: int | None = None
        self._button_prev: bool | None = None
        self._armed = True  # auto: may start on motion (after any stop, only once at rest again)
        self._closed = False
        self.skipped = 0  # all skipped messages since start-up
        self.received = 0
        self.error = ""  # the last write error, until a demo starts again: the status says ERROR
        self._status_sent: tuple[str, str, int] | None = None  # (code, reason, monotonic ns)
        self.writer = DemoWriter(settings.output_dir, settings.bag_topic, log, self)

    @property
    def recording(self) -> str | None:
        """Name of the demo being recorded, or None."""
        seg = self._segment
        return seg.name if seg is not None else None

    @property
    def saved(self) -> list[SavedDemo]:
        return self.writer.saved

    # --- start and stop ---------------------------------------------------------------------------
    def start(self, trigger: str, pre_roll: list[Sample] | None = None) -> tuple[bool, str]:
        """Begin a demo (its bag opened before this returns): (started, what to reply)."""
        out = self.settings.output_dir
        with self._lock:
            if self._closed:
                return False, "shutting down"
            if self._segment is not None:
                return False, f"already recording {self._segment.name}"
            try:
                out.mkdir(parents=True, exist_ok=True)
            except OSError as err:
                self.log.error(f"cannot create {out}: {err}")
                return False, f"cannot create {out}: {err}"
            index = next_demo_index(out, self._reserved)
            self._reserved.add(index)
            now = self.clock()
            self._segment = seg = Segment(index, demo_name(index), trigger, started_ns=now)
            self.writer.open(seg)  # before any write of it
            for item in pre_roll or ():
                self._emit(seg, item)
            self._last_motion_ns = now
        if not seg.opened.wait(WRITER_WAIT):
            self.on_failed(seg, f"the writer did not open {seg.name} in {WRITER_WAIT:g} s")
        if seg.failed:
            with self._lock:
                self._reserved.discard(index)
                self._armed = False  # auto: try again after the next rest, not on every moving sample
            return False, f"cannot record {seg.name}: {seg.error}"
        text = f"recording {demo_name(index)} ({trigger})"
        self.log.info(text)
        return True, text

    def stop(self, reason: str, *, trim: bool = False) -> tuple[bool, str]:
        """End the demo; `trim` drops the rest held back. Returns once its bag is closed."""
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
                self.writer.discard(seg)
                text = (f"discarded {seg.name}: {seg.samples} sample(s), a demonstration needs at least 2 "
                        f"(is anything publishing {self.settings.topic}?)")
                self.log.warn(text)
                return False, text
            duration = (seg.last_t - seg.first_t) * 1e-9
            self.writer.close(seg, duration)
        self.log.info(f"stopped {seg.name} ({reason}): writing {seg.samples} samples, {duration:.1f} s")
        if not seg.done.wait(WRITER_WAIT):
            return False, f"stopped {seg.name} ({reason}): the writer did not finish it in {WRITER_WAIT:g} s"
        ok, outcome = seg.result
        return ok, f"stopped {seg.name} ({reason}): {outcome}"

    def close(self) -> None:
        """Save the demo being recorded and wait for every pending write (idempotent)."""
        if self._segment is not None:
            self.stop("shutdown", trim=self._segment.trigger == "motion")
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self.writer.stop()

    def _emit(self, seg: Segment, item: Sample) -> None:
        """Send one sample to the writer (under the lock)."""
        if seg.samples == 0:
            seg.first_t = item[2]
        seg.samples += 1
        seg.last_t = item[2]
        self.writer.write(seg, item)

    # --- WriterEvents: the writer thread's reports ------------------------------------------------
    def on_opened(self, seg: Segment) -> None:
        with self._lock:
            self.error = ""  # a bag opened: recording again (a later failure says so)

    def on_failed(self, seg: Segment, why: str) -> None:
        """End `seg` for good: ERROR in the status, the reason for the next reply and the log."""
        with self._lock:
            seg.failed, seg.error = True, why
            if self._segment is seg:
                self._segment = None
                self._armed = False
            self.error = why
        self.log.error(why)

    def on_done(self, seg: Segment) -> None:
        with self._lock:
            self._reserved.discard(seg.index)

    # --- inputs -----------------------------------------------------------------------------------
    def take_sample(self, names: Sequence[str], positions: Sequence[float], stamp_ns: int,
                    msg: Any) -> str | None:
        """A joint state (`stamp_ns` 0: unstamped, timed by its arrival); the warning when it is
        skipped."""
        now = self.clock()
        self.received += 1
        why = rejection(names, positions, self.settings.joint_names)
        if why is not None:
            with self._lock:
                self.skipped += 1
                if self._segment is not None:
                    self._segment.skipped += 1
            return f"skipping a {self.settings.topic} message: {why} ({self.skipped} skipped so far)"
        item: Sample = (now, msg, stamp_ns or now)
        self._last_valid_ns = now
        speed = self._speed(names, positions, item) if self.settings.auto else None
        moving = speed is not None and speed > self.settings.start_speed
        with self._lock:
            seg = self._segment
            if seg is not None:
                self._record(seg, item, speed, moving)
            if moving:
                self._last_motion_ns = now
            elif speed is not None:
                self._armed = True
            start = moving and seg is None and self._armed
        if start:
            # The pre-roll already holds this message: it is the demo's last sample so far.
            self.start("motion", self._detector.pre_roll())
        return None

    def _speed(self, names: Sequence[str], positions: Sequence[float], item: Sample) -> float | None:
        """The joint speed when a detector window closes, else None."""
        index = {n: i for i, n in enumerate(names)}
        q = np.array([positions[index[n]] for n in self.settings.joint_names])
        return self._detector.update(item[2] * 1e-9, q, item)

    def _record(self, seg: Segment, item: Sample, speed: float | None, moving: bool) -> None:
        """Add a sample to the demo (under the lock); an auto demo at rest holds it back."""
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

    def take_buttons(self, buttons: Sequence[int]) -> str | None:
        """A Joy's buttons: a press of the record button starts or stops a demo; the warning
        when the message has no such button."""
        b = self.settings.button
        if b >= len(buttons):
            return f"record_button {b} but the Joy message has {len(buttons)} buttons"
        pressed = bool(buttons[b])
        prev, self._button_prev = self._button_prev, pressed
        if prev is None or not pressed or prev:
            return None  # only press edges count; a button already held at start-up is no press
        if self._segment is None:
            self.start("button")
        else:
            self.stop("button")
        return None

    def tick(self, now_ns: int) -> str | None:
        """Every 0.05 s: commits, the idle timeout; the warning when samples stopped coming."""
        seg = self._segment
        if seg is None:
            return None
        self.writer.tick()  # the writer commits the bag if its commit is due
        if seg.trigger == "motion" and now_ns - self._last_motion_ns > self._idle_ns:
            self.stop(f"{self.settings.idle_timeout:g} s at rest", trim=True)
            return None
        last = max(self._last_valid_ns or 0, seg.started_ns)
        if now_ns - last > STALE_WARNING * 1e9:
            return (f"recording {seg.name} but no usable message on {self.settings.topic} "
                    f"for {STALE_WARNING:g} s")
        return None

    # --- status -----------------------------------------------------------------------------------
    def status(self) -> DemoStatus:
        """IDLE or RECORDING, or ERROR with the last write error until a demo starts again."""
        seg = self._segment
        if self.error:
            error, code, reason = True, "ERROR", self.error
        elif seg is not None:
            error, code, reason = False, "RECORDING", f"recording {seg.name} ({seg.trigger})"
        else:
            error, code, reason = False, "IDLE", f"{len(self.saved)} demo(s) saved"
        values = {"code": code, "recording": seg.name if seg is not None else "",
                  "saved": str(len(self.saved))}
        return DemoStatus(error, code, reason, values)

    def status_due(self, now_ns: int) -> DemoStatus | None:
        """The status to send at `now_ns` (a monotonic clock): at once on a change, else every
        STATUS_PERIOD."""
        status = self.status()
        sent = self._status_sent
        repeated = sent is not None and sent[:2] == (status.code, status.reason)
        if repeated and now_ns - sent[2] < STATUS_PERIOD * 1e9:
            return None
        self._status_sent = (status.code, status.reason, now_ns)
        return status
