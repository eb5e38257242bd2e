"""Where training data come from: a small URI-like `--data` syntax, parsed and loaded.

    robotasks9:<dir>/<task>        RoboTasks9 task in Panda joint space (poses -> IK, cached)
    robotasks9-pose:<dir>/<task>   the same task in pose space (experiments only: a pose-space
                                   map cannot drive the robot, so `train` refuses it)
    bags:<path>                    rosbag2 JointState bags: one bag, or a folder of bags such as
                                   record_demo's output (topic /joint_states, resampled to 100 Hz)
    scripted-cup[:N[:seed]]        N scripted cup-task demos (default 20, seed 0), made here
    npz:<file.npz>                 joint trajectories in a NumPy .npz: one (T_i, n) array per
                                   demo (in name order) and a scalar `sample_period` (s)

The data are of one arm, `robot` (a robot profile's name or file, robot/profile.py; default
the Panda): its arm joints name the columns of bags and .npz files, and the scripted demos
are made for it (data/scripted_demos.py). RoboTasks9 is Panda data: on another arm its
reachable demos, retargeted by IK (data/robotasks9_retarget.py).

An .npz is a zip archive: before anything is decompressed, `check_npz_sizes` reads its
directory (each member's declared uncompressed size) and each array's header (shape and
dtype) and refuses an archive that would take more than MAX_NPZ_BYTES, so a small file
that inflates to gigabytes is refused in milliseconds with bounded memory.

Every loader returns a data.demos.Demonstrations, which already refuses empty data sets,
NaN/Inf values and inconsistent joint counts with a message naming the culprit. Errors
are raised as DataError (a ValueError) prefixed with the source text, so the CLI can
print them as they are.
"""

from __future__ import annotations

import logging
import math
import re
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..data.demos import Demonstrations
from ..robot.profile import RobotProfile, load_profile

MAX_NPZ_BYTES = 1 << 30  # 1 GiB uncompressed in all: far beyond any demonstration set (MBs)

SCHEMES = ("robotasks9", "robotasks9-pose", "bags", "scripted-cup", "npz")
SYNTAX = """\
data sources (--data):
  robotasks9:<dir>/<task>       RoboTasks9 task in Panda joint space (poses -> IK, cached),
                                e.g. robotasks9:/data/robotasks9/pouring; on another --robot,
                                its demos that arm reaches, retargeted by IK
  robotasks9-pose:<dir>/<task>  pose space (Python API only: such maps cannot drive the robot)
  bags:<path>                   a rosbag2 JointState bag or a folder of them (record_demo's
                                output), topic /joint_states, resampled to 100 Hz
  scripted-cup[:N[:seed]]       N scripted cup-task demos in our scene (default 20, seed 0),
                                made for --robot's arm
  npz:<file.npz>                one (T_i, n) joint array per demo (n: --robot's arm joints, 7 for
                                the Panda) plus a scalar sample_period (s)"""


class DataError(ValueError):
    """Training data that cannot be used; the message says which source and why."""


@dataclass(frozen=True)
class DataSource:
    text: str  # as given
    scheme: str
    path: Path | None = None  # dir (robotasks9), bag(s), or .npz file
    task: str | None = None
    n_demos: int = 20
    seed: int = 0

    @property
    def joint_space(self) -> bool:
        return self.scheme != "robotasks9-pose"

    @property
    def ema_source(self) -> str:
        """Its data.preprocess.SOURCE_EMA key: both RoboTasks9 spaces are the published samples."""
        return "robotasks9" if self.scheme.startswith("robotasks9") else self.scheme


def parse_source(text: str) -> DataSource:
    """The DataSource a --data string names; DataError with the syntax when it names none."""
    text = (text or "").strip()
    scheme, sep, rest = text.partition(":")
    if scheme == "scripted-cup":
        m = re.fullmatch(r"(\d+)(?::(\d+))?", rest) if sep else None
        if sep and m is None:
            raise DataError(f"--data {text!r}: expected scripted-cup[:N[:seed]] with whole numbers\n{SYNTAX}")
        n, seed = (int(m.group(1)), int(m.group(2) or 0)) if m else (20, 0)
        if n < 1:
            raise DataError(f"--data {text!r}: need at least one demo")
        return DataSource(text, scheme, n_demos=n, seed=seed)
    if scheme not in SCHEMES or not sep or not rest:
        raise DataError(f"--data {text!r}: unknown data source\n{SYNTAX}")
    path = Path(rest).expanduser()
    if scheme in ("robotasks9", "robotasks9-pose"):
        task = path.name[:-4] if path.name.endswith(".npy") else path.name
        if not task or str(path.parent) in ("", "."):
            raise DataError(
                f"--data {text!r}: expected {scheme}:<dir>/<task>, e.g. {scheme}:/data/robotasks9/pouring")
        return DataSource(text, scheme, path=path.parent, task=task)
    return DataSource(text, scheme, path=path)


_CACHE: dict[str, Demonstrations] = {}


def load_source(source: DataSource | str, robot: RobotProfile | str = "panda") -> Demonstrations:
    """Load the demonstrations of `robot`'s arm (memoised per process: the scripted demos take
    seconds to make)."""
    src = parse_source(source) if isinstance(source, str) else source
    try:
        profile = robot if isinstance(robot, RobotProfile) else load_profile(robot)
    except (ValueError, FileNotFoundError, OSError) as err:
        raise DataError(f"--data {src.text!r}: --robot {robot}: {err}") from err
    key = f"{profile.name}:{profile.chain_hash()}|{src.scheme}|{src.path}|{src.task}|{src.n_demos}|{src.seed}"
    if key not in _CACHE:
        try:
            _CACHE[key] = _load(src, profile)
        except DataError:
            raise
        except (ValueError, FileNotFoundError, OSError, RuntimeError) as err:
            raise DataError(f"--data {src.text!r}: {err}") from err
    return _CACHE[key]


def _load(src: DataSource, profile: RobotProfile) -> Demonstrations:
    if src.scheme == "robotasks9-pose" and profile.name != "panda":
        raise DataError(f"--data {src.text!r}: RoboTasks9's pose space is the Panda's; --robot "
                        f"{profile.name} takes robotasks9:<dir>/<task> (retargeted to it by IK)")
    if src.scheme == "robotasks9" and profile.name != "panda":
        from ..data.robotasks9_retarget import reachable_demonstrations

        return reachable_demonstrations(src.path, src.task, profile)  # the reachable demos, counted
    if src.scheme == "robotasks9":
        from ..data.robotasks9 import load_joints

        return load_joints(src.path, src.task).demonstrations
    if src.scheme == "robotasks9-pose":
        from ..data.robotasks9 import load_poses, zscore_poses

        return zscore_poses(load_poses(src.path, src.task))[0]
    if src.scheme == "bags":
        from ..data.joint_bags import load_joint_state_bags

        return load_joint_state_bags(src.path, joint_names=profile.arm_joints)
    if src.scheme == "scripted-cup":
        from ..data.scripted_demos import scripted_cup_demos

        return scripted_cup_demos(src.n_demos, src.seed, profile=profile)  # the Panda's as before profiles
    return _load_npz(src.path, profile.arm_joints)


def _load_npz(path: Path, joints: tuple[str, ...]) -> Demonstrations:
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist" if not path.exists() else f"{path} is not a file")
    check_npz_sizes(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as err:  # noqa: BLE001 - a truncated or foreign file: say so
        raise ValueError(f"cannot read {path} as .npz: {err}") from err
    period = arrays.pop("sample_period", None)
    if period is None or np.ndim(period) != 0:
        raise ValueError(f"{path} has no scalar 'sample_period' (seconds between samples)")
    names = sorted(arrays, key=_natural)
    trajectories = [arrays[k] for k in names]
    if not trajectories:
        raise ValueError(f"{path}: the data set is empty (no trajectories)")
    demos = Demonstrations.from_arrays(trajectories, float(period), source=f"npz:{path}")
    if demos.dim != len(joints):
        raise ValueError(f"{path}: trajectories have {demos.dim} columns; joint-space data need "
                         f"{len(joints)} ({', '.join(joints)})")
    return Demonstrations(demos.trajectories, demos.sample_period, joints, demos.source,
                          demos.fingerprint)


def _natural(name: str) -> list:
    """demo_10 after demo_9: digit runs compare as numbers (the .npz members' demo order)."""
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def demo_names(src: DataSource) -> list[str] | None:
    """What the user calls each demo of `src` (npz members, bag folders), in load order."""
    try:
        if src.scheme == "npz":
            with zipfile.ZipFile(src.path) as zf:
                members = [n.removesuffix(".npy") for n in zf.namelist()]
            return sorted((m for m in members if m != "sample_period"), key=_natural)
        if src.scheme == "bags":
            from ..data.joint_bags import find_bags

            return [b.name for b in find_bags(src.path)]
    except (OSError, ValueError, zipfile.BadZipFile):
        pass  # loaded already, so this is only a label
    return None


def check_plausible(demos: Demonstrations, src: DataSource | None, profile: RobotProfile, label: str, *,
                    stride: int, allow: bool, log: Callable[[str], None] | None = None) -> None:
    """DataError with the first reason the joint-space `demos` cannot be radians of `profile`'s arm
    at their period (data.plausibility); with `allow` (--allow-out-of-limits) log every reason."""
    from ..data.plausibility import implausibilities

    problems = implausibilities(demos, profile.joint_limits(), stride=stride,
                                names=demo_names(src) if src is not None else None,
                                velocity=src is None or not src.scheme.startswith("robotasks9"))
    if problems and not allow:
        raise DataError(f"--data {label!r}: {problems[0]} (--allow-out-of-limits trains on it anyway)")
    for problem in problems:
        (log or logging.getLogger(__name__).warning)(
            f"--allow-out-of-limits: TRAINING ON IMPLAUSIBLE DATA: --data {label!r}: {problem}")


def check_npz_sizes(path: Path, limit: int = MAX_NPZ_BYTES) -> None:
    """ValueError unless the .npz's members, as declared, fit in `limit` bytes uncompressed.

    Reads only the zip directory (ZipInfo.file_size) and each .npy member's header: an
    array's shape x itemsize must fit its member and the total must fit the limit.
    """
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as err:
        raise ValueError(f"cannot read {path} as .npz (a zip archive of .npy arrays): {err}") from err
    with zf:
        members = zf.infolist()
        declared = sum(info.file_size for info in members)
        if declared > limit:
            raise ValueError(
                f"{path}: its {len(members)} members would inflate to {declared / 2**20:.0f} MiB, more than "
                f"the {limit / 2**20:.0f} MiB limit (train.sources.MAX_NPZ_BYTES); refused before reading")
        total = 0
        for info in members:
            if not info.filename.endswith(".npy"):
                continue
            try:
                with zf.open(info) as f:
                    version = np.lib.format.read_magic(f)
                    if version == (1, 0):
                        shape, _, dtype = np.lib.format.read_array_header_1_0(f)
                    elif version == (2, 0):
                        shape, _, dtype = np.lib.format.read_array_header_2_0(f)
                    else:
                        shape, _, dtype = np.lib.format._read_array_header(f, version)
                    header = f.tell()
            except (ValueError, OSError, zipfile.BadZipFile, EOFError) as err:
                raise ValueError(f"cannot read {path} as .npz: member {info.filename}: {err}") from err
            nbytes = math.prod(int(n) for n in shape) * dtype.itemsize
            if nbytes > info.file_size - header:
                raise ValueError(
                    f"{path}: member {info.filename} declares a {shape} {dtype} array ({nbytes} bytes) "
                    f"but holds {info.file_size - header} bytes of data")
            total += nbytes
            if total > limit:
                raise ValueError(
                    f"{path}: its arrays would take {total / 2**20:.0f} MiB, more than the "
                    f"{limit / 2**20:.0f} MiB limit (train.sources.MAX_NPZ_BYTES); refused before reading")
