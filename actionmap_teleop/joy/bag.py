"""Reading and writing rosbag2 bags without rosbag2, through the `rosbags` library.

Two layers:
- generic: `iter_messages` / `iter_raw` read any topic of a bag, `write_messages` writes
  a stream of (topic, msgtype, t_ns, message) to a new bag. A message is an rclpy message
  (converted by `from_rclpy`, so a recorder hands over what its subscription received),
  a `rosbags` typestore object (see `typestore()`, `make_stamp`) or CDR bytes as
  `iter_raw` gives them. `iter_raw`'s bytes also feed `rclpy.serialization.deserialize_message`.
  Do not pass `rclpy.serialization.serialize_message` output: with Fast DDS it carries
  trailing bytes that rosbags' strict reader rejects.
- Joy: `write_joy_bag` / `read_joy_bag` with plain (t_ns, axes, buttons) tuples.

Bags are rosbag2 version 9 (the Jazzy format) in sqlite3 storage, so `ros2 bag info/play`
read them. `t_ns` is the bag's receive (log) time in nanoseconds.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable, Iterator, Sequence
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


def bag_topics(path: str | Path) -> dict[str, str]:
    """Topic -> message type of every connection in the bag."""
    with Reader(Path(path)) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


def iter_raw(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Messages of `topics` (all if None) in log-time order, as CDR bytes."""
    wanted = None if topics is None else set(topics)
    with Reader(Path(path)) as reader:
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if not conns:  # rosbags reads every connection when given none: say so instead
            return
        for conn, t_ns, raw in reader.messages(connections=conns):
            yield BagMessage(conn.topic, conn.msgtype, int(t_ns), bytes(raw))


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
