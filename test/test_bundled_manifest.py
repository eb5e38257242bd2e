"""models/MANIFEST.json lists every bundled map with the SHA-256 of its bytes, the `train`
command that made it and its metrics, and they agree with the files themselves: the Panda's
five in models/, another arm's SCN and AE in models/<robot>/ ("ur5/scn.pt"), trained for it."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest

from actionmap_teleop.cli.train import build_parser
from actionmap_teleop.data.demos import file_sha256
from actionmap_teleop.maps.model_file import load_map
from actionmap_teleop.robot.profile import load_profile

MODELS = Path(__file__).resolve().parents[1] / "models"
PANDA_MAPS = {"scn.pt": ("scn", False), "scn_loss.pt": ("scn", True), "scl.pt": ("scl", False),
              "ae.pt": ("ae", False), "ae_loss.pt": ("ae", True)}
ARMS = ("ur5", "ur10", "xarm7")
EXPECTED = PANDA_MAPS | {f"{arm}/{name}": PANDA_MAPS[name] for arm in ARMS for name in ("scn.pt", "ae.pt")}


@pytest.fixture(scope="module")
def manifest() -> dict:
    return json.loads((MODELS / "MANIFEST.json").read_text())


def test_manifest_covers_exactly_the_bundled_files(manifest):
    assert manifest["format"] == 1
    assert set(manifest["files"]) == set(EXPECTED) == {
        p.relative_to(MODELS).as_posix() for p in MODELS.rglob("*.pt")}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_entry_matches_its_file(manifest, name):
    entry = manifest["files"][name]
    path = MODELS / name
    assert entry["sha256"] == file_sha256(path)  # what the mapper's digest check relies on
    kind, odd = EXPECTED[name]
    assert (entry["kind"], entry["odd_loss"], entry["lipschitz"]) == (kind, odd, None)

    words = shlex.split(entry["command"])
    assert words[0] == "train"
    args = build_parser().parse_args(words[1:])  # the command is one `train` can run
    assert (args.map, args.odd_loss, args.lipschitz) == (kind, odd, None)
    assert Path(args.out).as_posix().endswith(f"models/{name}")
    arm = name.split("/")[0] if "/" in name else "panda"
    assert args.robot == arm
    assert args.data.startswith("scripted-cup")

    meta = load_map(path, robot=load_profile(arm)).metadata
    assert (meta.robot or {"name": "panda"})["name"] == arm  # the Panda's predate robot records
    assert meta.kind == kind and meta.training["odd_loss"] is odd
    assert (meta.training["epochs"], meta.training["seed"], meta.training["data"]) == (
        args.epochs, args.seed, args.data)
    m = entry["metrics"]
    assert m["parameter_count"] == meta.parameter_count
    assert m["lipschitz_bound"] == pytest.approx(meta.lipschitz_bound)
    assert m["val_loss"] == pytest.approx(meta.training["best_val_loss"])
    assert 0 < m["test_relative_error"] < 0.5, "a bundled map should reconstruct its demonstrations"
    if kind in ("scn", "scl"):
        assert m["oddness_residual"] == 0.0
