"""The disk side of record_demo, without ROS: one writer thread for the demonstration bags.

Each demonstration (a `Segment`) is its own rosbag2 bag, written through a queue by one
thread (ros.bag.BagStream), so the recorder's callbacks never wait for the disk: "open",
"write" (one sample), "tick" (commit what is due), "discard" or "close" (metadata.yaml;
`saved` gets it). A bag's sqlite3 transaction is committed every COMMIT_PERIOD while messages
come and on the ticks in between, so a process that dies keeps everything up to the last
commit. A write, commit or close that fails ends that demo with what was committed (the bag is
left unfinished, which data.joint_bags reads) and is reported once, through
`WriterEvents.on_failed`; the thread survives any error. data.demo_recorder decides what goes
into the queue.
"""

from __future__ import annotations

import queue
import shutil
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from actionmap_teleop.ros.bag import JOINT_STATE_TYPE, BagStream

COMMIT_PERIOD = 0.25  # s between commits of the bag being recorded: what a crash can lose

Sample = tuple[int, Any, int]  # (arrival ns on the node clock, the JointState as received, sample ns)


class Log(Protocol):
    """The logger the recorder and its writer report to (a node's get_logger())."""

    def info(self, message: str) -> Any: ...
    def warn(self, message: str) -> Any: ...
    def error(self, message: str) -> Any: ...


@dataclass(frozen=True)
class SavedDemo:
    name: str
    path: Path
    samples: int
    duration: float  # s, first to last sample (header stamps, else arrival)
    skipped: int  # messages skipped while it was recorded


@dataclass
class Segment:
    """One demonstration: the recorder's bookkeeping, and the writer's outcome."""

    index: int
    name: str
    trigger: str  # "start service", "button", "motion"
    samples: int = 0  # sent to the writer
    first_t: int = 0  # sample time (ns) of the first and the last of them
    last_t: int = 0
    skipped: int = 0
    held: list[Sample] | None = None  # auto: samples since a rest began
    started_ns: int = 0  # node clock
    failed: bool = field(default=False, compare=False)  # writer thread: the bag could not be written
    error: str = ""  # why, for the service reply and ~/status
    opened: threading.Event = field(default_factory=threading.Event, compare=False)  # writer: open tried
    done: threading.Event = field(default_factory=threading.Event, compare=False)  # writer: closed
    result: tuple[bool, str] = (False, "")  # the close's outcome, once done


class WriterEvents(Protocol):
    """What the writer thread tells the recorder."""

    def on_opened(self, seg: Segment) -> None: ...  # its bag exists: recording works again
    def on_failed(self, seg: Segment, why: str) -> None: ...  # the demo ended for good
    def on_done(self, seg: Segment) -> None: ...  # closed or discarded: its index is free


class DemoWriter:
    """Open, write, commit and close the segments' bags in queue order, on one thread."""

    def __init__(self, output_dir: Path, bag_topic: str, log: Log, events: WriterEvents) -> None:
        self.output_dir = output_dir
        self.bag_topic = bag_topic  # the topic name inside the bag
        self.log = log
        self.events = events
        self.saved: list[SavedDemo] = []  # appended once a bag is complete
        self._queue: queue.SimpleQueue = queue.SimpleQueue()  # to the thread, in order
        self._thread = threading.Thread(target=self._loop, name="record_demo_writer", daemon=True)
        self._thread.start()

    # --- the recorder's side (any thread) -------------------------------------------------------
    def open(self, seg: Segment) -> None:
        self._queue.put(("open", seg))

    def write(self, seg: Segment, sample: Sample) -> None:
        self._queue.put(("write", seg, sample))

    def tick(self) -> None:
        """Commit the open bags whose commit is due (the recorder ticks every 0.05 s)."""
        self._queue.put(("tick",))

    def discard(self, seg: Segment) -> None:
        self._queue.put(("discard", seg))

    def close(self, seg: Segment, duration: float) -> None:
        self._queue.put(("close", seg, duration))

    def stop(self) -> None:
        """Finish every pending operation, then end the thread."""
        self._queue.put(None)
        self._thread.join()

    # --- the writer thread -----------------------------------------------------------------------
    def _loop(self) -> None:
        """Nothing ends the loop but the None of stop(); a write or commit that fails ends that
        demo (`_failed`)."""
        streams: dict[str, tuple[Segment, BagStream]] = {}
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
                self.log.error(f"record_demo writer: {op[0]}: {err!r}")

    def _handle(self, op: tuple, streams: dict[str, tuple[Segment, BagStream]]) -> None:
        kind, seg = op[0], op[1]
        if kind == "open":
            try:
                stream = self._open_stream(seg)
                if stream is not None:
                    streams[seg.name] = (seg, stream)
                    self.events.on_opened(seg)
            finally:
                seg.opened.set()
            return
        if kind == "write":
            entry = streams.get(seg.name)
            if entry is not None and not seg.failed:
                t_ns, msg, _ = op[2]
                stream = entry[1]
                self._disk(seg, stream, streams, stream.write, self.bag_topic, JOINT_STATE_TYPE, t_ns, msg)
            return
        entry = streams.pop(seg.name, None)
        try:
            if kind == "discard":
                if entry is not None:
                    entry[1].discard()
                return
            seg.result = self._finish(seg, entry[1] if entry else None, op[2])
        finally:
            self.events.on_done(seg)
            seg.done.set()

    def _disk(self, seg: Segment, stream: BagStream, streams: dict, action: Callable[..., Any],
              *args: Any) -> None:
        """Run a write or commit of `seg`'s bag; one that fails ends the demo with what was committed."""
        try:
            action(*args)
        except Exception as err:  # noqa: BLE001 - sqlite3/OSError: disk full, read-only, gone
            streams.pop(seg.name, None)
            stream.abandon()
            self._failed(seg, stream, f"{err}")

    def _open_stream(self, seg: Segment) -> BagStream | None:
        path = self.output_dir / seg.name
        try:
            return BagStream(path, COMMIT_PERIOD)
        except Exception as err:  # noqa: BLE001 - a failed open must be reported, not kill the thread
            shutil.rmtree(path, ignore_errors=True)  # nothing was committed to it
            self._failed(seg, None, f"cannot create a bag in {path}: {err}")
            return None

    def _failed(self, seg: Segment, stream: BagStream | None, why: str) -> None:
        if stream is not None:
            why = (f"writing {seg.name} failed: {why}; the demo ended with its {stream.committed} committed "
                   f"sample(s), kept in {stream.path} (an unfinished bag: train's bags: source reads it)")
        self.events.on_failed(seg, why)

    def _finish(self, seg: Segment, stream: BagStream | None, duration: float) -> tuple[bool, str]:
        """Close `seg`'s bag: (saved, what to reply)."""
        if stream is None or seg.failed:
            return False, seg.error or f"{seg.name} has no bag"
        try:
            samples = stream.close()
        except Exception as err:  # noqa: BLE001 - a failed write must be reported, not kill the thread
            stream.abandon()
            self._failed(seg, stream, f"closing it: {err}")
            return False, seg.error
        skipped = f", {seg.skipped} message(s) skipped" if seg.skipped else ""
        self.saved.append(SavedDemo(seg.name, stream.path, samples, duration, seg.skipped))
        text = f"saved {seg.name}: {samples} samples, {duration:.1f} s{skipped} -> {stream.path}"
        self.log.info(text)
        return True, text
