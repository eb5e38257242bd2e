"""`evaluate` killed with SIGKILL half-way (two worker processes training) resumes from its cache:
the maps that finished are kept, the rest are trained by the next call, what a kill leaves behind
(temporary files, a model file without its record) is cleaned up or trained again, the orphaned
workers stop by themselves, and the run record lists both invocations."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import torch

from actionmap_teleop.cli.evaluate import main

torch.set_num_threads(1)
ROOT = Path(__file__).resolve().parents[1]
ARGS = ["regression", "--quick", "--data", "none", "--generated", "planar", "--epochs", "150",
        "--threads", "1", "--no-progress"]
MAPS = 5


def children(pid: int) -> set[int]:
    found = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        with contextlib.suppress(OSError):  # the thread ended meanwhile
            found |= {int(c) for c in (task / "children").read_text().split()}
    return found


def cached_records(cache: Path) -> list[str]:
    """The cache's map records: *.json but not the hidden temporary files of a write under way
    (pathlib's glob matches dotfiles: a kill during a write once left only `.train-…json`)."""
    return sorted(p.name for p in cache.glob("*.json") if not p.name.startswith("."))


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (OSError, IndexError):
        return False


def wait_for(condition, timeout: float, what: str, every: float = 0.1) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(every)


def test_a_killed_run_resumes_from_its_cache(tmp_path):
    cache = tmp_path / "runs" / "planar"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    driver = subprocess.Popen(
        [sys.executable, "-c", "import sys; from actionmap_teleop.cli.evaluate import main; sys.exit(main())",
         *ARGS, "--jobs", "2", "--out", str(tmp_path)], env=env, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: bool(cached_records(cache)) or driver.poll() is not None, 120,
                 "the first cached map")
        workers = children(driver.pid)
        os.kill(driver.pid, signal.SIGKILL)  # mid-run: the other worker is still training
        driver.wait(10)
    finally:
        if driver.poll() is None:
            driver.kill()
    assert driver.returncode == -signal.SIGKILL, driver.stderr.read()
    wait_for(lambda: not any(alive(p) for p in workers), 15, f"the orphaned workers {workers} to stop")
    kept = cached_records(cache)
    assert 1 <= len(kept) < MAPS
    first = json.loads((tmp_path / "settings.json").read_text())["invocation"]
    # The record is rewritten after each map is cached: a kill in between leaves it one behind.
    assert first["status"] == "running" and len(kept) - 1 <= first["maps_trained"] <= len(kept)

    # What a kill at a worse moment leaves: a temporary file, and weights without their record.
    (cache / ".train-abc123-scl.json").write_text("{half")
    missing = next(n for n in ("ae", "ae-loss", "scl", "scn", "scn-loss")
                   if f"{n}-lamnone-s0-e150-n512-ema0.2.json" not in kept)
    (cache / f"{missing}-lamnone-s0-e150-n512-ema0.2.pt").write_bytes(b"torn")

    assert main([*ARGS, "--out", str(tmp_path)]) == 0
    record = json.loads((tmp_path / "settings.json").read_text())
    assert [r["status"] for r in record["invocations"]] == ["running", "finished"]
    assert record["invocation"]["maps_trained"] == MAPS - len(kept)
    assert record["invocation"]["maps_cached"] == len(kept)
    assert record["maps_trained_all_invocations"] == first["maps_trained"] + MAPS - len(kept)
    assert len(cached_records(cache)) == MAPS and not list(cache.glob(".train-*"))
    assert len((tmp_path / "regression.csv").read_text().splitlines()) == 1 + MAPS
