"""The README's training example runs as written, through the real `train` executable:

    train --data robotasks9:../shared/datasets/robotasks9/pouring --map scn --epochs 3 --out x.pt

(from the repository root; here from a temporary folder, with the data set's path made
absolute: test/shared_data.py finds it). It used to crash in train.sources
(`JointConversion` has no `demos`). The IK conversion of the task to joint space is cached
under ~/.cache/actionmap_teleop (data.robotasks9.load_joints); uncached the whole run
takes about 15 s here, cached about 10 s.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from shared_data import SHARED, needs_shared

ROOT = Path(__file__).resolve().parents[1]


def _train_executable() -> str:
    beside = Path(sys.executable).parent / "train"
    found = str(beside) if beside.is_file() else shutil.which("train")
    if found is None:
        pytest.skip("no `train` executable installed (pip install -e . makes it)")
    return found


@needs_shared  # ../shared/datasets/robotasks9 or $ROBOTASKS9_DIR; a bare clone skips
def test_readme_training_example_runs(tmp_path):
    data = f"robotasks9:{SHARED}/pouring"
    argv = [_train_executable(), "--data", data, "--map", "scn", "--epochs", "3", "--out", "x.pt"]
    env = dict(os.environ)
    # This checkout's code, also when the executable's editable install points at another one.
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    proc = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    model, report = tmp_path / "x.pt", tmp_path / "x.report.json"
    assert model.is_file() and model.stat().st_size > 0
    rep = json.loads(report.read_text())
    assert rep["request"]["data"] == data and rep["request"]["kind"] == "scn"
    assert rep["training"]["epochs_run"] == 3
    assert (tmp_path / "x.loss.png").is_file()
