"""A `train` killed (SIGKILL) while it writes its files leaves no half-written file under a
final name, and the next run into the folder removes the ".train-*" temporaries it left;
an entry another live run holds is left alone (two trains may share a folder)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from train_support import smooth_demos, write_npz

from actionmap_teleop.cli.train import main
from actionmap_teleop.jobs.atomic import TEMP_PREFIX, scratch_dir

EXE = Path(sys.executable).with_name("train")


def train_args(data: str, out: Path, epochs: int = 2) -> list[str]:
    return ["--data", data, "--map", "scn", "--epochs", str(epochs), "--no-progress", "--threads", "1",
            "--out", str(out)]


def temporaries(folder: Path) -> list[Path]:
    return sorted(folder.glob(TEMP_PREFIX + "*"))


def kill_at_export(data: str, out: Path, timeout: float = 120.0) -> list[str]:
    """Start `train`, SIGKILL it the moment it says it exports; its stderr lines up to then."""
    proc = subprocess.Popen([str(EXE), *train_args(data, out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    lines: list[str] = []
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            line = proc.stderr.readline()
            if not line:
                break
            lines.append(line)
            if "exporting" in line:
                os.kill(proc.pid, signal.SIGKILL)
                break
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        proc.stderr.close()
    assert any("exporting" in line for line in lines), "".join(lines)
    return lines


def test_the_run_after_a_killed_export_cleans_up(tmp_path, capsys, record_property):
    data = write_npz(tmp_path / "demos.npz", smooth_demos(n_demos=4, samples=200))
    folder = tmp_path / "maps"
    folder.mkdir()
    out = folder / "m.pt"
    (folder / (TEMP_PREFIX + "oldrun")).mkdir()  # as a run killed mid-export before left it
    (folder / (TEMP_PREFIX + "oldrun") / "m.pt").write_bytes(b"half")
    kill_at_export(data, out)
    left = temporaries(folder)
    with capsys.disabled():
        print(f"\n[killed export] left {[p.name for p in left]}")
    report = folder / "m.report.json"
    assert not report.exists() or report.stat().st_size > 0
    assert main(train_args(data, out)) == 0
    err = capsys.readouterr().err
    assert temporaries(folder) == [], temporaries(folder)
    for stale in left:
        assert f"removed {stale}" in err, err
    assert json.loads(report.read_text())["model"] == "m.pt"
    record_property("observed", f"killed at export: {len(left)} temporaries left "
                                f"({', '.join(p.name for p in left)}); next run removed them, report valid")


def test_a_temporary_held_by_a_live_run_is_left_alone(tmp_path, capsys):
    data = write_npz(tmp_path / "demos.npz", smooth_demos(n_demos=4, samples=200))
    (tmp_path / (TEMP_PREFIX + "dead")).mkdir()
    with scratch_dir(tmp_path) as live:  # held (locked) as a concurrent run's export folder is
        (live / "m.pt").write_bytes(b"being written")
        assert main(train_args(data, tmp_path / "m.pt")) == 0
        assert temporaries(tmp_path) == [live]
        assert (live / "m.pt").read_bytes() == b"being written"
    assert temporaries(tmp_path) == []
    report = tmp_path / "m.report.json"
    assert report.stat().st_mode & 0o777 == (0o666 & ~_umask())  # as a plain open() makes it
    capsys.readouterr()


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
