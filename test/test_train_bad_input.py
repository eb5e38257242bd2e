"""`train` refuses unusable data with a clear message and exit code 2, before any training."""

from __future__ import annotations

import numpy as np
import pytest
from train_support import smooth_demos, write_npz

from actionmap_teleop.cli.train import main


def refused(capsys, tmp_path, data: str) -> str:
    out = tmp_path / "never.pt"
    assert main(["--data", data, "--map", "scn", "--epochs", "1", "--out", str(out)]) == 2
    assert not out.exists()
    err = capsys.readouterr().err
    assert "train: error:" in err and "Traceback" not in err
    return err


def test_missing_and_empty_datasets(capsys, tmp_path):
    assert "does not exist" in refused(capsys, tmp_path, f"bags:{tmp_path / 'nowhere'}")
    (tmp_path / "empty").mkdir()
    assert "no rosbag2 bag" in refused(capsys, tmp_path, f"bags:{tmp_path / 'empty'}")
    assert "does not exist" in refused(capsys, tmp_path, f"robotasks9:{tmp_path / 'nowhere'}/pouring")
    assert "empty" in refused(capsys, tmp_path, write_npz(tmp_path / "none.npz", []))


def test_nan_and_inconsistent_joint_counts(capsys, tmp_path):
    demos = smooth_demos()
    demos[2][40, 3] = np.nan
    err = refused(capsys, tmp_path, write_npz(tmp_path / "nan.npz", demos))
    assert "NaN" in err and "trajectory 2" in err
    demos = smooth_demos()
    demos[1] = demos[1][:, :6]
    assert "inconsistent joint counts" in refused(capsys, tmp_path, write_npz(tmp_path / "cols.npz", demos))
    six = [d[:, :6] for d in smooth_demos()]
    assert "need 7" in refused(capsys, tmp_path, write_npz(tmp_path / "six.npz", six))


def test_fewer_tuples_than_a_batch(capsys, tmp_path):
    err = refused(capsys, tmp_path, write_npz(tmp_path / "short.npz", smooth_demos(n_demos=2, samples=100)))
    assert "fewer than" in err and "mini-batch" in err


@pytest.mark.parametrize(
    ("data", "expected"),
    [("nonsense:/x", "unknown data source"), ("scripted-cup:two", "scripted-cup[:N[:seed]]"),
     ("robotasks9-pose:/data/robotasks9/pouring", "cannot drive the robot")],
)
def test_bad_source_strings(capsys, tmp_path, data, expected):
    assert expected in refused(capsys, tmp_path, data)


def test_npz_without_sample_period(capsys, tmp_path):
    err = refused(capsys, tmp_path, write_npz(tmp_path / "p.npz", smooth_demos(), sample_period=None))
    assert "sample_period" in err
