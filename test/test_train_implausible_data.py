"""`train` refuses joint data that cannot be radians of the robot at their sample period (exit 2,
one line naming the demo, the joint and the range), and trains them with --allow-out-of-limits,
saying so loudly. Degrees, or joint 4 above its URDF limit, used to train with exit 0."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from train_support import smooth_demos, write_npz

EXE = Path(sys.executable).with_name("train")


def train(data: str, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(EXE), "--data", data, "--map", "scn", "--epochs", "1", "--threads", "1",
                           "--no-progress", "--out", str(out), *extra],
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})


def refusal(run: subprocess.CompletedProcess, out: Path) -> str:
    """The one error line of a refused run (exit 2, no traceback, nothing written)."""
    errors = [line for line in run.stderr.splitlines() if line.startswith("train: error:")]
    assert run.returncode == 2 and len(errors) == 1 and "Traceback" not in run.stderr, run.stderr
    assert not out.exists()
    return errors[0]


def above_joint4(tmp_path: Path) -> str:
    demos = smooth_demos()
    demos[3][100:150, 3] = 0.3  # panda_joint4's upper limit is -0.0698 rad
    return write_npz(tmp_path / "j4.npz", demos)


def test_demos_in_degrees_are_refused_suggesting_radians(tmp_path, record_property):
    out = tmp_path / "never.pt"
    line = refusal(train(write_npz(tmp_path / "deg.npz", [np.degrees(d) for d in smooth_demos()]), out), out)
    assert "demo 0 (demo_0): joint panda_joint4" in line and "[-3.072, -0.0698] rad" in line, line
    assert "fit degrees" in line and "np.radians" in line and "--allow-out-of-limits" in line, line
    record_property("observed", "degrees: exit 2, " + line.split("': ", 1)[1].split(" by more")[0])


def test_joint_above_its_limit_is_refused_naming_demo_joint_and_range(tmp_path, record_property):
    out = tmp_path / "never.pt"
    line = refusal(train(above_joint4(tmp_path), out), out)
    assert "demo 3 (demo_3): joint panda_joint4 reaches 0.3 at sample 100" in line, line
    assert "outside its limits [-3.072, -0.0698] rad" in line and "degrees" not in line, line
    what = line.split("': ", 1)[1].split(" by more")[0]
    record_property("observed", f"joint 4 above its limit: exit 2, {what}")


@pytest.mark.parametrize(("period", "expected"), [
    (10.0, "sample_period 10 s (0.1 Hz)"),  # milliseconds given as seconds
    (0.0005, "x its velocity limit"),  # demos 20x too fast
    (0.9, "never move faster than"),  # demos 90x too slow
], ids=["period-in-ms", "too-fast", "too-slow"])
def test_an_implausible_sample_period_is_refused(tmp_path, period, expected, record_property):
    out = tmp_path / "never.pt"
    line = refusal(train(write_npz(tmp_path / "p.npz", smooth_demos(), sample_period=period), out), out)
    assert expected in line and "sample_period" in line, line
    record_property("observed", f"sample_period {period:g} s: exit 2, " + line.split("': ", 1)[1][:110])


def test_allow_out_of_limits_trains_and_warns(tmp_path, record_property):
    out = tmp_path / "mine.pt"
    run = train(above_joint4(tmp_path), out, "--allow-out-of-limits")
    assert run.returncode == 0 and out.is_file(), run.stderr
    warnings = [line for line in run.stderr.splitlines() if line.startswith("train: WARNING:")]
    assert warnings and all("TRAINING ON IMPLAUSIBLE DATA" in w for w in warnings), run.stderr
    assert "demo 3 (demo_3): joint panda_joint4 reaches 0.3" in warnings[0]  # and the jump's speed
    record_property("observed", f"--allow-out-of-limits: exit 0, map written, {len(warnings)} WARNING lines")


def test_plausible_radians_still_train(tmp_path):
    out = tmp_path / "mine.pt"
    run = train(write_npz(tmp_path / "ok.npz", smooth_demos()), out)
    assert run.returncode == 0 and out.is_file() and "WARNING" not in run.stderr, run.stderr
