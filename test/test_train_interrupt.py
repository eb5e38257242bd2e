"""Ctrl-C during `train` (SIGINT to a real subprocess) exports the best model so far."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from train_support import smooth_demos, write_npz

from actionmap_teleop.maps.model_file import load_map


def test_sigint_exports_the_best_model_so_far(tmp_path):
    data = write_npz(tmp_path / "demos.npz", smooth_demos(n_demos=4, samples=200))
    out = tmp_path / "interrupted.pt"
    exe = Path(sys.executable).with_name("train")
    proc = subprocess.Popen(
        [str(exe), "--data", data, "--map", "scn", "--epochs", "100000", "--threads", "1", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    try:
        line = proc.stderr.readline()  # "train: <source>: ... tuples": data checked, training starts
        assert "tuples" in line, line
        time.sleep(3.0)  # a few epochs (each takes milliseconds)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode in (0, 130), stderr
    assert "best model so far" in stderr
    amap = load_map(out)
    report = json.loads(out.with_name("interrupted.report.json").read_text())
    assert report["training"]["interrupted"] is True
    assert 1 <= report["training"]["best_epoch"] <= report["training"]["epochs_run"] < 100000
    assert amap.metadata.training["interrupted"] is True
