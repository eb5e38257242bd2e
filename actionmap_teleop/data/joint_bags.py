"""Joint-state demonstrations from rosbag2 bags (what `record_demo` writes, or any recorder).

A bag holds sensor_msgs/JointState on one topic; one bag is one demonstration. Loading
picks the wanted joints by name (any order, extra joints ignored), times each sample by
its header stamp (the robot's own clock, free of transport jitter) or, when the stamp is
zero, by the bag's receive time, drops unusable samples (NaN/Inf, a joint missing from
that message, name/position length mismatch) and resamples to one fixed period by
linear interpolation, because training and preprocessing assume a uniform period.

A bag is a directory with a `metadata.yaml`, or an unfinished one: a directory with the
.db3 file of a writer that died before closing it (`record_demo` killed mid-recording).
An unfinished bag is read from its database, everything committed before the writer
stopped, with a warning that says how many messages were recovered. `find_bags` accepts
bags, directories of bags (`record_demo`'s `output_dir` with demo_000, demo_001, ...) or a
list of either.

The recording side's ROS-free pieces live here too: demo directory naming
(`next_demo_index`, `demo_name`) and the motion detector of auto-segmentation.
"""

from __future__ import annotations

import logging
import math
import re
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from actionmap_teleop.data.demos import Demonstrations
from actionmap_teleop.robot.profile import default_profile
from actionmap_teleop.ros.bag import (
    JOINT_STATE_TYPE,
    bag_topics,
    iter_messages,
    stamp_ns,
    unfinished_storage,
)

log = logging.getLogger(__name__)

DEFAULT_TOPIC = "/joint_states"
DEFAULT_PERIOD = 0.01  # s; the sim's and a typical joint_state_broadcaster's 100 Hz


DEMO_PREFIX = "demo_"
_DEMO_RE = re.compile(r"^demo_(\d+)$")


def is_bag(path: str | Path) -> bool:
    """A finished bag (metadata.yaml) or an unfinished one (a .db3 file, no metadata.yaml)."""
    return (Path(path) / "metadata.yaml").is_file() or bool(unfinished_storage(path))


def _natural_key(path: Path) -> list:
    """demo_999 before demo_1000: compare digit runs as numbers."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


def demo_name(index: int) -> str:
    return f"{DEMO_PREFIX}{index:03d}"


def next_demo_index(output_dir: str | Path, reserved: Iterable[int] = ()) -> int:
    """One past the highest demo_NNN already in `output_dir` (bag or not: a half-written
    one is never overwritten) or in `reserved`; 0 for an empty or missing directory."""
    out = Path(output_dir)
    taken = list(reserved)
    if out.is_dir():
        taken += [int(m.group(1)) for p in out.iterdir() if (m := _DEMO_RE.match(p.name))]
    return max(taken, default=-1) + 1


def find_bags(paths_or_dir: str | Path | Iterable[str | Path]) -> list[Path]:
    """The bag directories named: a bag itself, or the bags directly inside a directory
    (sorted by name, so demo_000, demo_001, ... keep their order). Raises
    FileNotFoundError for a path that does not exist or when no bag is found."""
    items = [paths_or_dir] if isinstance(paths_or_dir, str | Path) else list(paths_or_dir)
    bags: list[Path] = []
    for item in items:
        path = Path(item).expanduser()
        if not path.exists():
            raise FileNotFoundError(f"joint-state bags: {path} does not exist")
        if is_bag(path):
            bags.append(path)
        elif path.is_dir():
            bags.extend(sorted((p for p in path.iterdir() if p.is_dir() and is_bag(p)), key=_natural_key))
        else:
            raise FileNotFoundError(f"joint-state bags: {path} is neither a bag nor a directory of bags")
    if not bags:
        named = ", ".join(str(Path(i)) for i in items) or "(nothing)"
        raise FileNotFoundError(
            f"joint-state bags: no rosbag2 bag (a directory with metadata.yaml or a .db3 file) "
            f"found in {named}"
        )
    return bags


@dataclass(frozen=True)
class JointStateTrack:
    """One bag's usable samples as recorded: times (s, from the first sample) and positions."""

    path: Path
    times: np.ndarray  # (T,) strictly increasing, times[0] == 0
    positions: np.ndarray  # (T, d) in joint_names order
    joint_names: tuple[str, ...]
    skipped: int  # messages dropped: NaN/Inf, missing joint, length mismatch, repeated time

    @property
    def duration(self) -> float:
        return float(self.times[-1])


def read_joint_state_bag(
    path: str | Path, joint_names: Sequence[str] | None = None, topic: str = DEFAULT_TOPIC
) -> JointStateTrack:
    """The usable JointState samples of one bag, in time order (not resampled)."""
    path = Path(path)
    names = tuple(default_profile().arm_joints if joint_names is None else joint_names)  # None: the Panda's
    if not names:
        raise ValueError("joint-state bags: joint_names is empty")
    topics = bag_topics(path)
    if topic not in topics:
        raise ValueError(
            f"bag {path} has no topic {topic} (topics: {', '.join(sorted(topics)) or 'none'})"
        )
    if topics[topic] != JOINT_STATE_TYPE:
        raise ValueError(f"topic {topic} in bag {path} is {topics[topic]}, not {JOINT_STATE_TYPE}")

    seen: set[str] = set()
    stamped: list[tuple[int, np.ndarray]] = []
    skipped = 0
    total = 0
    for m in iter_messages(path, [topic]):
        total += 1
        msg_names = list(m.msg.name)
        seen.update(msg_names)
        position = np.asarray(m.msg.position, dtype=np.float64)
        index = {n: i for i, n in enumerate(msg_names)}
        if len(position) != len(msg_names) or any(n not in index for n in names):
            skipped += 1
            continue
        q = position[[index[n] for n in names]]
        if not np.all(np.isfinite(q)):
            skipped += 1
            continue
        t_ns = stamp_ns(m.msg.header.stamp) or m.t_ns  # a zero stamp means "not stamped"
        stamped.append((t_ns, q))

    if unfinished_storage(path):
        log.warning(
            f"bag {path} is unfinished (no metadata.yaml: its writer stopped without closing it): "
            f"recovered {total} {topic} message(s) committed before it stopped"
        )
    never = [n for n in names if n not in seen]
    if never:
        raise ValueError(
            f"bag {path}: joint(s) {', '.join(never)} appear in no {topic} message "
            f"(joints in the bag: {', '.join(sorted(seen)) or 'none'})"
        )
    # Stamps can arrive out of order (several publishers); a repeated stamp is a duplicate.
    stamped.sort(key=lambda s: s[0])
    t_list: list[int] = []
    q_list: list[np.ndarray] = []
    for t_ns, q in stamped:
        if t_list and t_ns == t_list[-1]:
            skipped += 1
            continue
        t_list.append(t_ns)
        q_list.append(q)
    if len(t_list) < 2:
        raise ValueError(
            f"bag {path}: {len(t_list)} usable {topic} sample(s) of {total} message(s); "
            "a demonstration needs at least 2"
        )
    t = np.asarray(t_list, dtype=np.int64)
    times = (t - t[0]).astype(np.float64) * 1e-9  # subtract in integers: ns since 1970 lose bits as floats
    return JointStateTrack(path, times, np.stack(q_list), names, skipped)


def resample(times: np.ndarray, positions: np.ndarray, sample_period: float) -> np.ndarray:
    """Positions at 0, p, 2p, ... <= times[-1] by linear interpolation, per joint."""
    period = float(sample_period)
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"sample_period must be a positive number of seconds, got {sample_period!r}")
    # The small tolerance keeps the last grid point when the duration is an exact multiple.
    n = int(math.floor(float(times[-1]) / period + 1e-9)) + 1
    grid = np.arange(n) * period
    return np.stack([np.interp(grid, times, positions[:, j]) for j in range(positions.shape[1])], axis=1)


def load_joint_state_bags(
    paths_or_dir: str | Path | Iterable[str | Path],
    joint_names: Sequence[str] | None = None,
    sample_period: float = DEFAULT_PERIOD,
    topic: str = DEFAULT_TOPIC,
) -> Demonstrations:
    """One trajectory per bag, (T_i, len(joint_names)), resampled to `sample_period`.

    Refuses (FileNotFoundError / ValueError naming the bag) when no bag is found, a bag
    lacks the topic, has fewer than 2 usable samples, or never carries one of the joints.
    The fingerprint covers the resampled arrays and the settings, not the paths.
    """
    bags = find_bags(paths_or_dir)
    names = tuple(default_profile().arm_joints if joint_names is None else joint_names)  # None: the Panda's
    tracks = [read_joint_state_bag(b, names, topic) for b in bags]
    trajectories = [resample(tr.times, tr.positions, sample_period) for tr in tracks]
    source = f"joint_state_bags:{bags[0].parent if len(bags) > 1 else bags[0]}"
    settings = {"loader": "joint_state_bags", "topic": topic, "interpolation": "linear"}
    return Demonstrations.from_arrays(
        trajectories, sample_period, joint_names=names, source=source, settings=settings
    )


class MotionDetector:
    """Joint speed for auto-segmentation: the largest |dq|/dt over windows of >= `window` s.

    Differencing consecutive samples of a 1 kHz robot would mostly measure encoder noise;
    a window of a few tens of milliseconds gives a steady estimate at any stream rate.
    `update` returns the speed (rad/s) when a window closes, else None. `recent` keeps the
    samples of about the last two windows: the pre-roll that shows the pose before motion.
    """

    def __init__(self, window: float = 0.05) -> None:
        self.window = float(window)
        self._anchor: tuple[float, np.ndarray] | None = None
        self.recent: deque = deque()

    def reset(self) -> None:
        self._anchor = None
        self.recent.clear()

    def update(self, t: float, q: np.ndarray, item=None) -> float | None:
        """Feed sample (time s, positions); `item` is kept in `recent` (default: (t, q))."""
        self.recent.append((t, item if item is not None else (t, q)))
        while self.recent and self.recent[0][0] < t - 2 * self.window:
            self.recent.popleft()
        if self._anchor is None or t < self._anchor[0]:  # first sample, or the clock jumped back
            self._anchor = (t, q)
            return None
        t0, q0 = self._anchor
        if t - t0 < self.window:
            return None
        self._anchor = (t, q)
        return float(np.max(np.abs(q - q0)) / (t - t0))

    def pre_roll(self) -> list:
        return [item for _, item in self.recent]
