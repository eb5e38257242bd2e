"""Robot profiles: everything the package needs to know about one arm, in one YAML file.

A profile (`config/robots/<name>.yaml`, or any YAML file of the same keys) names the
arm's URDF, its joints, its hand frame and grasp point, a home pose, the vendor's
acceleration and jerk limits, its gripper and the link pairs whose contacts never count.
`load_profile()` reads one and checks it against the URDF (Pinocchio's reading of it):
every error names the file and the key. `check_home()` refuses a home pose near a joint
limit or a singularity.

The kinematic chain a profile describes has a fingerprint, `chain_hash()`: what a model
file records so that a map trained on one arm is refused on another.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from ..resources import DEFAULT_ROBOT, package_dir
from . import urdf as urdf_files
from .kinematics import ArmKinematics, full_model, limits_of, reduced_model
from .limits import JointLimits, MotionLimits

# A home pose must keep every joint this far inside its limits: 10 % of the joint's range,
# at most 0.2 rad (0.2 m for a prismatic joint). The cap keeps the margin meaningful for
# the ±2π joints of a UR or xArm (10 % would be 1.26 rad) while a narrow joint (the SO-101's
# ±1.66 rad wrist) still gets room to move both ways from home.
HOME_MARGIN_FRACTION = 0.1
HOME_MARGIN_MAX = 0.2
# ... and the smallest of the min(6, N) singular values of its 6xN hand Jacobian must be at
# least this. The IK (ArmKinematics.ik) damps with λ = 1e-4: its gain σ/(σ² + λ) is within
# 10 % of the exact 1/σ only for σ >= 3√λ = 0.03, so nearer a singularity than that the
# first steps from home are damping-bound in the weakest direction. (The measure mixes
# m/rad and rad/rad rows; the bundled arms' homes sit at 0.07-0.3, a singular pose near 0.)
HOME_SINGULAR_VALUE_MIN = 0.03

# Where the vendor documents no acceleration or jerk limit (null in the profile), every
# joint gets these: half of the Panda's smallest documented figures (its joint 2: 7.5 rad/s²,
# 3750 rad/s³). 3.75 rad/s² is below the 5 rad/s² that Universal Robots' ROS 2 MoveIt
# config sets, "chosen conservatively", for its arms, which have no published limit.
UNDOCUMENTED_ACCELERATION = 3.75  # rad/s²
UNDOCUMENTED_JERK = 1875.0  # rad/s³

# The name of the grasp point's frame that ArmKinematics adds to the model: the profile's
# grasp frame moved by its offset.
GRASP_FRAME = "grasp_point"

GRIPPER_KINDS = ("joints", "generic", "none")
_REQUIRED_KEYS = (
    "name", "urdf", "arm_joints", "hand_frame", "grasp", "home",
    "acceleration_limits", "jerk_limits", "gripper",
)
_OPTIONAL_KEYS = ("ignore_collisions", "scene")
_SCENE_KEYS = ("file", "scale")


@dataclass(frozen=True)
class GraspPoint:
    """The point the gripper grasps at: a URDF frame and an offset (m) in it."""

    frame: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Gripper:
    """`joints`: the URDF's finger joints with their open and closed positions;
    `generic`: the URDF has no gripper, the sim gives it an abstract one at the grasp point;
    `none`: the arm grasps nothing."""

    kind: str
    joints: tuple[str, ...] = ()
    open: tuple[float, ...] = ()
    closed: tuple[float, ...] = ()


@dataclass(frozen=True)
class ScenePlacement:
    """Where the sim's scene stands for this arm: a scene YAML (`file`, under the package's
    config/ or absolute) with its objects' x, y scaled by `scale` about the base (the table
    stays), so a shorter arm reaches them (sim/scene.py load_scene_for)."""

    file: str = "scene.yaml"
    scale: float = 1.0


@dataclass(frozen=True)
class HomeCheck:
    """What check_home measured: per-joint clearance to the nearer limit and the margin it
    must keep (rad or m, in arm-joint order), and the Jacobian's smallest singular value."""

    clearance: np.ndarray
    required: np.ndarray
    smallest_singular_value: float

    @property
    def slack(self) -> float:
        """The smallest clearance beyond the required margin (>= 0 for a valid home)."""
        return float(np.min(self.clearance - self.required))


@dataclass(frozen=True)
class RobotProfile:
    """One arm, as a profile YAML file describes it (see config/robots/panda.yaml)."""

    name: str
    source: Path  # the YAML file it was read from
    urdf: str  # as written: under a share directory, or absolute
    arm_joints: tuple[str, ...]
    hand_frame: str
    grasp: GraspPoint
    home: tuple[float, ...]
    acceleration_limits: tuple[float, ...] | None  # None: not documented by the vendor
    jerk_limits: tuple[float, ...] | None
    gripper: Gripper
    ignore_collisions: tuple[tuple[str, str], ...] = ()
    scene: ScenePlacement = ScenePlacement()

    @property
    def n_joints(self) -> int:
        return len(self.arm_joints)

    def urdf_path(self) -> Path:
        return _find_urdf(self.urdf, self.name)

    def home_pose(self) -> np.ndarray:
        return np.array(self.home, dtype=float)

    def joint_limits(self) -> JointLimits:
        """Position and velocity limits of the arm joints, from the URDF."""
        return limits_of(full_model(str(self.urdf_path())), self.arm_joints)

    def motion_limits(self) -> MotionLimits:
        """Velocity (URDF), acceleration and jerk (the vendor's, or the UNDOCUMENTED_* ones)."""
        n = self.n_joints
        acc = self.acceleration_limits
        jerk = self.jerk_limits
        return MotionLimits(
            self.joint_limits().velocity.copy(),
            np.array(acc, dtype=float) if acc is not None else np.full(n, UNDOCUMENTED_ACCELERATION),
            np.array(jerk, dtype=float) if jerk is not None else np.full(n, UNDOCUMENTED_JERK),
        )

    def kinematics(self, frame: str | None = None) -> ArmKinematics:
        """ArmKinematics of `frame` (default: the hand frame; GRASP_FRAME: the grasp point)."""
        return ArmKinematics(self, frame)

    def chain_hash(self) -> str:
        """16 hex digits of the SHA-256 of the arm's kinematic chain (see chain_description)."""
        text = json.dumps(self.chain_description(), separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def chain_description(self) -> list:
        """Per arm joint, base to tip: name, parent joint, type, axis, placement in the
        parent joint's frame (translation, rotation matrix) and limits, rounded to 1e-9."""
        return [_joint_entry(reduced_model(str(self.urdf_path()), self.arm_joints), name)
                for name in self.arm_joints]

    def mjcf_urdf(self) -> str:
        """The URDF as MuJoCo compiles it (absolute mesh paths, no visuals, fixed links kept)."""
        return urdf_files.mjcf_urdf(self.urdf_path())

    def robot_description(self) -> str:
        """The URDF for /robot_description: mesh paths made absolute file:// URIs."""
        return urdf_files.robot_description(self.urdf_path())


def bundled_robots() -> list[str]:
    """Names of the profiles in the package's config/robots/."""
    return sorted(p.stem for p in _bundled_dir().glob("*.yaml"))


# DEFAULT_ROBOT (resources): the arm a node or tool uses when it is given none, the one the
# bundled maps in models/, the bundled demo and RoboTasks9 (recorded on a real Panda) are of.


def default_profile() -> RobotProfile:
    """The default arm's profile (config/robots/panda.yaml), read and checked once.

    What code outside robot/ reads the Panda's joint names, frames and home pose from."""
    return bundled_profile(DEFAULT_ROBOT)


@lru_cache(maxsize=16)
def bundled_profile(name: str) -> RobotProfile:
    """load_profile(name) of a bundled robot, read and checked once (the same object after)."""
    return load_profile(name)


def parameter_home(profile: RobotProfile, value) -> np.ndarray:
    """A node's `home_pose` parameter for the arm of `profile`: as given, or the arm's own home
    where it is left at its default, the default arm's home, on another arm."""
    home = np.array(value, dtype=float)
    default = default_profile()
    left_at_default = home.shape == (default.n_joints,) and np.array_equal(home, default.home)
    if profile.name != default.name and left_at_default:
        return profile.home_pose()
    return home


def load_profile(name_or_path: str | Path = DEFAULT_ROBOT) -> RobotProfile:
    """A bundled profile by name (see bundled_robots()) or a profile YAML file by path.

    Checks every key against the URDF and the home pose with check_home(); raises
    ValueError naming the file and the key.
    """
    path = _profile_path(name_or_path)
    doc = yaml.safe_load(path.read_text())
    profile = _parse(doc, path)
    _check_against_urdf(profile)
    check_home(profile)
    return profile


def check_home(profile: RobotProfile) -> HomeCheck:
    """Refuse a home pose near a joint limit or a singularity (HOME_* above); return the figures."""
    kin = ArmKinematics(profile)
    q, lim = profile.home_pose(), kin.limits
    required = np.minimum(HOME_MARGIN_FRACTION * (lim.upper - lim.lower), HOME_MARGIN_MAX)
    clearance = np.minimum(q - lim.lower, lim.upper - q)
    for j in np.flatnonzero(clearance < required):
        raise ValueError(
            f"{profile.source}: home[{j}] ({profile.arm_joints[j]}) = {q[j]:g} is {clearance[j]:.3f} from "
            f"its limits [{lim.lower[j]:g}, {lim.upper[j]:g}]; a home keeps {required[j]:.3f} clear "
            f"({HOME_MARGIN_FRACTION:.0%} of the range, at most {HOME_MARGIN_MAX} rad)"
        )
    _, s, vt = np.linalg.svd(kin.jacobian(q))
    if s[-1] < HOME_SINGULAR_VALUE_MIN:
        weakest = vt[s.size - 1]  # the joint motion that moves the hand least
        joints = [profile.arm_joints[j] for j in np.argsort(-np.abs(weakest))[:3] if abs(weakest[j]) > 0.3]
        raise ValueError(
            f"{profile.source}: home {[round(float(x), 6) for x in q]} is near a singularity: the smallest "
            f"singular value of the 6x{profile.n_joints} Jacobian at {profile.hand_frame} is {s[-1]:.4f} "
            f"< {HOME_SINGULAR_VALUE_MIN} (the weakest motion moves {', '.join(joints) or 'several joints'})"
        )
    return HomeCheck(clearance, required, float(s[-1]))


# --- finding files -----------------------------------------------------------------------------


def _bundled_dir() -> Path:
    return package_dir("config", "robots")


def _profile_path(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or text.endswith((".yaml", ".yml")) or "/" in text:
        path = Path(text).expanduser()
        if not path.is_file():
            raise ValueError(f"robot profile {text!r}: no such file")
        return path
    bundled = bundled_robots()
    if text not in bundled:
        raise ValueError(
            f"unknown robot {text!r}: the bundled robots are {', '.join(bundled)} "
            "(or give the path of a profile YAML file)"
        )
    return _bundled_dir() / f"{text}.yaml"


@lru_cache(maxsize=32)
def _find_urdf(urdf: str, robot: str) -> Path:
    path = Path(urdf).expanduser()
    if path.is_absolute():
        if not path.is_file():
            raise FileNotFoundError(f"{robot}'s URDF {urdf} does not exist")
        return path
    return urdf_files.find_in_share(path, f"{robot}'s URDF {urdf}")


# --- parsing -----------------------------------------------------------------------------------


class _Errors:
    """Errors naming the profile's file and the key."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def error(self, key: str, message: str) -> ValueError:
        return ValueError(f"{self.path}: {key}: {message}" if key else f"{self.path}: {message}")


class _Doc(_Errors):
    """A profile's YAML mapping, read key by key."""

    def __init__(self, doc, path: Path) -> None:
        super().__init__(path)
        if not isinstance(doc, dict):
            raise self.error("", "a profile is a YAML mapping of keys")
        self.doc = doc
        unknown = sorted(set(doc) - set(_REQUIRED_KEYS) - set(_OPTIONAL_KEYS))
        missing = [k for k in _REQUIRED_KEYS if k not in doc]
        if unknown:
            keys = ", ".join(_REQUIRED_KEYS + _OPTIONAL_KEYS)
            raise self.error(unknown[0], f"unknown key; the keys are {keys}")
        if missing:
            raise self.error(missing[0], "missing (null is allowed where a value is not documented)")

    def string(self, key: str, value=None) -> str:
        value = self.doc[key] if value is None else value
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, f"must be a non-empty string, got {value!r}")
        return value

    def names(self, key: str, value) -> tuple[str, ...]:
        if not isinstance(value, list) or not value:
            raise self.error(key, f"must be a non-empty list of names, got {value!r}")
        names = tuple(self.string(f"{key}[{i}]", v) for i, v in enumerate(value))
        if len(set(names)) != len(names):
            raise self.error(key, f"names a joint twice: {list(names)}")
        return names

    def numbers(self, key: str, value, n: int, positive: bool = False) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != n:
            raise self.error(key, f"must be a list of {n} numbers (one per joint), got {value!r}")
        out = []
        for i, v in enumerate(value):
            # PyYAML reads 1e-3 (no dot) as a string and yes/no as booleans: refuse both.
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise self.error(f"{key}[{i}]", f"must be a finite number (1.0e-3, not 1e-3), got {v!r}")
            if positive and v <= 0:
                raise self.error(f"{key}[{i}]", f"must be positive, got {v!r}")
            out.append(float(v))
        return tuple(out)

    def optional_limits(self, key: str, n: int) -> tuple[float, ...] | None:
        value = self.doc[key]
        return None if value is None else self.numbers(key, value, n, positive=True)


def _parse(doc, path: Path) -> RobotProfile:
    d = _Doc(doc, path)
    joints = d.names("arm_joints", d.doc["arm_joints"])
    n = len(joints)
    return RobotProfile(
        name=d.string("name"),
        source=path,
        urdf=d.string("urdf"),
        arm_joints=joints,
        hand_frame=d.string("hand_frame"),
        grasp=_parse_grasp(d),
        home=d.numbers("home", d.doc["home"], n),
        acceleration_limits=d.optional_limits("acceleration_limits", n),
        jerk_limits=d.optional_limits("jerk_limits", n),
        gripper=_parse_gripper(d, joints),
        ignore_collisions=_parse_pairs(d),
        scene=_parse_scene(d),
    )


def _parse_scene(d: _Doc) -> ScenePlacement:
    value = d.doc.get("scene")
    if value is None:
        return ScenePlacement()
    if not isinstance(value, dict) or not value or set(value) - set(_SCENE_KEYS):
        raise d.error("scene", f"must be a mapping of file and/or scale, got {value!r}")
    file = d.string("scene.file", value.get("file", ScenePlacement.file))
    scale = value.get("scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0.2 <= scale <= 5.0:
        raise d.error("scene.scale", f"must be a number in [0.2, 5], got {scale!r}")
    return ScenePlacement(file, float(scale))


def _parse_grasp(d: _Doc) -> GraspPoint:
    grasp = d.doc["grasp"]
    if not isinstance(grasp, dict) or "frame" not in grasp or set(grasp) - {"frame", "offset"}:
        raise d.error("grasp", f"must be a mapping of frame (and optionally offset), got {grasp!r}")
    offset = d.numbers("grasp.offset", grasp.get("offset", [0.0, 0.0, 0.0]), 3)
    return GraspPoint(d.string("grasp.frame", grasp["frame"]), offset)  # type: ignore[arg-type]


def _parse_gripper(d: _Doc, arm_joints: tuple[str, ...]) -> Gripper:
    value = d.doc["gripper"]
    if value in GRIPPER_KINDS[1:]:  # generic, none
        return Gripper(value)
    if not isinstance(value, dict) or set(value) != {"joints", "open", "closed"}:
        raise d.error("gripper", f"must be generic, none or a mapping of joints, open, closed; got {value!r}")
    joints = d.names("gripper.joints", value["joints"])
    shared = sorted(set(joints) & set(arm_joints))
    if shared:
        raise d.error("gripper.joints", f"{shared} are arm joints")
    n = len(joints)
    return Gripper("joints", joints, d.numbers("gripper.open", value["open"], n),
                   d.numbers("gripper.closed", value["closed"], n))


def _parse_pairs(d: _Doc) -> tuple[tuple[str, str], ...]:
    value = d.doc.get("ignore_collisions") or []
    if not isinstance(value, list):
        raise d.error("ignore_collisions", f"must be a list of [link, link] pairs, got {value!r}")
    pairs = []
    for i, pair in enumerate(value):
        key = f"ignore_collisions[{i}]"
        if not isinstance(pair, list) or len(pair) != 2 or pair[0] == pair[1]:
            raise d.error(key, f"must be a pair of two different link names, got {pair!r}")
        pairs.append((d.string(key, pair[0]), d.string(key, pair[1])))
    return tuple(pairs)


# --- checking against the URDF -----------------------------------------------------------------


def _check_against_urdf(profile: RobotProfile) -> None:
    import pinocchio as pin

    d = _Errors(profile.source)
    try:
        model = full_model(str(profile.urdf_path()))
    except (FileNotFoundError, ValueError, RuntimeError) as exc:
        raise d.error("urdf", str(exc)) from exc
    for i, name in enumerate(profile.arm_joints):
        _check_joint(d, model, f"arm_joints[{i}]", name)
    _check_chain(d, profile)
    last = model.getJointId(profile.arm_joints[-1])
    _check_frame(d, model, "hand_frame", profile.hand_frame, last)
    _check_frame(d, model, "grasp.frame", profile.grasp.frame, last)
    if model.existFrame(GRASP_FRAME):
        raise d.error("urdf", f"has a frame named {GRASP_FRAME!r}, the name the grasp point's frame is given")
    _check_gripper(d, model, profile.gripper)
    links = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    for i, pair in enumerate(profile.ignore_collisions):
        for link in pair:
            if link not in links:
                raise d.error(f"ignore_collisions[{i}]", f"{link!r} is not a link of {profile.urdf_path()}")


def _check_joint(d: _Errors, model, key: str, name: str) -> None:
    if not model.existJointName(name):
        raise d.error(key, f"{name!r} is not a joint of the URDF")
    joint = model.joints[model.getJointId(name)]
    if joint.nq != 1 or joint.nv != 1 or _joint_type(model, name) is None:
        raise d.error(key, f"{name!r} is a {joint.shortname()}: only revolute and prismatic joints with "
                           "limits are supported (a continuous joint has none)")
    lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi and model.velocityLimit[joint.idx_v] > 0):
        raise d.error(key, f"{name!r} has no usable limits in the URDF ([{lo}, {hi}], "
                           f"velocity {model.velocityLimit[joint.idx_v]})")


def _check_chain(d: _Errors, profile: RobotProfile) -> None:
    """The arm joints must be one chain, base to tip, in the order listed."""
    model = reduced_model(str(profile.urdf_path()), profile.arm_joints)
    names = tuple(model.names[1:])
    chained = all(model.parents[j] == j - 1 for j in range(1, model.njoints))
    if names != profile.arm_joints or not chained:
        where = "" if chained else " on separate branches"
        message = f"must be one chain, base to tip; the URDF orders them {list(names)}{where}"
        raise d.error("arm_joints", message)


def _check_frame(d: _Errors, model, key: str, frame: str, last_joint: int) -> None:
    if not model.existFrame(frame):
        raise d.error(key, f"{frame!r} is not a frame (link) of the URDF")
    parent = model.frames[model.getFrameId(frame)].parentJoint
    if parent != last_joint:
        moved_by = model.names[parent] if parent else "no joint"
        last = model.names[last_joint]
        raise d.error(key, f"{frame!r} is moved by {moved_by}, not by the last arm joint {last}")


def _check_gripper(d: _Errors, model, gripper: Gripper) -> None:
    for i, name in enumerate(gripper.joints):
        key = f"gripper.joints[{i}]"
        _check_joint(d, model, key, name)
        joint = model.joints[model.getJointId(name)]
        lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
        for what, values in (("open", gripper.open), ("closed", gripper.closed)):
            if not lo <= values[i] <= hi:
                message = f"{values[i]} is outside {name}'s limits [{lo:g}, {hi:g}]"
                raise d.error(f"gripper.{what}[{i}]", message)


# --- the chain's fingerprint -------------------------------------------------------------------


def _joint_type(model, name: str) -> str | None:
    """'revolute' or 'prismatic' from the joint's motion subspace, None for anything else."""
    s = _motion_subspace(model, name)
    linear, angular = np.linalg.norm(s[:3]), np.linalg.norm(s[3:])
    if angular > 0.5 and linear < 1e-12:
        return "revolute"
    if linear > 0.5 and angular < 1e-12:
        return "prismatic"
    return None


def _motion_subspace(model, name: str) -> np.ndarray:
    import pinocchio as pin

    joint = model.joints[model.getJointId(name)]
    data = joint.createData()
    joint.calc(data, pin.neutral(model))
    return np.array(data.S).ravel()


def _rounded(values) -> list[float]:
    return [round(float(v), 9) + 0.0 for v in np.ravel(values)]  # + 0.0: no -0.0


def _joint_entry(model, name: str) -> list:
    j = model.getJointId(name)
    joint, placement = model.joints[j], model.jointPlacements[j]
    kind = _joint_type(model, name)
    s = _motion_subspace(model, name)
    axis = s[3:] if kind == "revolute" else s[:3]
    limits = [model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q],
              model.velocityLimit[joint.idx_v]]
    return [name, model.names[model.parents[j]], kind, _rounded(axis), _rounded(placement.translation),
            _rounded(placement.rotation), _rounded(limits)]
