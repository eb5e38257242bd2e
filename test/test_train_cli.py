"""`train` end to end: a short run lowers the validation loss and exports a map the mapper
loads, with its JSON report and loss-curve PNG beside it; the same seed gives the same file."""

from __future__ import annotations

import json

import numpy as np
import torch
from train_support import smooth_demos, write_npz

from actionmap_teleop.cli.train import main
from actionmap_teleop.data.demos import file_sha256
from actionmap_teleop.maps.model_file import load_map
from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE

torch.set_num_threads(1)


def test_short_run_exports_a_loadable_map_with_report_and_plot(tmp_path, capsys):
    data = write_npz(tmp_path / "demos.npz", smooth_demos())
    out = tmp_path / "maps" / "mine.pt"
    assert main(["--data", data, "--map", "scn", "--epochs", "6", "--threads", "1", "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out

    amap = load_map(out, ARM_JOINTS)  # what the mapper does (after the digest check)
    assert amap.kind == "scn" and amap.metadata.sample_period == 0.01 and amap.metadata.stride == 3
    assert np.isfinite(amap.joint_velocity(READY_POSE, np.array([0.0, 1.0]))).all()

    report = json.loads((tmp_path / "maps" / "mine.report.json").read_text())
    assert report["sha256"] == file_sha256(out)
    assert report["command"].startswith("train --data npz:")
    val = report["history"]["val_loss"]
    assert len(val) == 6 and report["training"]["epochs_run"] == 6 and not report["training"]["interrupted"]
    assert min(val) < 0.8 * val[0], val  # training lowers the validation loss
    assert report["metrics"]["val_loss"] == min(val)
    m = report["metrics"]
    assert m["oddness_residual"] == 0.0 and m["lipschitz_bound"] > 0 and m["max_jacobian_norm"] > 0
    assert 0 < m["test_relative_error"] < 1.5 and m["parameter_count"] == amap.parameter_count
    png = tmp_path / "maps" / "mine.loss.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_same_seed_same_file_other_seed_differs(tmp_path):
    data = write_npz(tmp_path / "demos.npz", smooth_demos(n_demos=4, samples=200))
    common = ["--data", data, "--map", "ae", "--odd-loss", "--lipschitz", "2.0", "--epochs", "2",
              "--threads", "1", "--no-progress"]
    paths = [tmp_path / f"{name}.pt" for name in ("a", "b", "c")]
    for path, seed in zip(paths, ("0", "0", "1"), strict=True):
        assert main([*common, "--seed", seed, "--out", str(path)]) == 0
    a, b, c = (load_map(p).metadata for p in paths)
    assert a == b  # weights hash and every metadata field (the file bytes also carry TorchScript's
    # per-process class-name counters, so they repeat only across fresh processes)
    assert a.weights_sha256 != c.weights_sha256
    assert a.lipschitz_target == 2.0 and a.training["odd_loss"] is True


def test_processes_split_training_over_worker_processes(tmp_path, capsys):
    data = write_npz(tmp_path / "demos.npz", smooth_demos())
    out = tmp_path / "two.pt"
    assert main(["--data", data, "--map", "scn", "--epochs", "3", "--processes", "2", "--no-progress",
                 "--out", str(out)]) == 0
    assert "2 processes of 1 thread" in capsys.readouterr().err
    report = json.loads((tmp_path / "two.report.json").read_text())
    assert report["training"]["processes"] == 2 and report["training"]["torch_threads"] == 1
    assert report["training"]["epochs_run"] == 3
    load_map(out, ARM_JOINTS)


def test_processes_with_other_thread_counts_or_below_one_are_refused(tmp_path, capsys):
    data = write_npz(tmp_path / "demos.npz", smooth_demos())
    out = tmp_path / "x.pt"
    common = ["--data", data, "--map", "scn", "--out", str(out)]
    assert main([*common, "--processes", "2", "--threads", "2"]) == 2
    assert main([*common, "--processes", "0"]) == 2
    err = capsys.readouterr().err
    assert "--processes runs one thread per process" in err and "processes must be an integer >= 1" in err
    assert not out.exists()
