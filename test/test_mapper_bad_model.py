"""A malformed model file makes `mapper` exit with a clear message and a non-zero code."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fault_support import process_env
from ros_graph import next_domain_id


def _run_mapper(model: Path) -> subprocess.CompletedProcess:
    env = process_env(next_domain_id())
    return subprocess.run(
        [sys.executable, "-m", "actionmap_teleop.nodes.mapper", "--ros-args", "-p", f"model:={model}"],
        capture_output=True, text=True, timeout=120, env=env,
    )


def _not_a_zip(path: Path) -> Path:
    path.write_bytes(b"definitely not a TorchScript archive")
    return path


def _zip_without_model(path: Path) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("archive/data.pkl", b"\x80\x04N.")
    return path


@pytest.mark.parametrize("make_bad", [_not_a_zip, _zip_without_model])
def test_malformed_model_exits_nonzero_with_reason(tmp_path: Path, make_bad) -> None:
    result = _run_mapper(make_bad(tmp_path / "bad.pt"))
    assert result.returncode != 0
    log = result.stdout + result.stderr
    assert "cannot start" in log and "bad.pt" in log, log
    assert "Traceback" not in log, log


def test_missing_model_exits_nonzero(tmp_path: Path) -> None:
    result = _run_mapper(tmp_path / "missing.pt")
    assert result.returncode != 0
    assert "missing.pt" in result.stdout + result.stderr
