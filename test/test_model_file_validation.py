"""Malformed model files are rejected with a ModelFileError that names every problem."""

import json
import math
import pickle

import pytest
import torch

from actionmap_teleop.maps.model_file import (
    METADATA_NAME,
    DeployedMap,
    MapMetadata,
    ModelFileError,
    export_map,
    load_map,
    weights_sha256,
)
from actionmap_teleop.maps.models import build_map
from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE

torch.set_num_threads(1)
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def metadata(kind: str = "ae") -> MapMetadata:
    return MapMetadata(
        kind=kind,
        joint_names=list(ARM_JOINTS),
        state_mean=list(READY_POSE),
        state_std=[0.3] * 7,
        velocity_scale=0.015,
        action_dim=2,
        max_action_norm=1.0,
        action_scale=0.8,
        sample_period=0.01,
        stride=3,
        lipschitz_target=None,
        lipschitz_bound=3.0,
        data_fingerprint="sha256:abc",
    )


@pytest.fixture
def good(tmp_path):
    """A valid file, and its module and metadata dict to corrupt."""
    torch.manual_seed(0)
    path = export_map(build_map("ae")[1], metadata(), tmp_path / "good.pt")
    extra = {METADATA_NAME: ""}
    module = torch.jit.load(str(path), _extra_files=extra)
    return path, module, json.loads(extra[METADATA_NAME])


def write(path, module, meta: dict | None):
    extra = {} if meta is None else {METADATA_NAME: json.dumps(meta)}
    torch.jit.save(module, str(path), _extra_files=extra)
    return path


def rejected(path, joint_names=ARM_JOINTS) -> str:
    with pytest.raises(ModelFileError) as info:
        load_map(path, joint_names)
    return str(info.value)


def test_the_good_file_loads(good):
    assert load_map(good[0]).kind == "ae"


def test_not_a_torchscript_file(tmp_path):
    assert "does not exist" in rejected(tmp_path / "absent.pt")
    pickle.dump({"weights": [1.0, 2.0]}, (tmp_path / "p.pt").open("wb"))
    assert "pickle" in rejected(tmp_path / "p.pt")
    torch.save({"w": torch.zeros(3)}, tmp_path / "ckpt.pt")
    assert "torch.save" in rejected(tmp_path / "ckpt.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a model at all")
    assert "not a zip" in rejected(tmp_path / "junk.pt")


def test_missing_or_incomplete_metadata(good, tmp_path):
    path, module, meta = good
    assert "metadata missing" in rejected(write(tmp_path / "m.pt", module, None))
    del meta["stride"]
    meta["velocity_scale"] = "fast"
    meta["state_std"] = [0.3] * 6
    meta["action_scale"] = math.inf
    msg = rejected(write(tmp_path / "m2.pt", module, meta))
    lines = msg.splitlines()[1:]
    assert len(lines) == 4, msg  # every problem, one a line
    assert "'stride' missing" in msg and "'velocity_scale'" in msg and "6 entries" in msg
    assert "'action_scale' must be a finite number" in msg


def test_wrong_joint_names(good):
    msg = rejected(good[0], joint_names=[f"arm_joint_{i}" for i in range(7)])
    assert "joint names" in msg and "arm_joint_0" in msg


def test_nan_weight_is_named(good, tmp_path):
    _, module, meta = good
    name = "decoder.net.2.weight"
    with torch.no_grad():
        dict(module.named_parameters())[name][0, 0] = math.nan
    meta["weights_sha256"] = weights_sha256(module)  # consistent hash: only the NaN is wrong
    msg = rejected(write(tmp_path / "nan.pt", module, meta))
    assert name in msg and "non-finite" in msg and "SHA-256" not in msg


def test_tampered_weights_or_hash(good, tmp_path):
    _, module, meta = good
    assert "SHA-256" in rejected(write(tmp_path / "sha.pt", module, {**meta, "weights_sha256": "0" * 64}))
    with torch.no_grad():
        dict(module.named_parameters())["decoder.net.0.bias"][0] += 1e-3
    assert "SHA-256" in rejected(write(tmp_path / "w.pt", module, meta))


def test_wrong_output_shape(tmp_path):
    _, dec = build_map("ae")
    dec.net[-1] = torch.nn.Linear(256, 6)  # six joints out for a seven-joint robot
    meta = metadata()
    module = torch.jit.script(
        DeployedMap(
            dec,
            torch.tensor(meta.state_mean),
            torch.tensor(meta.state_std),
            meta.velocity_scale,
            meta.action_scale,
        )
    )
    raw = json.loads(meta.to_json())
    raw.update(
        weights_sha256=weights_sha256(module),
        parameter_count=sum(p.numel() for p in dec.parameters()),
        library_version="0",
    )
    msg = rejected(write(tmp_path / "shape.pt", module, raw))
    assert "shape (6,), expected (7,)" in msg
    with pytest.raises(ModelFileError, match="shape"):
        export_map(dec, meta, tmp_path / "shape2.pt")  # export checks its own output too
    assert not (tmp_path / "shape2.pt").exists()


def test_metadata_disagreeing_with_the_module(good, tmp_path):
    _, module, meta = good
    meta["state_mean"] = [0.0] * 7
    meta["kind"] = "scn"
    meta["parameter_count"] = 5
    msg = rejected(write(tmp_path / "dis.pt", module, meta))
    assert "'state_mean' does not agree" in msg and "SCNDecoder" in msg and "parameter_count" in msg
