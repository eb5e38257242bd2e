"""RoboTasks9's hand-pose demos retargeted to another arm by IK, where its workspace allows.

RoboTasks9 (data/robotasks9.py) holds poses of a real Panda's hand frame in the Panda's
base frame. Another arm's joints come from the same IK path as the Panda's
(`robotasks9.follow_demo`, `ArmKinematics.ik`), run on that arm's profile:

* Placement: the Panda's base frame is the other arm's base frame (the root of its URDF,
  where the cup scene is placed too), with x, y scaled about the base by the profile's
  `scene: {scale}` (z kept: the table stays, as sim/scene.py does for the cup task).
* What is matched: the tool's working point, not the flange. The demo's Panda grasp point
  (the hand pose moved by the Panda profile's hand-to-grasp offset) becomes the target of
  the arm's grasp point (profile.GRASP_FRAME). The tool's orientation is the
  demo's turned about the tool's own z (approach) axis by the yaw between the two arms'
  grasp frames at their homes (both point down there), so the fingers are held alike.
* Reachable: IK of every sample within the Panda conversion's tolerances
  (IKSettings.max_position_error, 0.1 mm; max_rotation_error, 1 mrad), inside the joint
  limits (the IK clamps every step to the URDF's, so a pose reachable only beyond a limit
  leaves a residual), and continuous: no joint moves further between two samples than its
  URDF velocity limit allows in one sample period (1/60 s), so a solution that flips through
  a wrist singularity or swings round a joint limit does not count. Each demo is tried from
  the arm's home, from the starts of the demos already converted, then IKSettings.restarts
  random postures (robotasks9.follow_demo; a 7-joint arm's first sample is settled in the
  null space first, so the pull to home does not count as a jump). A demo is reachable if
  every sample is. The Panda's own conversion (robotasks9.load_joints) checks no continuity:
  its figures are unchanged.

Results are cached on disk next to the Panda conversions (robotasks9.default_cache_dir()),
keyed by the input file, the IK settings, the arm's chain hash and the placement.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..robot.kinematics import quaternion_to_rotation
from ..robot.profile import GRASP_FRAME, RobotProfile
from . import robotasks9 as rt9
from .demos import Demonstrations, dataset_fingerprint, file_sha256

log = logging.getLogger(__name__)

RETARGET_VERSION = 2  # bump when the output changes: invalidates the caches


@dataclass(frozen=True)
class Placement:
    """Where the demos stand for the arm: x, y scaled about its base; tool yaw about z (rad)."""

    scale: float
    tool_yaw: float

    def as_dict(self) -> dict:
        return {"scale": self.scale, "tool_yaw": round(self.tool_yaw, 9)}


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def placement_for(profile: RobotProfile) -> Placement:
    """The profile's scene scale, and the yaw of its grasp frame about the Panda's at home."""
    src = rt9.recording_arm()
    _, r_src = src.kinematics(GRASP_FRAME).forward(src.home_pose())
    _, r_dst = profile.kinematics(GRASP_FRAME).forward(profile.home_pose())
    rel = r_src.T @ r_dst  # the arm's tool frame in the Panda's, both at home
    return Placement(float(profile.scene.scale), float(np.arctan2(rel[1, 0], rel[0, 0])))


def demo_targets(poses: np.ndarray, placement: Placement) -> tuple[np.ndarray, np.ndarray]:
    """(T, 7) RoboTasks9 hand poses -> the arm's grasp-point positions (T, 3) m, rotations (T, 3, 3)."""
    src = rt9.recording_arm()
    hand_to_grasp = _hand_to_grasp(src)
    rot_hand = quaternion_to_rotation(poses[:, 3:])
    positions = poses[:, :3] * rt9.CM_TO_M + rot_hand @ hand_to_grasp[:3, 3]
    positions[:, :2] *= placement.scale
    rotations = rot_hand @ hand_to_grasp[:3, :3] @ _rot_z(placement.tool_yaw)
    return positions, rotations


def _hand_to_grasp(profile: RobotProfile) -> np.ndarray:
    """4x4 placement of the grasp point in the hand frame (fixed: both move with the last joint)."""
    q = profile.home_pose()
    p_h, r_h = profile.kinematics().forward(q)
    p_g, r_g = profile.kinematics(GRASP_FRAME).forward(q)
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = r_h.T @ r_g, r_h.T @ (p_g - p_h)
    return out


@dataclass(frozen=True)
class DemoReach:
    """One demo on the arm: reachable, or where the best start lost it and why."""

    demo: int
    reachable: bool
    position_error: float  # m: max over samples (reachable) or at the failing sample
    rotation_error: float  # rad
    failed_sample: int | None
    reason: str  # "" when reachable; "pose" (IK residual) or "jump" (continuity)
    start: str | None


@dataclass(frozen=True)
class Retargeted:
    """A task on an arm: the reachable demos' joints (arm-joint order) and every demo's reach."""

    robot: str
    task: str
    joints: tuple[np.ndarray, ...]  # (samples, n) per reachable demo, in demo order
    reach: tuple[DemoReach, ...]
    placement: Placement
    from_cache: bool
    seconds: float

    @property
    def n_reachable(self) -> int:
        return sum(r.reachable for r in self.reach)


def settings_for(profile: RobotProfile) -> rt9.IKSettings:
    """The Panda conversion's IK settings, the null space pulled to the arm's own home."""
    return dataclasses.replace(rt9.IKSettings(), q_rest=tuple(profile.home))


def max_joint_step(profile: RobotProfile) -> np.ndarray:
    """rad per sample: the URDF velocity limits over one RoboTasks9 sample period."""
    return profile.joint_limits().velocity * rt9.SAMPLE_PERIOD


def retarget_poses(poses: np.ndarray, profile: RobotProfile, *, task: str = "poses",
                   settings: rt9.IKSettings | None = None) -> tuple[list[np.ndarray | None], list[DemoReach]]:
    """IK of every demo of a (demos, samples, 7) pose array onto the arm; None for unreachable ones."""
    s = settings or settings_for(profile)
    poses = rt9.check_pose_array(poses, name=f"RoboTasks9 task {task!r}")
    kin = profile.kinematics(GRASP_FRAME)
    placement, step = placement_for(profile), max_joint_step(profile)
    joints: list[np.ndarray | None] = []
    reach: list[DemoReach] = []
    accepted: list[tuple[str, np.ndarray]] = []
    for d in range(poses.shape[0]):
        positions, rotations = demo_targets(poses[d], placement)
        f = rt9.follow_demo(kin, positions, rotations, s, accepted, max_step=step)
        if f.start is None:
            t, pe, re = f.lost_at
            pose_ok = pe <= s.max_position_error and re <= s.max_rotation_error
            reach.append(DemoReach(d, False, pe, re, t, "jump" if pose_ok else "pose", None))
            joints.append(None)
            log.info("%s on %s: demo %d unreachable (%s at sample %d)", task, profile.name, d,
                     "joint jump" if pose_ok else "IK residual", t)
            continue
        accepted.append((f"start of demo {d}", f.joints[0]))
        joints.append(f.joints)
        reach.append(DemoReach(d, True, float(f.errors[:, 0].max()), float(f.errors[:, 1].max()), None, "",
                               f.start))
    return joints, reach


def retarget_key(file: Path, profile: RobotProfile, settings: rt9.IKSettings) -> str:
    meta = {"version": RETARGET_VERSION, "file_sha256": file_sha256(file), "settings": settings.as_dict(),
            "robot": profile.name, "chain": profile.chain_hash(), "grasp": [profile.grasp.frame,
            list(profile.grasp.offset)], "placement": placement_for(profile).as_dict(),
            "recorded_on": rt9.recording_arm().chain_hash()}
    return dataset_fingerprint([], meta).removeprefix("sha256:")


def _save(file: Path, key: str, joints: list, reach: list[DemoReach], n: int) -> None:
    file.parent.mkdir(parents=True, exist_ok=True)
    tmp = file.with_name(f".{file.name}.{os.getpid()}.tmp.npz")
    shape = next((j.shape for j in joints if j is not None), (0, n))
    stacked = np.stack([j if j is not None else np.zeros(shape) for j in joints])
    table = np.array([[r.reachable, r.position_error, r.rotation_error,
                       -1 if r.failed_sample is None else r.failed_sample] for r in reach], dtype=float)
    np.savez(tmp, key=np.array(key), joints=stacked, reach=table,
             text=np.array([f"{r.reason}|{r.start or ''}" for r in reach]))
    os.replace(tmp, file)  # atomic: a concurrent reader sees the old file or the new one


def _load(file: Path, key: str) -> tuple[list, list[DemoReach]] | None:
    try:
        with np.load(file, allow_pickle=False) as z:
            if str(z["key"]) != key:
                return None
            stacked, table, text = np.array(z["joints"]), np.array(z["reach"]), [str(t) for t in z["text"]]
    except Exception as exc:  # a corrupt cache is recomputed, never trusted
        log.warning("ignoring unreadable retarget cache %s: %s", file, exc)
        return None
    reach = []
    for d, (row, txt) in enumerate(zip(table, text, strict=True)):
        reason, _, start = txt.partition("|")
        reach.append(DemoReach(d, bool(row[0]), float(row[1]), float(row[2]),
                               None if row[3] < 0 else int(row[3]), reason, start or None))
    joints = [stacked[d] if r.reachable else None for d, r in enumerate(reach)]
    if any(j is not None and not np.all(np.isfinite(j)) for j in joints):
        return None
    return joints, reach


def retarget_task(directory, task: str, profile: RobotProfile, *, cache_dir: str | os.PathLike | None = None,
                  use_cache: bool = True) -> Retargeted:
    """The task's demos on the arm of `profile` (every demo tried; unreachable ones reported)."""
    s = settings_for(profile)
    file = rt9.task_file(directory, task)
    key = retarget_key(file, profile, s)
    base = Path(cache_dir).expanduser() if cache_dir is not None else rt9.default_cache_dir()
    cache = base / f"robotasks9-{task}-{profile.name}-{key[:24]}.npz"
    start = time.perf_counter()
    cached = _load(cache, key) if use_cache and cache.is_file() else None
    if cached is None:
        joints, reach = retarget_poses(rt9.load_task_array(directory, task), profile, task=task, settings=s)
        if use_cache:
            _save(cache, key, joints, reach, profile.n_joints)
    else:
        joints, reach = cached
    return Retargeted(profile.name, task, tuple(j for j in joints if j is not None), tuple(reach),
                      placement_for(profile), cached is not None, time.perf_counter() - start)


def reachable_demonstrations(directory, task: str, profile: RobotProfile, **kw) -> Demonstrations:
    """The reachable demos as Demonstrations of the arm; ValueError when none is."""
    r = retarget_task(directory, task, profile, **kw)
    unreachable = [x.demo for x in r.reach if not x.reachable]
    if not r.joints:
        raise ValueError(f"RoboTasks9 task {task!r}: none of its {len(r.reach)} demos is reachable by "
                         f"{profile.name} (placement: x, y scaled by {r.placement.scale:g} about its base)")
    log.warning("RoboTasks9 task %s on %s: %d of %d demos reachable%s", task, profile.name, r.n_reachable,
                len(r.reach), f"; left out demos {unreachable}" if unreachable else "")
    return Demonstrations(
        trajectories=r.joints,
        sample_period=rt9.SAMPLE_PERIOD,
        joint_names=profile.arm_joints,
        source=f"robotasks9:{task} retargeted to {profile.name} by IK ({r.n_reachable} of {len(r.reach)} "
               f"demos reachable)",
        fingerprint=dataset_fingerprint(list(r.joints), {"dataset": "robotasks9", "task": task,
                                                         "robot": profile.name, "space": "joint"}),
    )
