"""Model files are loaded only when their SHA-256 is trusted (manifest or allow list)."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import pytest
from rcl_interfaces.msg import Log
from ros_graph import RosGraph

from actionmap_teleop.nodes.mapper import MapperNode
from actionmap_teleop.resources import model_file
from actionmap_teleop.safety.model_check import (
    ModelCheckError,
    bundled_manifest,
    check_model_file,
    read_digests,
    sha256_file,
)

MAPS = ("scn.pt", "scl.pt", "ae.pt")


def write_manifest(path: Path, files: dict[str, Path]) -> Path:
    doc = {"format": 1, "files": {n: {"sha256": sha256_file(p), "bytes": p.stat().st_size}
                                  for n, p in files.items()}}
    path.write_text(json.dumps(doc))
    return path


@pytest.fixture
def scn_copy(tmp_path: Path) -> Path:
    copy = tmp_path / "copy_of_scn.pt"
    copy.write_bytes(model_file("scn.pt").read_bytes())
    return copy


def test_sha256_is_of_the_file_bytes(scn_copy: Path) -> None:
    assert sha256_file(scn_copy) == hashlib.sha256(scn_copy.read_bytes()).hexdigest()


def test_manifest_trusts_by_digest_whatever_the_name(tmp_path: Path, scn_copy: Path) -> None:
    manifest = write_manifest(tmp_path / "MANIFEST.json", {"scn.pt": model_file("scn.pt")})
    digest, source = check_model_file(scn_copy, manifest)
    assert digest == sha256_file(scn_copy) and "scn.pt" in source


def test_tampered_file_is_refused(tmp_path: Path, scn_copy: Path) -> None:
    manifest = write_manifest(tmp_path / "MANIFEST.json", {"scn.pt": scn_copy})
    data = bytearray(scn_copy.read_bytes())
    data[len(data) // 2] ^= 0x01  # one bit anywhere in the archive
    scn_copy.write_bytes(bytes(data))
    with pytest.raises(ModelCheckError, match="refusing to load"):
        check_model_file(scn_copy, manifest)


@pytest.mark.parametrize("style", ["sha256sum", "json"])
def test_user_allow_list_adds_trust(tmp_path: Path, scn_copy: Path, style: str) -> None:
    manifest = write_manifest(tmp_path / "MANIFEST.json", {"ae.pt": model_file("ae.pt")})
    with pytest.raises(ModelCheckError):
        check_model_file(scn_copy, manifest)
    allow = tmp_path / "allow.txt"
    if style == "sha256sum":
        allow.write_text(f"# my maps\n\n{sha256_file(scn_copy)}  {scn_copy.name}\n")
    else:
        write_manifest(allow, {"mine.pt": scn_copy})
    _, source = check_model_file(scn_copy, manifest, allow)
    assert str(allow) in source


@pytest.mark.parametrize("text", ['{"format": 2, "files": {}}', '{"files": {"a.pt": {"sha256": "xyz"}}}',
                                  "{not json", "deadbeef  short.pt\n"])
def test_malformed_lists_are_errors(tmp_path: Path, scn_copy: Path, text: str) -> None:
    bad = tmp_path / "list"
    bad.write_text(text)
    with pytest.raises(ModelCheckError):
        read_digests(bad)


def test_missing_allow_list_is_an_error(tmp_path: Path, scn_copy: Path) -> None:
    manifest = write_manifest(tmp_path / "MANIFEST.json", {"scn.pt": scn_copy})
    with pytest.raises(FileNotFoundError, match="allow list"):
        check_model_file(scn_copy, manifest, tmp_path / "nope.txt")


def test_mapper_refuses_an_untrusted_model_and_loads_a_trusted_one(tmp_path: Path, scn_copy: Path) -> None:
    empty = tmp_path / "empty.json"
    empty.write_text('{"format": 1, "files": {}}')
    with RosGraph() as g, pytest.raises(ModelCheckError, match="copy_of_scn.pt"):
        MapperNode(context=g.context, overrides={"model": str(scn_copy), "model_manifest": str(empty)})
    allow = tmp_path / "allow.txt"
    allow.write_text(f"{sha256_file(scn_copy)}  copy_of_scn.pt\n")
    with RosGraph() as g:
        node = g.add(MapperNode(context=g.context, overrides={
            "model": str(scn_copy), "model_manifest": str(empty), "model_allow_list": str(allow)}))
        assert node.map.kind == "scn"


def test_turning_the_check_off_is_logged_loudly(tmp_path: Path, scn_copy: Path) -> None:
    empty = tmp_path / "empty.json"
    empty.write_text('{"format": 1, "files": {}}')
    with RosGraph() as g:
        logs: list[Log] = []
        g.node("log_probe").create_subscription(Log, "/rosout", logs.append, 100)
        g.add(MapperNode(context=g.context, overrides={
            "model": str(scn_copy), "model_manifest": str(empty), "verify_model": False}))
        assert g.spin_until(lambda: any("MODEL CHECK OFF" in m.msg for m in logs), 5.0)
        line = next(m for m in logs if "MODEL CHECK OFF" in m.msg)
        assert line.level == Log.ERROR and "copy_of_scn.pt" in line.msg


def test_teleop_refuses_untrusted_model_and_keeps_discovery_local(tmp_path: Path, scn_copy: Path,
                                                                   monkeypatch, capsys) -> None:
    from actionmap_teleop.cli.teleop import main

    allow = write_manifest(tmp_path / "allow.json", {"scn.pt": scn_copy})
    scn_copy.write_bytes(scn_copy.read_bytes() + b"\0")  # no longer the trusted bytes
    args = ["--model", str(scn_copy), "--allow-list", str(allow), "--duration", "1"]
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    assert main(args) == 1
    assert "refusing to load" in capsys.readouterr().err
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")  # the user's choice is kept
    assert main(args) == 1
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"


def test_bundled_maps_pass_the_bundled_manifest() -> None:
    manifest = bundled_manifest()
    if manifest is None:
        pytest.skip("models/MANIFEST.json is not there yet (written when the bundled maps are made)")
    for name in MAPS:
        check_model_file(model_file(name))
