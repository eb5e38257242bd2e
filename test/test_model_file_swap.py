"""A model file swapped (or a symlink retargeted) after it was read never changes what is loaded.

The check and the load must use the same bytes: the file is read once, hashed, and the map
(module and metadata.json) loaded from those bytes. The swap is done at the file-system
level at the worst moment: right after the first open of the trusted path is closed, i.e.
after its bytes were read and before anything could open it again. Code that checks the
path and then opens it again (the old check_model_file + load_map) loads the untrusted AE
map here while the log says the file was trusted; these tests fail on it.
"""

from __future__ import annotations

import builtins
import hashlib
import io
import json
import os
from pathlib import Path

import pytest
from ros_graph import RosGraph

from actionmap_teleop.maps.model_file import load_trusted_map, weights_sha256
from actionmap_teleop.nodes.mapper import MapperNode
from actionmap_teleop.nodes.sim_user import SimUserNode
from actionmap_teleop.resources import model_file
from actionmap_teleop.safety.model_check import ModelCheckError


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class _CloseHook:
    """File object proxy that runs `after` once the real file is closed."""

    def __init__(self, f, after) -> None:
        self._f, self._after = f, after

    def __getattr__(self, name):
        return getattr(self._f, name)

    def __iter__(self):
        return iter(self._f)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._f.close()
        self._after()


class SwapAfterFirstRead:
    """Runs `swap` once, right after the first open() of `watched` is closed again."""

    def __init__(self, monkeypatch, watched: Path, swap) -> None:
        self.watched = os.path.abspath(watched)
        self.swap = swap
        self.opens = 0
        self.swapped = False
        real_open = builtins.open

        def hooked_open(file, *args, **kwargs):
            f = real_open(file, *args, **kwargs)
            if isinstance(file, str | os.PathLike) and os.path.abspath(file) == self.watched:
                self.opens += 1
                if not self.swapped:
                    return _CloseHook(f, self._swap_once)
            return f

        monkeypatch.setattr(builtins, "open", hooked_open)
        monkeypatch.setattr(io, "open", hooked_open)  # pathlib's Path.open goes through io.open

    def _swap_once(self) -> None:
        if not self.swapped:
            self.swapped = True
            self.swap()


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    """A trusted SCN copy, an untrusted AE copy and a manifest that trusts only the SCN bytes."""
    scn = tmp_path / "trusted.pt"
    scn.write_bytes(model_file("scn.pt").read_bytes())
    ae = tmp_path / "untrusted_ae.pt"
    ae.write_bytes(model_file("ae.pt").read_bytes())
    manifest = tmp_path / "MANIFEST.json"
    manifest.write_text(json.dumps({"format": 1, "files": {"scn.pt": {"sha256": digest(scn.read_bytes())}}}))
    return {"scn": scn, "ae": ae, "manifest": manifest}


def expected_scn(files) -> tuple[str, str]:
    """(file digest, weights digest) of the trusted SCN map."""
    trusted = load_trusted_map(files["scn"], None, manifest=files["manifest"])
    return trusted.sha256, weights_sha256(trusted.map.module)


def test_the_untrusted_map_is_refused(files) -> None:
    with pytest.raises(ModelCheckError, match="refusing to load"):
        load_trusted_map(files["ae"], None, manifest=files["manifest"])


def test_swap_after_the_read_does_not_change_what_was_loaded(files, monkeypatch) -> None:
    file_sha, weights_sha = expected_scn(files)
    ae_sha = digest(files["ae"].read_bytes())
    hook = SwapAfterFirstRead(monkeypatch, files["scn"], lambda: os.replace(files["ae"], files["scn"]))
    trusted = load_trusted_map(files["scn"], None, manifest=files["manifest"])
    assert hook.swapped and digest(files["scn"].read_bytes()) == ae_sha  # the AE really is there now
    assert hook.opens == 2  # our read, and the check just above; the load opened nothing
    amap = trusted.map
    assert amap.kind == "scn" and amap.metadata.kind == "scn"
    assert trusted.sha256 == amap.sha256 == file_sha
    assert weights_sha256(amap.module) == weights_sha == amap.metadata.weights_sha256


def test_retargeting_a_symlink_after_the_read_does_not_change_what_was_loaded(files, monkeypatch,
                                                                             tmp_path) -> None:
    file_sha, weights_sha = expected_scn(files)
    link = tmp_path / "current.pt"
    link.symlink_to(files["scn"])

    def retarget() -> None:
        new = tmp_path / "current.pt.new"
        new.symlink_to(files["ae"])
        os.replace(new, link)

    hook = SwapAfterFirstRead(monkeypatch, link, retarget)
    trusted = load_trusted_map(link, None, manifest=files["manifest"])
    assert hook.swapped and link.resolve() == files["ae"].resolve()
    assert trusted.real_path == files["scn"].resolve() == trusted.map.path  # the real file, not the link
    assert trusted.map.kind == "scn" and trusted.sha256 == file_sha
    assert weights_sha256(trusted.map.module) == weights_sha


def test_a_symlinked_manifest_is_reported_by_its_real_path(files, tmp_path) -> None:
    link = tmp_path / "trust.json"
    link.symlink_to(files["manifest"])
    trusted = load_trusted_map(files["scn"], None, manifest=link)
    assert trusted.trusted_by.startswith(f"{files['manifest'].resolve()} ")


@pytest.mark.parametrize("node_class", [MapperNode, SimUserNode], ids=["mapper", "sim_user"])
@pytest.mark.parametrize("via", ["file", "symlink"])
def test_nodes_load_the_bytes_they_checked(files, monkeypatch, tmp_path, capfd, node_class, via) -> None:
    file_sha, weights_sha = expected_scn(files)
    path = files["scn"]
    if via == "symlink":
        path = tmp_path / "current.pt"
        path.symlink_to(files["scn"])
    swap = {"file": lambda: os.replace(files["ae"], files["scn"]),
            "symlink": lambda: (path.unlink(), path.symlink_to(files["ae"]))}[via]
    hook = SwapAfterFirstRead(monkeypatch, path, swap)
    with RosGraph() as g:
        node = g.add(node_class(context=g.context, overrides={
            "model": str(path), "model_manifest": str(files["manifest"])}))
        amap = node.map if node_class is MapperNode else node.user.policy.map
    assert hook.swapped
    assert amap.kind == "scn" and amap.sha256 == file_sha and weights_sha256(amap.module) == weights_sha
    err = capfd.readouterr().err
    real = files["scn"].resolve()
    assert f"model {real} sha256 {file_sha[:16]}... trusted by {files['manifest'].resolve()}" in err, err
    if via == "symlink":
        assert f"(given as {path})" in err, err
