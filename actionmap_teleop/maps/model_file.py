"""A trained action map as ONE TorchScript file: export it, load it back, validate everything.

The file is `torch.jit.save` of `DeployedMap` (decoder + normalisation) with a JSON
`metadata.json` as a TorchScript extra file. Loading uses torch.jit.load only (never
torch.load or pickle of a file we did not write) and checks that the file is a
TorchScript archive, the metadata is complete and well typed, every number is finite,
the weights hash matches, the joint names match the robot, and a probe forward has the
right shape. Every problem found is listed in one ModelFileError.

Before a byte is read the file is stat-ed: a folder ("is a directory"), a non-file or a file
over `max_bytes` (MODEL_MAX_BYTES, the nodes' `model_max_bytes`) is refused unread. The
loader nodes use (load_trusted_map) runs torch.jit.load only on bytes whose digest passed,
then `check_plausible`: a map whose scales are out of range, whose probed velocities exceed
VELOCITY_LIMIT_MULTIPLE × the robot's velocity limits, or whose f(x, 0) is not what its kind
promises is refused, trusted or not (a trusted digest says who made the file, not that it is sane).

The robot. A map is trained for one arm: its metadata `robot` records the profile's name and
`chain_hash()` (robot/profile.py) beside the joint names, in order. A loader that says which
robot it drives (`robot=`, a RobotProfile) refuses a map of another arm (another name, chain
or joint list) with one line naming both (RobotMismatchError). Maps saved before robot
profiles (the bundled ones) have `robot` absent: the Panda was the only arm then, so they
are taken as Panda maps, and `ActionMap.robot_info` says so.

Units. module(q, a_joy): q in rad (d,) or (B, d); a_joy the joystick action with
‖a_joy‖ <= max_action_norm. Inside, a = a_joy · action_scale, where action_scale is the
largest action the deployed decoder needed to reproduce the training data (the encoder's
max ‖g(x, ẋ)‖ for AE/SCN; for SCL, whose columns are orthonormalised, max ‖f(x, g)‖ — see
train.loop.deployed_actions), so a full joystick deflection spans the demonstrated speeds.
The output is joint motion per stride (rad per `stride` samples of `sample_period` s):
rad/s = output / (stride · sample_period).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import io
import json
import math
import os
import stat
import warnings
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from .. import __version__
from ..robot.profile import RobotProfile, default_profile, load_profile
from ..safety.model_check import FileBytes, check_model_bytes
from .lipschitz import strip_power_vectors
from .models import DECODERS, parameter_count

FORMAT_VERSION = 1
METADATA_NAME = "metadata.json"
# Maps without a robot record were saved when the Panda was the only arm the package drove.
LEGACY_ROBOT = "panda"
_OPTIONAL_FIELDS = {"robot"}  # absent in files saved before robot profiles
_ROBOT_KEYS = ("name", "chain_hash")
_DECODER_CLASS = {kind: cls.__name__ for kind, cls in DECODERS.items()}
# A model file larger than this is refused from its stat, unread (the bundled maps: ~0.3 MB).
MODEL_MAX_BYTES = 64 * 1024 * 1024

# Plausibility (check_plausible): what a map's metadata and outputs may be and still be a map
# of a real arm. Each bound is far outside anything trained here; inside them the velocity
# clamp is a second barrier, not the only one.
# velocity_scale / (stride · sample_period): rad/s of one normalised output unit (the bundled
# maps: 0.30). No arm joint moves 100 rad/s (Panda 2.6, UR 3.1); under 1e-6 rad/s a map never moves.
VELOCITY_UNIT_RANGE = (1e-6, 100.0)
# The decoder's input per unit of stick: the encoder's actions lie in (-1, 1)^n (norm <= √n)
# for AE/SCN; SCL's is the norm of normalised outputs (bundled: 0.9–9.1).
ACTION_SCALE_RANGE = (1e-6, 1e3)
MAX_ACTION_NORM_RANGE = (1e-6, 10.0)  # the stick lies in [-1, 1]^n: norm <= √n (10: n up to 100)
STRIDE_SECONDS_RANGE = (1e-4, 10.0)  # stride · sample_period: one finite difference of the data
# The probe's velocities may reach this multiple of a joint's velocity limit. Maps learn from
# demonstrations within the limits; over the whole joint box (far outside their data) the
# bundled maps reach 2.07 (SCN), so 5 leaves room for other maps and refuses absurd ones.
VELOCITY_LIMIT_MULTIPLE = 5.0
PROBE_STATES = 256  # states drawn uniformly within the position limits (a fixed seed: repeatable)
_PROBE_SEED = 27
_ODD_KINDS = ("scn", "scl")  # odd by construction: f(x, 0) = 0 exactly


class ModelFileError(ValueError):
    """A model file that must not be used; the message lists every problem, one a line."""

    def __init__(self, path: Path | str, problems: Sequence[str]) -> None:
        self.path = Path(path)
        self.problems = list(problems)
        super().__init__(f"invalid action-map file {self.path}:\n" + "\n".join(f"  - {p}" for p in problems))


class RobotMismatchError(ModelFileError):
    """A valid map of another robot: one line naming both (a node's FATAL line is this)."""

    def __init__(self, path: Path | str, line: str) -> None:
        self.path = Path(path)
        self.problems = [line]
        ValueError.__init__(self, line)


@dataclass(frozen=True)
class MapMetadata:
    kind: str  # "scn" | "scl" | "ae"
    joint_names: list[str]
    state_mean: list[float]  # rad, per joint: x_n = (q − mean) / std
    state_std: list[float]
    velocity_scale: float  # output = decoder output · velocity_scale (no shift: oddness survives)
    action_dim: int
    max_action_norm: float  # joystick actions are clipped to this norm
    action_scale: float  # a = a_joy · action_scale (max training action norm)
    sample_period: float  # s between samples of the training data
    stride: int  # samples per finite difference: rad/s = output / (stride · sample_period)
    lipschitz_target: float | None  # λ, None when training was unconstrained
    lipschitz_bound: float  # L (lipschitz.lipschitz_bound, normalised units)
    data_fingerprint: str
    training: dict[str, Any] = field(default_factory=dict)  # free-form: epochs, seed, ...
    # {"name", "chain_hash"} of the robot profile it was trained for (robot_record); None: no
    # record (saved before robot profiles, or not recorded): taken as a LEGACY_ROBOT map.
    robot: dict[str, str] | None = None
    library_version: str = ""  # filled by export_map
    parameter_count: int = 0  # decoder parameters, filled by export_map
    weights_sha256: str = ""  # filled by export_map
    format_version: int = FORMAT_VERSION

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), indent=2, sort_keys=True, allow_nan=False)


class DeployedMap(nn.Module):
    """forward(q, a_joy) -> joint motion per stride; q (d,) or (B, d), a_joy (n,) or (B, n)."""

    def __init__(
        self,
        decoder: nn.Module,
        state_mean: Tensor,
        state_std: Tensor,
        velocity_scale: float,
        action_scale: float,
    ) -> None:
        super().__init__()
        self.decoder = decoder
        self.register_buffer("state_mean", state_mean.float().clone())
        self.register_buffer("state_std", state_std.float().clone())
        self.register_buffer("velocity_scale", torch.tensor(float(velocity_scale)))
        self.register_buffer("action_scale", torch.tensor(float(action_scale)))

    def forward(self, q: Tensor, a: Tensor) -> Tensor:
        if q.dim() == 1:
            return self.batched(q.unsqueeze(0), a.unsqueeze(0)).squeeze(0)
        return self.batched(q, a)

    def batched(self, q: Tensor, a: Tensor) -> Tensor:
        x = (q.to(self.state_mean.dtype) - self.state_mean) / self.state_std
        return self.decoder.deploy(x, a.to(x.dtype) * self.action_scale) * self.velocity_scale


def robot_record(profile: RobotProfile) -> dict[str, str]:
    """What a map file records of the robot it was trained for (MapMetadata.robot)."""
    return {"name": profile.name, "chain_hash": profile.chain_hash()}


def weights_sha256(module: nn.Module) -> str:
    """SHA-256 over the state_dict: names, dtypes, shapes and bytes, in sorted-name order."""
    h = hashlib.sha256()
    for name, t in sorted(module.state_dict().items()):
        t = t.detach().cpu().contiguous()
        h.update(f"{name}|{t.dtype}|{tuple(t.shape)}|".encode())
        h.update(t.numpy().tobytes())
    return h.hexdigest()


def export_map(decoder: nn.Module, metadata: MapMetadata, path: Path | str) -> Path:
    """Write decoder + normalisation as one TorchScript file, then load it back to check it."""
    path = Path(path)
    kind = getattr(decoder, "kind", None)
    if kind != metadata.kind:
        raise ValueError(f"decoder is of kind {kind!r} but metadata says {metadata.kind!r}")
    deployed = copy.deepcopy(decoder).cpu().eval()
    strip_power_vectors(deployed)
    wrapper = DeployedMap(
        deployed,
        torch.tensor(metadata.state_mean),
        torch.tensor(metadata.state_std),
        metadata.velocity_scale,
        metadata.action_scale,
    )
    for p in wrapper.parameters():
        p.requires_grad_(False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        scripted = torch.jit.script(wrapper)
        meta = dataclasses.replace(
            metadata,
            library_version=__version__,
            parameter_count=parameter_count(deployed),
            weights_sha256=weights_sha256(scripted),
            format_version=FORMAT_VERSION,
        )
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.jit.save(scripted, str(path), _extra_files={METADATA_NAME: meta.to_json()})
    try:
        load_map(path, joint_names=None)
    except ModelFileError:
        path.unlink(missing_ok=True)
        raise
    return path


class ActionMap:
    """A loaded, validated map. Call it with numpy arrays: map(q (d,), a (n,)) -> (d,) per stride."""

    def __init__(
        self,
        module: torch.jit.ScriptModule,
        metadata: MapMetadata,
        path: Path | None = None,
        sha256: str | None = None,
        robot_info: str = "",
    ) -> None:
        self.module = module
        self.metadata = metadata
        self.path = path  # the file it was loaded from (symlinks resolved)
        self.sha256 = sha256  # of the file bytes it was loaded from
        self.robot_info = robot_info  # what the robot check found ("" when none was asked for)
        self.state_dim = len(metadata.joint_names)
        self.action_dim = metadata.action_dim
        self._per_second = 1.0 / (metadata.stride * metadata.sample_period)
        self._q = torch.zeros(self.state_dim)
        self._a = torch.zeros(self.action_dim)

    @property
    def kind(self) -> str:
        return self.metadata.kind

    @property
    def parameter_count(self) -> int:
        return self.metadata.parameter_count

    def clip_action(self, a: np.ndarray) -> np.ndarray:
        """Rescale a to norm max_action_norm when it is longer (direction kept)."""
        norm = float(np.linalg.norm(a))
        limit = self.metadata.max_action_norm
        return a * (limit / norm) if norm > limit else a

    def clip_actions(self, actions: np.ndarray) -> np.ndarray:
        """clip_action for each row of (B, n) actions."""
        norms = np.linalg.norm(actions, axis=1, keepdims=True)
        limit = self.metadata.max_action_norm
        return actions * np.where(norms > limit, limit / np.maximum(norms, 1e-300), 1.0)

    def __call__(self, q: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Joint motion per stride (rad) for state q (rad) and joystick action a (clipped to the max norm)."""
        q = np.asarray(q, dtype=np.float64)
        a = np.asarray(a, dtype=np.float64)
        if q.shape != (self.state_dim,) or a.shape != (self.action_dim,):
            raise ValueError(
                f"expected q of shape ({self.state_dim},) and a of shape ({self.action_dim},), "
                f"got {q.shape} and {a.shape}"
            )
        if not (np.isfinite(q).all() and np.isfinite(a).all()):
            raise ValueError("q and a must be finite")
        self._q.copy_(torch.from_numpy(q))
        self._a.copy_(torch.from_numpy(self.clip_action(a)))
        with torch.inference_mode():
            out = self.module(self._q, self._a)
        return out.numpy().astype(np.float64)

    def joint_velocity(self, q: np.ndarray, a: np.ndarray) -> np.ndarray:
        """The same motion in rad/s: per-stride output / (stride · sample_period)."""
        return self(q, a) * self._per_second

    def batch(self, q: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Per-stride motion for (B, d) states and (B, n) actions (no clipping), for experiments."""
        with torch.inference_mode():
            out = self.module(
                torch.as_tensor(q, dtype=torch.float32), torch.as_tensor(a, dtype=torch.float32)
            )
        return out.numpy().astype(np.float64)


# ---------------------------------------------------------------- loading and validation


# The loaders' default `joint_names`: the default arm's (the Panda's), looked up at load time.
DEFAULT_JOINTS: tuple[str, ...] = ("<the default arm's joints>",)


def load_map(
    path: Path | str, joint_names: Sequence[str] | None = DEFAULT_JOINTS, *,
    robot: RobotProfile | None = None, driver: str = "the loader", max_bytes: int = MODEL_MAX_BYTES,
) -> ActionMap:
    """Load and validate a model file; joint_names=None skips the joint-name check.

    `robot`: the profile the caller drives; the map must have been trained for it (its
    record, or none for a Panda: check_robot), and `joint_names` is then not used. `driver`
    names the caller in a refusal ("this mapper").

    The file is read once and everything (archive check, TorchScript module, metadata.json)
    comes from those bytes. To load only a trusted file use
    safety.model_check.load_trusted_map, which checks the digest of the same bytes.
    """
    try:
        raw = read_model_file(path, max_bytes)
    except FileNotFoundError as err:
        raise ModelFileError(path, ["file does not exist"]) from err
    return load_map_bytes(raw.data, raw.real_path, joint_names, robot=robot, driver=driver)


def read_model_file(path: Path | str, max_bytes: int = MODEL_MAX_BYTES) -> FileBytes:
    """The bytes of a model file, read once; stat-ed first so that a folder, a non-file or a
    file over `max_bytes` is refused (ModelFileError) before a byte of it is read.

    FileNotFoundError when nothing is there. The open descriptor is checked again (the path
    may have been swapped since the stat) and at most max_bytes + 1 bytes are read.
    """
    path = Path(path)
    try:
        _refuse_by_stat(path, os.stat(path), max_bytes)
        # O_NONBLOCK: a FIFO swapped in since the stat must not hang the open (refused below).
        f = open(path, "rb", opener=lambda p, flags: os.open(p, flags | os.O_NONBLOCK))  # noqa: SIM115
    except (FileNotFoundError, NotADirectoryError) as err:
        raise FileNotFoundError(f"model file {path} does not exist") from err
    except IsADirectoryError as err:  # swapped for a folder since the stat
        raise ModelFileError(path, ["is a directory, not a model file"]) from err
    with f:
        _refuse_by_stat(path, os.fstat(f.fileno()), max_bytes)
        real = _descriptor_path(f.fileno(), path)
        data = f.read(max_bytes + 1)
    if len(data) > max_bytes:  # grew while it was read
        raise ModelFileError(path, [_too_big(len(data), max_bytes)])
    return FileBytes(data, path, real)


def _refuse_by_stat(path: Path, st: os.stat_result, max_bytes: int) -> None:
    if stat.S_ISDIR(st.st_mode):
        raise ModelFileError(path, ["is a directory, not a model file"])
    if not stat.S_ISREG(st.st_mode):
        raise ModelFileError(path, ["not a regular file"])
    if st.st_size > max_bytes:
        raise ModelFileError(path, [_too_big(st.st_size, max_bytes)])


def _too_big(size: int, max_bytes: int) -> str:
    return (f"file is {size} bytes, over the limit of {max_bytes} (model_max_bytes); "
            "refused without reading it")


def _descriptor_path(fd: int, path: Path) -> Path:
    """The real path of the open file (/proc/self/fd), the name resolved where there is no procfs."""
    try:
        return Path(os.readlink(f"/proc/self/fd/{fd}"))
    except OSError:
        return path.resolve()


def load_map_bytes(
    data: bytes, path: Path | str, joint_names: Sequence[str] | None = DEFAULT_JOINTS, *,
    robot: RobotProfile | None = None, driver: str = "the loader",
) -> ActionMap:
    """Load and validate a map from the bytes of a model file; `path` names it in errors.

    torch.jit.load reads the module AND the metadata.json extra file from these bytes
    (an in-memory buffer), never from the file system.
    """
    path = Path(path)
    data = bytes(data)
    if joint_names is DEFAULT_JOINTS:
        joint_names = default_profile().arm_joints
    problem = _archive_problem(data)
    if problem:
        raise ModelFileError(path, [problem])
    extra = {METADATA_NAME: ""}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            module = torch.jit.load(io.BytesIO(data), map_location="cpu", _extra_files=extra)
    except Exception as err:  # noqa: BLE001 - any failure to load means an unusable file
        raise ModelFileError(path, [f"torch.jit.load failed: {str(err).splitlines()[0]}"]) from err
    module.eval()

    problems: list[str] = []
    meta = _parse_metadata(extra[METADATA_NAME], problems)
    _check_module(module, meta, problems)
    names_checked = meta is not None and robot is None and joint_names is not None  # check_robot does it
    if names_checked and list(joint_names) != meta.joint_names:
        problems.append(f"joint names {meta.joint_names} do not match the robot's {list(joint_names)}")
    if problems:
        raise ModelFileError(path, problems)
    info = check_robot(meta, robot, path, driver) if robot is not None else ""
    return ActionMap(module, meta, path, sha256=hashlib.sha256(data).hexdigest(), robot_info=info)


def check_robot(meta: MapMetadata, robot: RobotProfile, path: Path | str, driver: str = "the loader") -> str:
    """What the map's robot record says, if it is `robot`'s; else RobotMismatchError, one line.

    The same robot: the same profile name, chain hash and joint names (in order). A map with
    no record is a LEGACY_ROBOT map whose chain is the one `robot` has, if it is that robot.
    """
    record = meta.robot
    legacy = record is None
    name = LEGACY_ROBOT if legacy else record["name"]
    chain = robot.chain_hash()
    same = (name == robot.name and list(robot.arm_joints) == meta.joint_names
            and (legacy or record["chain_hash"] == chain))
    if not same:
        # The chain hashes when the names agree (a re-measured arm), every joint when only they differ.
        chains = (None, None) if legacy or name != robot.name else (record["chain_hash"], chain)
        full = chains[0] == chains[1] and name == robot.name
        note = "; no robot record: saved before robot profiles" if legacy else ""
        theirs = _robot_text(name, meta.joint_names, chains[0], note, full)
        ours = _robot_text(robot.name, robot.arm_joints, chains[1], full=full)
        raise RobotMismatchError(path, f"map {Path(path).name} was trained for {theirs}, "
                                       f"{driver} drives {ours}: refusing it")
    if legacy:
        return (f"no robot record (saved before robot profiles): taken as a {LEGACY_ROBOT} map, "
                f"its {len(meta.joint_names)} joint names match")
    return f"trained for {name} (chain {chain}, {len(meta.joint_names)} joints): matches"


def _robot_text(name: str, joints: Sequence[str], chain: str | None = None, note: str = "",
                full: bool = False) -> str:
    """`ur5 (6 joints: shoulder_pan_joint…wrist_3_joint)`, with the chain hash when given."""
    listed = ", ".join(joints) if full or len(joints) < 3 else f"{joints[0]}…{joints[-1]}"
    shown = f"{len(joints)} joint{'s' if len(joints) != 1 else ''}: {listed}"
    return f"{name} ({shown}{f', chain {chain}' if chain else ''}{note})"


def _archive_problem(data: bytes) -> str | None:
    head = data[:4]
    if head[:1] == b"\x80":
        return (
            "this is a pickle file, not a TorchScript archive; pickles are never loaded (they can run code)"
        )
    buffer = io.BytesIO(data)
    if head != b"PK\x03\x04" or not zipfile.is_zipfile(buffer):
        return "not a TorchScript archive (not a zip file)"
    try:
        with zipfile.ZipFile(buffer) as z:
            names = {n.split("/", 1)[-1] for n in z.namelist()}
    except zipfile.BadZipFile as err:
        return f"not a TorchScript archive (broken zip file: {err})"
    if "constants.pkl" not in names or "code" not in {n.split("/", 1)[0] for n in names}:
        if "data.pkl" in names:
            return "this is a torch.save() checkpoint, not a TorchScript model; export maps with export_map"
        return "zip file without TorchScript code/constants: not a TorchScript model"
    return None


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _parse_metadata(raw: bytes | str, problems: list[str]) -> MapMetadata | None:
    """MapMetadata from the JSON, or None; appends one line per problem found."""
    if not raw:
        problems.append(f"metadata missing: no {METADATA_NAME} in the archive")
        return None
    try:
        data = json.loads(raw)
    except (ValueError, UnicodeDecodeError) as err:
        problems.append(f"{METADATA_NAME} is not valid JSON: {err}")
        return None
    if not isinstance(data, dict):
        problems.append(f"{METADATA_NAME} must hold a JSON object, got {type(data).__name__}")
        return None
    fields = {f.name for f in dataclasses.fields(MapMetadata)}
    before = len(problems)
    for name in sorted(fields - data.keys() - _OPTIONAL_FIELDS):
        problems.append(f"metadata field {name!r} missing")
    for name in sorted(data.keys() - fields):
        problems.append(f"unknown metadata field {name!r}")

    def check(name: str, ok: bool, want: str) -> None:
        if name in data and not ok:
            problems.append(f"metadata {name!r} must be {want}, got {data[name]!r}")

    def positive(name: str) -> bool:
        v = data.get(name)
        return _is_number(v) and math.isfinite(v) and v > 0

    def finite_list(name: str) -> bool:
        v = data.get(name)
        return isinstance(v, list) and all(_is_number(e) and math.isfinite(e) for e in v)

    names = data.get("joint_names")
    names_ok = isinstance(names, list) and len(names) > 0 and all(isinstance(n, str) for n in names)
    check("joint_names", names_ok and len(set(names)) == len(names), "a non-empty list of distinct strings")
    check("kind", data.get("kind") in DECODERS, f"one of {sorted(DECODERS)}")
    for name in ("state_mean", "state_std"):
        check(name, finite_list(name), "a list of finite numbers")
        if names_ok and finite_list(name) and len(data[name]) != len(names):
            problems.append(f"metadata {name!r} has {len(data[name])} entries for {len(names)} joints")
    if finite_list("state_std"):
        check("state_std", all(v > 0 for v in data["state_std"]), "positive")
    for name in ("velocity_scale", "max_action_norm", "action_scale", "sample_period"):
        check(name, positive(name), "a finite number > 0")
    for name in ("action_dim", "stride", "parameter_count"):
        check(name, _is_int(data.get(name)) and data[name] > 0, "an integer > 0")
    check(
        "lipschitz_target",
        data.get("lipschitz_target") is None or positive("lipschitz_target"),
        "null or a finite number > 0",
    )
    lb = data.get("lipschitz_bound")
    check("lipschitz_bound", _is_number(lb) and math.isfinite(lb) and lb >= 0, "a finite number >= 0")
    for name in ("data_fingerprint", "library_version"):
        check(name, isinstance(data.get(name), str), "a string")
    sha = data.get("weights_sha256")
    check(
        "weights_sha256",
        isinstance(sha, str) and len(sha) == 64 and all(c in "0123456789abcdef" for c in sha),
        "64 lowercase hex digits",
    )
    check("training", isinstance(data.get("training"), dict), "a JSON object")
    check("robot", _robot_record_ok(data.get("robot")),
          'null or {"name": a profile name, "chain_hash": 16 lowercase hex digits}')
    check("format_version", data.get("format_version") == FORMAT_VERSION, f"{FORMAT_VERSION}")
    if len(problems) > before:
        return None
    return MapMetadata(**data)


def _robot_record_ok(record: Any) -> bool:
    if record is None:
        return True
    if not isinstance(record, dict) or sorted(record) != sorted(_ROBOT_KEYS):
        return False
    name, chain = record["name"], record["chain_hash"]
    return (isinstance(name, str) and bool(name.strip()) and isinstance(chain, str) and len(chain) == 16
            and all(c in "0123456789abcdef" for c in chain))


def _check_module(module: torch.jit.ScriptModule, meta: MapMetadata | None, problems: list[str]) -> None:
    """Weights finite and hashed as recorded, buffers agree with the metadata, probe forward sane."""
    state = module.state_dict()
    for name, t in state.items():
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            problems.append(f"weight {name!r} has non-finite values (NaN/Inf)")
    decoder = getattr(module, "decoder", None)
    if decoder is None or any(k not in state for k in ("state_mean", "state_std", "velocity_scale")):
        problems.append("module is not an exported action map (no decoder / normalisation buffers)")
        return
    if meta is None:
        return
    if weights_sha256(module) != meta.weights_sha256:
        problems.append(
            "weights SHA-256 does not match metadata 'weights_sha256' (file altered or corrupted)"
        )
    if decoder.original_name != _DECODER_CLASS[meta.kind]:
        problems.append(
            f"decoder is {decoder.original_name}, metadata kind {meta.kind!r} needs "
            f"{_DECODER_CLASS[meta.kind]}"
        )
    count = sum(p.numel() for p in decoder.parameters())
    if count != meta.parameter_count:
        problems.append(
            f"decoder has {count} parameters, metadata 'parameter_count' says {meta.parameter_count}"
        )
    for name in ("state_mean", "state_std", "velocity_scale", "action_scale"):
        recorded = torch.tensor(getattr(meta, name), dtype=torch.float64)
        stored = state[name].double() if name in state else None
        if (
            stored is None
            or stored.shape != recorded.shape
            or not torch.allclose(stored, recorded, rtol=1e-6)
        ):
            problems.append(f"module buffer {name!r} does not agree with metadata")
    d, n = len(meta.joint_names), meta.action_dim
    for q, a, want in (
        (torch.zeros(d), torch.zeros(n), (d,)),
        (torch.tensor(meta.state_mean, dtype=torch.float32), torch.ones(n) / math.sqrt(n), (d,)),
        (torch.zeros(2, d), torch.ones(2, n) / math.sqrt(n), (2, d)),
    ):
        try:
            with torch.inference_mode():
                out = module(q, a)
        except Exception as err:  # noqa: BLE001 - any failure is a problem to report
            problems.append(
                f"probe forward with q{tuple(q.shape)}, a{tuple(a.shape)} failed: "
                f"{str(err).strip().splitlines()[-1]}"
            )
            return
        if tuple(out.shape) != want:
            problems.append(
                f"probe forward with q{tuple(q.shape)}, a{tuple(a.shape)} gave shape "
                f"{tuple(out.shape)}, expected {want}"
            )
            return
        if not bool(torch.isfinite(out).all()):
            problems.append(f"probe forward with q{tuple(q.shape)}, a{tuple(a.shape)} gave non-finite values")
            return


# ---------------------------------------------------------------- plausibility


def check_plausible(amap: ActionMap, robot: RobotProfile | None = None) -> float:
    """The largest |velocity| / velocity limit over the probe; ModelFileError if implausible.

    A map must be what its metadata claims, for the robot it drives (`robot`, else the one its
    file records; no record: a LEGACY_ROBOT map): its scales finite and within the *_RANGE
    bounds above, and over PROBE_STATES states within the position limits and actions on the
    action-norm sphere, every commanded velocity within VELOCITY_LIMIT_MULTIPLE × the joint's
    limit; at a = 0, SCN and SCL give exactly 0 (odd by construction). AE promises nothing at
    a = 0: the mapper subtracts f(x, 0) (zero_offset, MapCommand), so what it commands,
    f(x, a) − f(x, 0), is what is bounded, and f(x, 0) itself — commanded at rest when
    zero_offset is off — must be within the same bound as any velocity: that is its tolerance.
    """
    problems = _scale_problems(amap.metadata)
    if problems:
        raise ModelFileError(amap.path or "?", problems)
    profile = robot or _recorded_robot(amap)
    ratio, problems = _probe(amap, profile)
    if problems:
        raise ModelFileError(amap.path or "?", problems)
    return ratio


def _scale_problems(meta: MapMetadata) -> list[str]:
    stride_s = meta.stride * meta.sample_period
    checks = (
        ("velocity_scale / (stride · sample_period) (rad/s)", meta.velocity_scale / stride_s,
         VELOCITY_UNIT_RANGE),
        ("action_scale", meta.action_scale, ACTION_SCALE_RANGE),
        ("max_action_norm", meta.max_action_norm, MAX_ACTION_NORM_RANGE),
        ("stride · sample_period (s)", stride_s, STRIDE_SECONDS_RANGE),
    )
    return [f"implausible metadata: {name} = {value:.6g} is outside [{lo:g}, {hi:g}]"
            for name, value, (lo, hi) in checks if not (math.isfinite(value) and lo <= value <= hi)]


def _recorded_robot(amap: ActionMap) -> RobotProfile:
    """The profile the map's file names (LEGACY_ROBOT without a record), its joints the map's."""
    record = amap.metadata.robot
    name = LEGACY_ROBOT if record is None else record["name"]
    try:
        profile = load_profile(name)
    except (ValueError, OSError) as err:
        problem = f"cannot check the map against its robot {name!r}: {err}"
        raise ModelFileError(amap.path or "?", [problem]) from err
    if list(profile.arm_joints) != amap.metadata.joint_names:
        raise ModelFileError(amap.path or "?", [f"joint names {amap.metadata.joint_names} are not those of "
                                                f"its robot {name} {list(profile.arm_joints)}"])
    return profile


def _probe_inputs(meta: MapMetadata, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """States uniform within the position limits; actions of norm max_action_norm (random directions,
    plus ± each axis)."""
    rng = np.random.default_rng(_PROBE_SEED)
    n = meta.action_dim
    q = rng.uniform(lower, upper, size=(PROBE_STATES, lower.size))
    directions = rng.standard_normal((PROBE_STATES, n))
    axes = np.concatenate([np.eye(n), -np.eye(n)])
    directions[: len(axes)] = axes[:PROBE_STATES]
    a = directions / np.linalg.norm(directions, axis=1, keepdims=True) * meta.max_action_norm
    return q, a


def _probe(amap: ActionMap, robot: RobotProfile) -> tuple[float, list[str]]:
    """(largest velocity/limit ratio, problems) over the probe inputs."""
    meta = amap.metadata
    limits = robot.joint_limits()
    # A continuous joint has no finite bound: probe one turn either way.
    lower = np.where(np.isfinite(limits.lower), limits.lower, -math.pi)
    upper = np.where(np.isfinite(limits.upper), limits.upper, math.pi)
    q, a = _probe_inputs(meta, lower, upper)
    per_second = 1.0 / (meta.stride * meta.sample_period)
    with np.errstate(all="ignore"):
        moving = amap.batch(q, a) * per_second
        resting = amap.batch(q, np.zeros_like(a)) * per_second
    commanded = moving - resting if meta.kind not in _ODD_KINDS else moving
    problems: list[str] = []
    ratio = _limit_ratio(commanded, limits.velocity)
    if not ratio <= VELOCITY_LIMIT_MULTIPLE:
        problems.append(f"implausible map: at actions of norm {meta.max_action_norm:g} within {robot.name}'s "
                        f"position limits it commands {ratio:.3g} × a joint's velocity limit "
                        f"(allowed: {VELOCITY_LIMIT_MULTIPLE:g} ×)")
    rest = float(np.max(np.abs(resting))) if resting.size else 0.0
    rest_ratio = _limit_ratio(resting, limits.velocity)
    if meta.kind in _ODD_KINDS and rest != 0.0:
        problems.append(f"implausible {meta.kind.upper()} map: f(x, 0) is not 0 (up to {rest:.3g} rad/s); "
                        "the kind is odd by construction, so its weights are not what the kind says")
    elif meta.kind not in _ODD_KINDS and not rest_ratio <= VELOCITY_LIMIT_MULTIPLE:
        problems.append(f"implausible {meta.kind.upper()} map: f(x, 0) reaches "
                        f"{rest_ratio:.3g} × a joint's velocity limit "
                        f"(allowed: {VELOCITY_LIMIT_MULTIPLE:g} ×, commanded at rest with zero_offset off)")
    return ratio, problems


def _limit_ratio(velocity: np.ndarray, limit: np.ndarray) -> float:
    """max |v_j| / limit_j; inf for a non-finite velocity."""
    if not np.isfinite(velocity).all():
        return math.inf
    return float(np.max(np.abs(velocity) / limit)) if velocity.size else 0.0


@dataclass(frozen=True)
class TrustedMap:
    map: ActionMap
    sha256: str  # of the file bytes that were checked and loaded
    trusted_by: str  # "<real path of the list> (<name in it>)", or "" when not verified
    real_path: Path  # the file the bytes came from (symlinks resolved)
    limit_ratio: float | None = None  # check_plausible's largest velocity/limit; None: not checked


def load_trusted_map(
    path: Path | str,
    joint_names: Sequence[str] | None,
    *,
    verify: bool = True,
    manifest: Path | str | None = None,
    allow_list: Path | str | None = None,
    robot: RobotProfile | None = None,
    driver: str = "the loader",
    max_bytes: int = MODEL_MAX_BYTES,
    plausibility: bool = True,
) -> TrustedMap:
    """Read the model file once, check the digest of those bytes, load the map from them.

    Raises ModelCheckError (untrusted), FileNotFoundError (missing) or ModelFileError
    (a folder, a non-file or a file over `max_bytes`, refused from its stat unread; not a
    valid map; an implausible one: check_plausible; RobotMismatchError: a map of another robot
    than `robot`). torch.jit.load runs only on bytes whose digest passed. `verify=False`
    skips the digest check (development only; the caller says so loudly: loading then runs
    the file's code) but still loads from one read; `plausibility=False` skips check_plausible.
    """
    model = read_model_file(path, max_bytes)
    digest, source = check_model_bytes(model, manifest, allow_list) if verify else (model.sha256, "")
    amap = load_map_bytes(model.data, model.real_path, joint_names=joint_names, robot=robot, driver=driver)
    ratio = check_plausible(amap, robot) if plausibility else None
    return TrustedMap(amap, digest, source, model.real_path, ratio)


def load_node_map(
    path: str, params: dict, logger, joint_names: Sequence[str] = DEFAULT_JOINTS,
    robot: RobotProfile | None = None, driver: str = "this node",
) -> ActionMap:
    """How a node loads its map: `load_trusted_map` with the node's `verify_model`,
    `model_manifest`, `model_allow_list`, `model_max_bytes` and `map_plausibility_check`
    parameters (the last two default to MODEL_MAX_BYTES and on for a node without them),
    logging what was trusted (the real path, the digest, the list) or, loudly, that nothing
    was checked; with `robot`, what the robot check found (a map of another robot raises
    RobotMismatchError)."""
    verify = params["verify_model"]
    plausibility = params.get("map_plausibility_check", True)
    if not verify:
        logger.error(f"MODEL CHECK OFF (verify_model: false): loading {path} without checking its SHA-256. "
                     "A model file is code: torch.jit.load runs the file's code (e.g. a __setstate__) "
                     "as it loads it. Do this only for development.")
    if not plausibility:
        logger.error(f"MAP PLAUSIBILITY CHECK OFF (map_plausibility_check: false): {path}'s scales and "
                     "velocities are not checked; the velocity clamp is the only barrier. Development only.")
    trusted = load_trusted_map(path, joint_names, verify=verify, manifest=params["model_manifest"] or None,
                               allow_list=params["model_allow_list"] or None, robot=robot, driver=driver,
                               max_bytes=params.get("model_max_bytes", MODEL_MAX_BYTES),
                               plausibility=plausibility)
    if verify:
        given = f" (given as {path})" if str(trusted.real_path) != path else ""
        logger.info(f"model {trusted.real_path} sha256 {trusted.sha256[:16]}... trusted by "
                    f"{trusted.trusted_by}{given}")
    if trusted.limit_ratio is not None:
        logger.info(f"model {trusted.real_path.name} plausible: at most {trusted.limit_ratio:.3g} × the "
                    f"velocity limits over the probe (allowed {VELOCITY_LIMIT_MULTIPLE:g} ×), f(x, 0) as its "
                    "kind promises")
    if robot is not None:
        logger.info(f"model {trusted.real_path.name} for robot {robot.name}: {trusted.map.robot_info}")
    return trusted.map
