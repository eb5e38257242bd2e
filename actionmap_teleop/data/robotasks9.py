"""RoboTasks9: kinesthetic Panda demonstrations, in pose space and converted to joints.

The data set (Auddy et al., MIT licence) is read from a directory the user gives; it is
never copied into this package. Each task is one file `<task>.npy`, float64, shape
(demos, samples, 7) = (9, 1000, 7) as published: px, py, pz in centimetres in the robot
base frame, then a unit quaternion qw, qx, qy, qz (scalar first), recorded at 60 Hz.

Two spaces (METHOD.md §2, §6):
* pose space: the 7-D poses as published; for the regression experiments each position
  coordinate is z-scored over all samples of the task and the quaternion kept as is
  (`PoseNormalisation`, `zscore_poses`).
* Panda joint space: cm -> m, then damped least-squares IK of the Panda profile's hand
  frame (`ArmKinematics.ik`), seeded with the previous sample (`load_joints`); conversions
  are cached on disk, keyed by the input file's SHA-256 and the IK settings.

Run `python -m actionmap_teleop.data.robotasks9 DIR [TASK ...]` to convert tasks and
print the residuals and timings.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..robot.kinematics import ArmKinematics
from ..robot.kinematics import quaternion_to_rotation as quaternion_to_rotation
from ..robot.profile import RobotProfile, bundled_profile
from .demos import Demonstrations, dataset_fingerprint, file_sha256

log = logging.getLogger(__name__)

RECORDED_ON = "panda"  # the arm the data set was recorded on (a real Franka Panda): its profile


def recording_arm() -> RobotProfile:
    """The profile of the arm RoboTasks9 was recorded on: its joints, hand frame, home, URDF."""
    return bundled_profile(RECORDED_ON)

ALL_TASKS: tuple[str, ...] = (
    "bottle2shelf", "matfolding", "obstaclerotate", "openbox", "pan2stove",
    "platestandingtolying", "pouring", "scoop", "wineglass",
)
# The five tasks of the regression table (METHOD.md §2).
REGRESSION_TASKS: tuple[str, ...] = ("bottle2shelf", "openbox", "platestandingtolying", "pouring", "scoop")
SAMPLE_PERIOD = 1.0 / 60.0  # s: the data set's own loader assumes 60 Hz
POSE_COLUMNS: tuple[str, ...] = ("px", "py", "pz", "qw", "qx", "qy", "qz")
PUBLISHED_SHAPE = (9, 1000, 7)
CM_TO_M = 0.01
# A published quaternion further than this from unit norm means the file is not RoboTasks9.
QUATERNION_NORM_TOLERANCE = 1e-3
# Bump when the conversion code changes in a way that changes its output: invalidates caches.
CONVERSION_VERSION = 1


# --------------------------------------------------------------------------- loading


def _directory(directory) -> Path:
    if directory is None:
        raise ValueError("no RoboTasks9 directory given (the folder that holds <task>.npy files)")
    path = Path(directory).expanduser()
    if not path.is_dir():
        raise FileNotFoundError(f"RoboTasks9 directory {str(path)!r} does not exist (or is not a directory)")
    return path


def available_tasks(directory) -> tuple[str, ...]:
    """Names of the tasks (`<task>.npy` files) in the directory, sorted."""
    return tuple(sorted(p.stem for p in _directory(directory).glob("*.npy") if p.is_file()))


def task_file(directory, task: str) -> Path:
    """Path of the task's file; unknown tasks raise naming the available ones."""
    path = _directory(directory)
    file = path / f"{task}.npy"
    if not file.is_file():
        found = available_tasks(path)
        listing = ", ".join(found) if found else "none (no .npy files there)"
        raise ValueError(
            f"unknown RoboTasks9 task {task!r} in {str(path)!r}; available tasks: {listing}"
        )
    return file


def check_pose_array(poses: np.ndarray, name: str = "poses") -> np.ndarray:
    """Validate a (demos, samples, 7) pose array; returns it as float64."""
    a = np.asarray(poses)
    if not np.issubdtype(a.dtype, np.floating):
        raise ValueError(f"{name}: expected floating-point data (float64), got dtype {a.dtype}")
    a = a.astype(np.float64, copy=False)
    if a.ndim != 3 or a.shape[2] != 7 or a.shape[0] < 1 or a.shape[1] < 1:
        raise ValueError(
            f"{name}: wrong shape {a.shape}; expected (demos, samples, 7) such as {PUBLISHED_SHAPE}, "
            f"columns {', '.join(POSE_COLUMNS)}"
        )
    bad = ~np.isfinite(a)
    if bad.any():
        d, t, c = np.argwhere(bad)[0]
        raise ValueError(
            f"{name}: {int(bad.sum())} NaN/Inf values (first at demo {d}, sample {t}, column "
            f"{POSE_COLUMNS[c]})"
        )
    norm_err = np.abs(np.linalg.norm(a[..., 3:], axis=-1) - 1.0)
    if norm_err.max() > QUATERNION_NORM_TOLERANCE:
        d, t = np.unravel_index(np.argmax(norm_err), norm_err.shape)
        raise ValueError(
            f"{name}: columns 3..6 are not unit quaternions (demo {d}, sample {t} has norm "
            f"{np.linalg.norm(a[d, t, 3:]):.4f})"
        )
    return a


def load_task_array(directory, task: str) -> np.ndarray:
    """The task's raw (demos, samples, 7) float64 array, validated."""
    file = task_file(directory, task)
    try:
        data = np.load(file, allow_pickle=False)
    except Exception as exc:  # a truncated or foreign file: say which one
        raise ValueError(f"RoboTasks9 task {task!r}: cannot read {str(file)!r}: {exc}") from exc
    return check_pose_array(data, name=f"RoboTasks9 task {task!r} ({file})")


def load_poses(directory, task: str) -> Demonstrations:
    """The task's demonstrations in pose space, as published (cm, unit quaternion)."""
    file = task_file(directory, task)
    poses = load_task_array(directory, task)
    settings = {"dataset": "robotasks9", "task": task, "space": "pose", "file_sha256": file_sha256(file)}
    return Demonstrations(
        trajectories=tuple(poses),
        sample_period=SAMPLE_PERIOD,
        joint_names=None,  # columns are POSE_COLUMNS
        source=f"robotasks9:{task} pose ({file})",
        fingerprint=dataset_fingerprint(list(poses), settings),
    )


# --------------------------------------------------------------------------- pose space


@dataclass(frozen=True)
class PoseNormalisation:
    """The data set's regression convention: z-scored positions, quaternion untouched."""

    position_mean: np.ndarray  # (3,) cm
    position_std: np.ndarray  # (3,) cm

    @classmethod
    def fit(cls, poses: Demonstrations | Sequence[np.ndarray] | np.ndarray) -> PoseNormalisation:
        """Statistics over all samples of the task (all demos together)."""
        trajs = poses.trajectories if isinstance(poses, Demonstrations) else poses
        stacked = np.concatenate([np.asarray(t, dtype=float).reshape(-1, 7) for t in trajs], axis=0)
        std = stacked[:, :3].std(axis=0)
        if np.any(std <= 0):
            raise ValueError(f"cannot z-score positions: a coordinate is constant (std {std})")
        return cls(position_mean=stacked[:, :3].mean(axis=0), position_std=std)

    def apply(self, poses: np.ndarray) -> np.ndarray:
        """Poses (..., 7) -> positions z-scored, quaternion as is."""
        out = np.array(poses, dtype=float)
        out[..., :3] = (out[..., :3] - self.position_mean) / self.position_std
        return out

    def invert(self, poses: np.ndarray) -> np.ndarray:
        out = np.array(poses, dtype=float)
        out[..., :3] = out[..., :3] * self.position_std + self.position_mean
        return out

    def apply_velocity(self, xdot: np.ndarray) -> np.ndarray:
        """Pose differences (..., 7) into normalised units: positions scaled, no shift."""
        out = np.array(xdot, dtype=float)
        out[..., :3] = out[..., :3] / self.position_std
        return out

    def invert_velocity(self, xdot: np.ndarray) -> np.ndarray:
        out = np.array(xdot, dtype=float)
        out[..., :3] = out[..., :3] * self.position_std
        return out

    def to_dict(self) -> dict:
        return {"position_mean": self.position_mean.tolist(), "position_std": self.position_std.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> PoseNormalisation:
        return cls(np.asarray(d["position_mean"], dtype=float), np.asarray(d["position_std"], dtype=float))


def zscore_poses(demos: Demonstrations) -> tuple[Demonstrations, PoseNormalisation]:
    """Pose demonstrations in the regression convention, and the statistics to undo it."""
    if demos.dim != 7:
        raise ValueError(f"zscore_poses needs 7-D pose demonstrations, got {demos.dim} columns")
    norm = PoseNormalisation.fit(demos)
    trajs = [norm.apply(t) for t in demos.trajectories]
    settings = {"from": demos.fingerprint, "zscore": norm.to_dict()}
    return (
        Demonstrations(
            trajectories=tuple(trajs),
            sample_period=demos.sample_period,
            joint_names=None,
            source=demos.source + ", positions z-scored",
            fingerprint=dataset_fingerprint(trajs, settings),
        ),
        norm,
    )


# --------------------------------------------------------------------------- joint space


@dataclass(frozen=True)
class IKSettings:
    """How poses become joints; every field is part of the cache key."""

    damping: float = 1e-4
    null_gain: float = 0.05
    null_decay: float = 0.5
    tolerance: float = 1e-6  # on the 6-D pose error norm, per solve
    max_iterations: int = 200
    # home posture (the recording arm's home), null-space target
    q_rest: tuple[float, ...] = field(default_factory=lambda: recording_arm().home)
    # A demo is refused when any sample's residual exceeds these.
    max_position_error: float = 1e-4  # m
    max_rotation_error: float = 1e-3  # rad
    # When tracking from q_rest fails, retry the demo from other first-sample solutions:
    # the start of demos already converted, then this many seeded random postures.
    restarts: int = 16
    restart_seed: int = 0

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class DemoResidual:
    """Worst IK residual over one converted demo."""

    demo: int
    position_error: float  # m, max over samples
    rotation_error: float  # rad, max over samples
    worst_sample: int  # sample of the largest position error
    start: str  # which first-sample seed succeeded ("q_rest", "start of demo k", "random seed i")


class IKConversionError(RuntimeError):
    """A demo the IK cannot follow: names the task, demo and the sample where it lost track."""

    def __init__(self, task: str, demo: int, sample: int, position_error: float, rotation_error: float,
                 tries: int) -> None:
        self.task, self.demo, self.sample = task, demo, sample
        self.position_error, self.rotation_error = position_error, rotation_error
        super().__init__(
            f"RoboTasks9 task {task!r}, demo {demo}: IK of {recording_arm().hand_frame} cannot follow the "
            f"demo; best of {tries} starts lost it at sample {sample} (position error {position_error:.3g} m,"
            f" rotation error {rotation_error:.3g} rad)"
        )


@dataclass(frozen=True)
class JointConversion:
    """Joint-space demonstrations of a task and how well IK reproduced the poses."""

    demonstrations: Demonstrations  # (samples, 7) joint trajectories, the recording arm's joint order
    residuals: tuple[DemoResidual, ...]
    from_cache: bool
    cache_file: Path | None
    key: str  # conversion key: SHA-256 of input file, IK settings, URDF, code version
    seconds: float  # conversion (or cache read) time

    @property
    def worst_position_error(self) -> float:
        return max(r.position_error for r in self.residuals)

    @property
    def worst_rotation_error(self) -> float:
        return max(r.rotation_error for r in self.residuals)


def _track(kin: ArmKinematics, positions: np.ndarray, rotations: np.ndarray, q_start: np.ndarray,
           s: IKSettings, q_rest: np.ndarray, max_step: np.ndarray | None = None,
           ) -> tuple[np.ndarray, np.ndarray, int | None]:
    """IK along one demo from a seed. Returns joints, (T, 2) errors, and the failing sample or None.

    `max_step` (rad per sample, per joint): a sample whose solution jumps further from the
    previous one than this fails too (continuity; None: not checked, as for the Panda). With
    it, the first sample's solution is first settled in the null space (`_settle`), so that the
    pull towards q_rest does not move the joints of a far start by more than that at sample 1."""
    T = positions.shape[0]
    joints = np.empty((T, kin.n_joints))
    errors = np.zeros((T, 2))
    q = q_start
    if max_step is not None:
        q = _settle(kin, positions[0], rotations[0], q_start, s, q_rest, max_step)
    for t in range(T):
        q_prev = q
        q, _ = kin.ik(positions[t], rotations[t], q, q_rest, s.damping, s.null_gain, s.tolerance,
                      s.max_iterations, s.null_decay)
        e = kin.pose_error(q, positions[t], rotations[t])
        errors[t] = np.linalg.norm(e[:3]), np.linalg.norm(e[3:])
        joints[t] = q
        if errors[t, 0] > s.max_position_error or errors[t, 1] > s.max_rotation_error:
            return joints, errors, t
        if max_step is not None and t > 0 and np.any(np.abs(q - q_prev) > max_step):
            return joints, errors, t
    return joints, errors, None


# Settling: at most this many solves of SETTLE_ITERATIONS iterations each, every one of which
# moves about a tenth of the way to q_rest in the null space (null gain 0.05, decay 0.5).
SETTLE_SOLVES = 100
SETTLE_ITERATIONS = 10


def _settle(kin: ArmKinematics, position: np.ndarray, rotation: np.ndarray, q: np.ndarray, s: IKSettings,
            q_rest: np.ndarray, max_step: np.ndarray) -> np.ndarray:
    """Solve the first sample again until a solve moves no joint by a tenth of max_step. Each
    solve iterates (tolerance 0): the IK stops at once on a reached pose, pulling nothing."""
    for _ in range(SETTLE_SOLVES):
        q_new, _ = kin.ik(position, rotation, q, q_rest, s.damping, s.null_gain, 0.0, SETTLE_ITERATIONS,
                          s.null_decay)
        done = np.all(np.abs(q_new - q) < 0.1 * max_step)
        q = q_new
        if done:
            break
    return q


@dataclass(frozen=True)
class Followed:
    """One demo tracked by IK: the start that worked (None: none did), its joints and errors,
    or the furthest any start got (failing sample, position and rotation error there)."""

    start: str | None
    joints: np.ndarray | None
    errors: np.ndarray | None
    lost_at: tuple[int, float, float] | None
    tries: int


def follow_demo(kin: ArmKinematics, positions: np.ndarray, rotations: np.ndarray, s: IKSettings,
                accepted_starts: Sequence[tuple[str, np.ndarray]] = (),
                max_step: np.ndarray | None = None) -> Followed:
    """Track one demo from s.q_rest, then the starts of demos already converted, then
    s.restarts seeded random postures, until one start follows every sample."""
    q_rest = np.asarray(s.q_rest, dtype=float)
    rng = np.random.default_rng(s.restart_seed)
    starts = [("q_rest", q_rest), *accepted_starts]
    starts += [(f"random seed {i}", None) for i in range(s.restarts)]
    best = None  # (failing sample, pos err, rot err) of the start that got furthest
    for label, seed in starts:
        if seed is None:  # drawn lazily: most demos never need one
            seed = rng.uniform(kin.limits.lower, kin.limits.upper)
        joints, errors, failed = _track(kin, positions, rotations, seed, s, q_rest, max_step)
        if failed is None:
            return Followed(label, joints, errors, None, len(starts))
        if best is None or failed > best[0]:
            best = (int(failed), float(errors[failed, 0]), float(errors[failed, 1]))
        log.debug("start %s lost track at sample %d", label, failed)
    return Followed(None, None, None, best, len(starts))


def poses_to_joints(
    poses: np.ndarray,
    *,
    task: str = "poses",
    settings: IKSettings | None = None,
    kinematics: ArmKinematics | None = None,
) -> tuple[np.ndarray, tuple[DemoResidual, ...]]:
    """Convert (demos, samples, 7) poses (cm, quaternion) to (demos, samples, 7) Panda joints.

    Each sample is seeded with the previous one; the first from q_rest (the null space is
    pulled to it throughout). Raises IKConversionError for a demo that no start lets IK follow.
    """
    s = settings or IKSettings()
    poses = check_pose_array(poses, name=f"RoboTasks9 task {task!r}")
    kin = kinematics or recording_arm().kinematics()
    out = np.empty(poses.shape[:2] + (kin.n_joints,))
    residuals = []
    accepted_starts: list[tuple[str, np.ndarray]] = []
    for d in range(poses.shape[0]):
        positions = poses[d, :, :3] * CM_TO_M
        rotations = quaternion_to_rotation(poses[d, :, 3:])
        f = follow_demo(kin, positions, rotations, s, accepted_starts)
        if f.start is None:
            raise IKConversionError(task, d, *f.lost_at, f.tries)
        if f.start != "q_rest":
            log.info("task %s demo %d: converted from %s (q_rest start failed)", task, d, f.start)
        out[d] = f.joints
        accepted_starts.append((f"start of demo {d}", f.joints[0]))
        residuals.append(DemoResidual(
            demo=d, position_error=float(f.errors[:, 0].max()), rotation_error=float(f.errors[:, 1].max()),
            worst_sample=int(np.argmax(f.errors[:, 0])), start=f.start,
        ))
    return out, tuple(residuals)


def default_cache_dir() -> Path:
    """$XDG_CACHE_HOME/actionmap_teleop, or ~/.cache/actionmap_teleop."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "actionmap_teleop"


def conversion_key(file: Path, settings: IKSettings) -> str:
    """SHA-256 naming one conversion: the input file's bytes, IK settings, URDF and code version."""
    meta = {
        "version": CONVERSION_VERSION,
        "file_sha256": file_sha256(file),
        "settings": settings.as_dict(),
        "frame": recording_arm().hand_frame,
        "urdf_sha256": file_sha256(recording_arm().urdf_path()),
    }
    return dataset_fingerprint([], meta).removeprefix("sha256:")


def _read_cache(file: Path, key: str):
    try:
        with np.load(file, allow_pickle=False) as z:
            if str(z["key"]) != key:
                return None
            joints = np.array(z["joints"], dtype=np.float64)
            res = np.array(z["residuals"], dtype=np.float64)
            starts = [str(v) for v in z["starts"]]
    except Exception as exc:  # a corrupt or foreign cache file is recomputed, never trusted
        log.warning("ignoring unreadable IK cache %s: %s", file, exc)
        return None
    if joints.ndim != 3 or joints.shape[2] != 7 or not np.all(np.isfinite(joints)) or \
            res.shape != (joints.shape[0], 3) or len(starts) != joints.shape[0]:
        log.warning("ignoring malformed IK cache %s", file)
        return None
    residuals = tuple(
        DemoResidual(demo=i, position_error=float(r[0]), rotation_error=float(r[1]),
                     worst_sample=int(r[2]), start=starts[i])
        for i, r in enumerate(res)
    )
    return joints, residuals


def _write_cache(file: Path, key: str, joints: np.ndarray, residuals: Sequence[DemoResidual],
                 settings: IKSettings) -> None:
    file.parent.mkdir(parents=True, exist_ok=True)
    tmp = file.with_name(f".{file.name}.{os.getpid()}.tmp.npz")
    res = np.array([[r.position_error, r.rotation_error, r.worst_sample] for r in residuals], dtype=float)
    np.savez(tmp, key=np.array(key), joints=joints, residuals=res,
             starts=np.array([r.start for r in residuals]), settings=np.array(json.dumps(settings.as_dict())))
    os.replace(tmp, file)  # atomic: a concurrent reader sees the old file or the new one


def load_joints(
    directory,
    task: str,
    *,
    settings: IKSettings | None = None,
    cache_dir: str | os.PathLike | None = None,
    use_cache: bool = True,
    kinematics: ArmKinematics | None = None,
) -> JointConversion:
    """The task's demonstrations in Panda joint space (rad), via IK, cached on disk."""
    s = settings or IKSettings()
    file = task_file(directory, task)
    key = conversion_key(file, s)
    cache_file = (Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()) / \
        f"robotasks9-{task}-{key[:24]}.npz"
    start = time.perf_counter()
    cached = _read_cache(cache_file, key) if use_cache and cache_file.is_file() else None
    if cached is not None:
        joints, residuals = cached
    else:
        joints, residuals = poses_to_joints(load_task_array(directory, task), task=task, settings=s,
                                            kinematics=kinematics)
        if use_cache:
            _write_cache(cache_file, key, joints, residuals, s)
    seconds = time.perf_counter() - start
    demos = Demonstrations(
        trajectories=tuple(joints),
        sample_period=SAMPLE_PERIOD,
        joint_names=recording_arm().arm_joints,
        source=f"robotasks9:{task} joints via IK of {recording_arm().hand_frame} ({file})",
        fingerprint=dataset_fingerprint(list(joints), {"dataset": "robotasks9", "task": task,
                                                        "space": "joint", "conversion_key": key}),
    )
    return JointConversion(demos, residuals, cached is not None, cache_file if use_cache else None, key,
                           seconds)


def main(argv: Sequence[str] | None = None) -> int:
    """Convert tasks to joint space and print residuals and timings."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directory", help="folder holding RoboTasks9 <task>.npy files")
    parser.add_argument("tasks", nargs="*", help=f"tasks (default: {' '.join(REGRESSION_TASKS)})")
    parser.add_argument("--cache-dir", default=None, help=f"default {default_cache_dir()}")
    parser.add_argument("--no-cache", action="store_true")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    status = 0
    for task in args.tasks or REGRESSION_TASKS:
        try:
            conv = load_joints(args.directory, task, cache_dir=args.cache_dir, use_cache=not args.no_cache)
        except (IKConversionError, ValueError, FileNotFoundError) as exc:
            print(f"{task}: FAILED: {exc}")
            status = 1
            continue
        print(f"{task}: {len(conv.residuals)} demos, {conv.seconds:.2f} s"
              f"{' (cache)' if conv.from_cache else ''}, worst position error "
              f"{conv.worst_position_error:.2e} m, rotation error {conv.worst_rotation_error:.2e} rad")
        for r in conv.residuals:
            print(f"  demo {r.demo}: {r.position_error:.2e} m, {r.rotation_error:.2e} rad "
                  f"(sample {r.worst_sample}, start {r.start})")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
