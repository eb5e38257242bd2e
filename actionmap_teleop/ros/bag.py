"""Reading and writing rosbag2 bags without rosbag2, through the `rosbags` library.

Two layers:
- generic: `iter_messages` / `iter_raw` read any topic of a bag, `write_messages` writes
  a stream of (topic, msgtype, t_ns, message) to a new bag. A message is an rclpy message
  (converted by `from_rclpy`, so a recorder hands over what its subscription received),
  a `rosbags` typestore object (see `typestore()`, `make_stamp`) or CDR bytes as
  `iter_raw` gives them. `iter_raw`'s bytes also feed `rclpy.serialization.deserialize_message`.
  Do not pass `rclpy.serialization.serialize_message` output: with Fast DDS it carries
  trailing bytes that rosbags' strict reader rejects.
- streaming: `BagStream` writes one message at a time and commits the sqlite3 transaction
  at least every `commit_period` s, so a writer that dies (SIGKILL, OOM, power loss) leaves
  a bag holding everything up to its last commit. Such a bag has no metadata.yaml (that is
  written on close); `iter_messages` / `iter_raw` / `bag_topics` read it from its .db3 file
  (`unfinished_storage`), rolling back an interrupted transaction on a temporary copy;
  `reindex` writes such a bag's metadata.yaml, as `ros2 bag reindex` does.
  `BagStreamThread` runs a BagStream on a thread of its own: `write` only queues, so a ROS
  callback never waits for serialisation or a commit's fsync.
- Joy: `write_joy_bag` / `read_joy_bag` with plain (t_ns, axes, buttons) tuples.

Bags are rosbag2 version 9 (the Jazzy format) in sqlite3 storage, so `ros2 bag info/play`
read them (an unfinished one after `ros2 bag reindex`). `t_ns` is the bag's receive (log)
time in nanoseconds.
"""

from __future__ import annotations

import queue
import shutil
import sqlite3
import tempfile
import threading
import time
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager, suppress
from functools import cache
from pathlib import Path
from typing import Any, NamedTuple

from rosbags.interfaces import Nodetype
from rosbags.rosbag2 import Reader, Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

JOY_TYPE = "sensor_msgs/msg/Joy"
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
BAG_VERSION = 9  # rosbag2 format of Jazzy; rosbags requires it to be named
COMMIT_PERIOD = 0.25  # s: BagStream's default; a crash loses at most about this much


@cache
def typestore() -> Typestore:
    """The Jazzy message definitions (Joy and JointState are the same in Humble)."""
    return get_typestore(Stores.ROS2_JAZZY)


def make_stamp(t_ns: int) -> Any:
    """A builtin_interfaces/Time typestore object for `t_ns` nanoseconds."""
    Time = typestore().types["builtin_interfaces/msg/Time"]
    return Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def stamp_ns(stamp: Any) -> int:
    """Nanoseconds of a Time (typestore or rclpy object: both have sec and nanosec)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def rclpy_type_name(msg: Any) -> str:
    """'pkg/msg/Name' of an rclpy message object (its class lives in pkg.msg._name)."""
    cls = type(msg)
    pkg, kind = cls.__module__.split(".")[:2]
    return f"{pkg}/{kind}/{cls.__name__}"


def is_rclpy_message(msg: Any) -> bool:
    return hasattr(type(msg), "get_fields_and_field_types")


def from_rclpy(msg: Any, msgtype: str | None = None) -> Any:
    """The typestore object equal to rclpy message `msg`, field by field."""
    import numpy as np

    store = typestore()
    msgtype = msgtype or rclpy_type_name(msg)
    _, fields = store.fielddefs[msgtype]

    def convert(value: Any, nodetype: Nodetype, desc: Any) -> Any:
        if nodetype == Nodetype.NAME:
            return from_rclpy(value, desc)
        if nodetype == Nodetype.BASE:
            if isinstance(value, bytes) and desc[0] in ("byte", "char", "uint8"):
                return value[0]  # rclpy gives a byte field (DiagnosticStatus.level) as bytes
            return value  # str, bool, int, float: the same Python types on both sides
        (sub_type, sub_desc), _length = desc  # ARRAY or SEQUENCE
        if sub_type == Nodetype.BASE and sub_desc[0] != "string":
            dtype = {"bool": np.bool_, "char": np.uint8, "byte": np.uint8}.get(sub_desc[0], sub_desc[0])
            if sub_desc[0] == "byte":  # rclpy gives bytes objects for byte[]
                value = [v[0] if isinstance(v, bytes) else v for v in value]
            return np.asarray(value, dtype=dtype)
        return [convert(v, sub_type, sub_desc) for v in value]

    return store.types[msgtype](**{name: convert(getattr(msg, name), *spec) for name, spec in fields})


class BagMessage(NamedTuple):
    topic: str
    msgtype: str
    t_ns: int
    msg: Any  # typestore object (iter_messages) or CDR bytes (iter_raw)


def unfinished_storage(path: str | Path) -> list[Path]:
    """The .db3 files of a bag whose writer never closed it (no metadata.yaml), else [].

    A writer killed while recording (BagStream, or any rosbag2 sqlite3 recorder) leaves the
    database with everything committed so far, but no metadata.yaml.
    """
    path = Path(path)
    if not path.is_dir() or (path / "metadata.yaml").is_file():
        return []
    return sorted(path.glob("*.db3"))


@contextmanager
def _read_db(db: Path) -> Iterator[sqlite3.Connection]:
    """A read-only view of the committed content of `db`, without changing the bag.

    A hot journal (the writer died inside a transaction) or a WAL must be applied before the
    file is consistent; that needs write access, so it is done on a temporary copy.
    """
    sides = [db.with_name(db.name + suffix) for suffix in ("-journal", "-wal", "-shm")]
    if any(side.exists() for side in sides):
        with tempfile.TemporaryDirectory(prefix="bag_recovery_") as tmp:
            for file in (db, *sides):
                if file.exists():
                    shutil.copy2(file, Path(tmp) / file.name)
            conn = sqlite3.connect(Path(tmp) / db.name)
            try:
                yield conn
            finally:
                conn.close()
        return
    conn = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro&immutable=1", uri=True)
    try:
        yield conn
    finally:
        conn.close()


def _db_error(db: Path, err: Exception) -> ValueError:
    return ValueError(f"unfinished bag {db.parent}: cannot read {db.name}: {err}")


def bag_topics(path: str | Path) -> dict[str, str]:
    """Topic -> message type of every connection in the bag (finished or not)."""
    dbs = unfinished_storage(path)
    if dbs:
        topics: dict[str, str] = {}
        for db in dbs:
            try:
                with _read_db(db) as conn:
                    topics.update(conn.execute("SELECT name, type FROM topics ORDER BY id").fetchall())
            except sqlite3.Error as err:
                raise _db_error(db, err) from err
        return topics
    with Reader(Path(path)) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


def reindex(path: str | Path) -> bool:
    """Write the metadata.yaml of an unfinished bag from its .db3 files, as `ros2 bag reindex` does.

    A hot journal (the writer died inside a transaction) is rolled back in place first, so the
    files and the metadata agree; afterwards every rosbag2 reader (`ros2 bag info`, rosbags'
    Reader) opens the bag. False when there was nothing to do (a finished bag, no .db3).
    """
    import yaml

    path = Path(path)
    dbs = unfinished_storage(path)
    if not dbs:
        return False
    topics: dict[str, dict[str, Any]] = {}
    files, start, end = [], None, None
    for db in dbs:
        try:
            conn = sqlite3.connect(db)  # the first read of a hot journal's database rolls it back
            try:
                rows = conn.execute(
                    "SELECT t.name, t.type, t.serialization_format, t.offered_qos_profiles, "
                    "t.type_description_hash, COUNT(m.id), MIN(m.timestamp), MAX(m.timestamp) "
                    "FROM topics t LEFT JOIN messages m ON m.topic_id = t.id GROUP BY t.id ORDER BY t.id"
                ).fetchall()
            finally:
                conn.close()
        except sqlite3.Error as err:
            raise _db_error(db, err) from err
        counts = [r[5] for r in rows]
        lo = min((r[6] for r in rows if r[6] is not None), default=None)
        hi = max((r[7] for r in rows if r[7] is not None), default=None)
        for name, msgtype, fmt, qos, digest, count, _, _ in rows:
            entry = topics.setdefault(name, {"topic_metadata": {
                "name": name, "type": msgtype, "serialization_format": fmt,
                "offered_qos_profiles": yaml.safe_load(qos or "[]") or [],
                "type_description_hash": digest or ""}, "message_count": 0})
            entry["message_count"] += count
        start = lo if start is None else min(start, lo if lo is not None else start)
        end = hi if end is None else max(end, hi if hi is not None else end)
        files.append({"path": db.name, "starting_time": {"nanoseconds_since_epoch": lo or 0},
                      "duration": {"nanoseconds": (hi - lo) if lo is not None else 0},
                      "message_count": sum(counts)})
    info = {
        "version": BAG_VERSION, "storage_identifier": "sqlite3",
        "relative_file_paths": [db.name for db in dbs],
        "duration": {"nanoseconds": (end - start) if start is not None else 0},
        "starting_time": {"nanoseconds_since_epoch": start or 0},
        "message_count": sum(f["message_count"] for f in files),
        "topics_with_message_count": list(topics.values()),
        "compression_format": "", "compression_mode": "", "files": files,
        "custom_data": None, "ros_distro": "rosbags",
    }
    tmp = path / "metadata.yaml.tmp"
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=True))
    tmp.replace(path / "metadata.yaml")
    return True


def iter_raw(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Messages of `topics` (all if None) in log-time order, as CDR bytes."""
    wanted = None if topics is None else set(topics)
    dbs = unfinished_storage(path)
    if dbs:
        yield from _iter_unfinished(dbs, wanted)
        return
    with Reader(Path(path)) as reader:
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if not conns:  # rosbags reads every connection when given none: say so instead
            return
        for conn, t_ns, raw in reader.messages(connections=conns):
            yield BagMessage(conn.topic, conn.msgtype, int(t_ns), bytes(raw))


def _iter_unfinished(dbs: Sequence[Path], wanted: set[str] | None) -> Iterator[BagMessage]:
    """The committed messages of an unfinished bag's databases, in log-time order per file."""
    for db in dbs:
        try:
            with _read_db(db) as conn:
                topics = {tid: (name, msgtype) for tid, name, msgtype
                          in conn.execute("SELECT id, name, type FROM topics")}
                ids = [tid for tid, (name, _) in topics.items() if wanted is None or name in wanted]
                if not ids:
                    continue
                rows = conn.execute(
                    "SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN "
                    f"({','.join('?' * len(ids))}) ORDER BY timestamp, id", ids)
                for tid, t_ns, data in rows:
                    name, msgtype = topics[tid]
                    yield BagMessage(name, msgtype, int(t_ns), bytes(data))
        except sqlite3.Error as err:
            raise _db_error(db, err) from err


def iter_messages(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Messages of `topics` (all if None) in log-time order, deserialised to typestore objects."""
    store = typestore()
    for m in iter_raw(path, topics):
        yield m._replace(msg=store.deserialize_cdr(m.msg, m.msgtype))


def write_messages(
    path: str | Path, messages: Iterable[tuple[str, str, int, Any]], *, overwrite: bool = False
) -> int:
    """Write (topic, msgtype, t_ns, msg) items to a new bag directory; returns the count.

    `msg` is an rclpy message, a typestore object or CDR bytes (from `iter_raw`). rosbags
    refuses to write into an existing path; `overwrite=True` removes it first (only if it
    is a bag: has metadata.yaml).
    """
    path = Path(path)
    if overwrite and path.exists():
        if not (path / "metadata.yaml").is_file():
            raise FileExistsError(f"{path} exists and is not a rosbag2 bag; not removing it")
        shutil.rmtree(path)
    store = typestore()
    count = 0
    with Writer(path, version=BAG_VERSION) as writer:
        conns: dict[tuple[str, str], Any] = {}
        for topic, msgtype, t_ns, msg in messages:
            key = (topic, msgtype)
            if key not in conns:
                conns[key] = writer.add_connection(topic, msgtype, typestore=store)
            if isinstance(msg, bytes | bytearray | memoryview):
                data = msg
            else:
                data = store.serialize_cdr(
                    from_rclpy(msg, msgtype) if is_rclpy_message(msg) else msg, msgtype
                )
            writer.write(conns[key], int(t_ns), data)
            count += 1
    return count


class BagStream:
    """A bag written as the messages come: each one inserted at once, committed every
    `commit_period` s (at the latest on the first write or `commit_if_due` after that).

    A crash loses only what was not committed yet; `close` writes metadata.yaml and makes a
    complete rosbag2 bag. sqlite3 objects belong to the thread that made them: create, write
    and close a BagStream on one thread. The commit goes through the rosbags sqlite3 writer's
    connection (`Writer.storage.conn`): rosbags itself commits only on close.
    """

    def __init__(self, path: str | Path, commit_period: float = COMMIT_PERIOD) -> None:
        self.path = Path(path)
        self.commit_period = float(commit_period)
        self.count = 0  # messages written
        self.committed = 0  # of them, durable
        self._writer = Writer(self.path, version=BAG_VERSION)
        self._writer.open()
        conn = getattr(self._writer.storage, "conn", None)
        if not isinstance(conn, sqlite3.Connection):
            self.discard()
            raise RuntimeError("this rosbags version's sqlite3 writer has no connection to commit through")
        self._conn = conn
        self._conns: dict[tuple[str, str], Any] = {}
        self._last_commit = time.monotonic()

    def write(self, topic: str, msgtype: str, t_ns: int, msg: Any) -> None:
        """Append one message (rclpy message, typestore object or CDR bytes)."""
        key = (topic, msgtype)
        store = typestore()
        if key not in self._conns:
            self._conns[key] = self._writer.add_connection(topic, msgtype, typestore=store)
        if isinstance(msg, bytes | bytearray | memoryview):
            data = msg
        else:
            data = store.serialize_cdr(from_rclpy(msg, msgtype) if is_rclpy_message(msg) else msg, msgtype)
        self._writer.write(self._conns[key], int(t_ns), data)
        self.count += 1
        self.commit_if_due()

    def seconds_to_commit(self) -> float | None:
        """When the next commit is due (0: now), or None when nothing waits for one."""
        if self.count == self.committed:
            return None
        return max(0.0, self._last_commit + self.commit_period - time.monotonic())

    def commit_if_due(self) -> None:
        # The first message commits at once: the bag holds its topic from the start.
        if self.count > self.committed and (self.committed == 0 or self.seconds_to_commit() == 0.0):
            self.commit()

    def commit(self) -> None:
        self._conn.commit()  # sqlite3 default synchronous=FULL: on disk when this returns
        self.committed = self.count
        self._last_commit = time.monotonic()

    def close(self) -> int:
        """Finish the bag (commit, metadata.yaml); returns the message count."""
        self._writer.close()
        self.committed = self.count
        return self.count

    def abandon(self) -> None:
        """Stop a bag that cannot be written on (disk full, read-only): roll back what was not
        committed and close it, keeping the committed messages (an unfinished bag: no
        metadata.yaml, which data.joint_bags reads). Never raises: the disk already failed."""
        with suppress(Exception):  # a connection the failure left closed is closed
            self._writer.abort()

    def discard(self) -> None:
        """Drop the bag: roll back, close and remove its directory."""
        try:
            self._writer.abort()
        finally:
            shutil.rmtree(self.path, ignore_errors=True)


class BagStreamThread:
    """A BagStream written by a thread of its own: `write` queues (never blocks), the thread
    serialises, writes and commits (at least every `commit_period` s while messages wait);
    `close` drains the queue and finishes the bag. A writer that dies keeps what was committed.

    Messages are written as they are: an rclpy message must not be changed after `write`.
    A write error stops the writing (`error` says why); what was committed stays.
    """

    def __init__(self, path: str | Path, commit_period: float = COMMIT_PERIOD) -> None:
        self.path = Path(path)
        self.commit_period = float(commit_period)
        self.count = 0  # messages written to the bag
        self.queued = 0
        self.error: BaseException | None = None
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._opened = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name=f"bag:{self.path.name}", daemon=True)
        self._thread.start()
        self._opened.wait()
        if self.error is not None:
            raise self.error

    def write(self, topic: str, msgtype: str, t_ns: int, msg: Any) -> None:
        if not self._closed:
            self.queued += 1
            self._queue.put((topic, msgtype, t_ns, msg))

    def _run(self) -> None:
        try:
            stream = BagStream(self.path, self.commit_period)
        except BaseException as err:  # noqa: BLE001 - handed to the caller of __init__
            self.error = err
            self._opened.set()
            return
        self._opened.set()
        while True:
            try:
                item = self._queue.get(timeout=self.commit_period / 2)
            except queue.Empty:
                if self.error is None:
                    stream.commit_if_due()
                continue
            if item is None:
                break
            if self.error is not None:
                continue
            try:
                stream.write(*item)
                self.count = stream.count
            except Exception as err:  # noqa: BLE001 - keep what is committed, say why
                self.error = err
        try:
            self.count = stream.close()
        except Exception as err:  # noqa: BLE001
            self.error = self.error or err

    def close(self, timeout: float | None = 30.0) -> int:
        """Write what is queued, finish the bag (metadata.yaml); the message count (idempotent)."""
        if not self._closed:
            self._closed = True
            self._queue.put(None)
        self._thread.join(timeout)
        return self.count


# --- Joy --------------------------------------------------------------------------------


class JoySample(NamedTuple):
    t_ns: int  # log time
    axes: list[float]
    buttons: list[int]
    header_stamp: int  # ns


def joy_message(t_ns: int, axes: Sequence[float], buttons: Sequence[int], frame_id: str = "joy") -> Any:
    """A sensor_msgs/Joy typestore object."""
    import numpy as np

    types = typestore().types
    header = types["std_msgs/msg/Header"](stamp=make_stamp(t_ns), frame_id=frame_id)
    return types[JOY_TYPE](
        header=header,
        axes=np.asarray(axes, dtype=np.float32),
        buttons=np.asarray(buttons, dtype=np.int32),
    )


def write_joy_bag(
    path: str | Path,
    samples: Iterable[tuple[int, Sequence[float], Sequence[int]]],
    topic: str = "/joy",
    *,
    frame_id: str = "joy",
    overwrite: bool = False,
) -> int:
    """Write (t_ns, axes, buttons) samples as sensor_msgs/Joy; header stamp = t_ns."""
    return write_messages(
        path,
        ((topic, JOY_TYPE, t, joy_message(t, axes, buttons, frame_id)) for t, axes, buttons in samples),
        overwrite=overwrite,
    )


def read_joy_bag(path: str | Path, topic: str = "/joy") -> list[JoySample]:
    """All Joy messages on `topic`; raises ValueError if the topic is missing or not Joy."""
    topics = bag_topics(path)
    if topic not in topics:
        raise ValueError(f"bag {path} has no topic {topic} (topics: {', '.join(sorted(topics)) or 'none'})")
    if topics[topic] != JOY_TYPE:
        raise ValueError(f"topic {topic} in {path} is {topics[topic]}, not {JOY_TYPE}")
    return [
        JoySample(
            m.t_ns,
            [float(a) for a in m.msg.axes],
            [int(b) for b in m.msg.buttons],
            stamp_ns(m.msg.header.stamp),
        )
        for m in iter_messages(path, [topic])
    ]
