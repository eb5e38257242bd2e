"""A loss that turns NaN during training (here: a learning rate of 1e30 on good data) is a
training error: exit 2 with its own message, nothing written. Exit 130 ("interrupted")
means a Ctrl-C and nothing else."""

from __future__ import annotations

from train_support import smooth_demos, write_npz

from actionmap_teleop.cli.train import main


def test_nan_loss_is_an_error_not_an_interruption(capsys, tmp_path, record_property):
    data = write_npz(tmp_path / "demos.npz", smooth_demos(n_demos=4, samples=200))
    out = tmp_path / "never.pt"
    args = ["--data", data, "--map", "scn", "--epochs", "3", "--lr", "1e30", "--no-progress",
            "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    record_property("observed", "exit 2: " + last.removeprefix("train: error: ")[:140])
    assert "train: error: training diverged" in err and "nan" in err and "--lr" in err, err
    assert "interrupted" not in err and "Traceback" not in err, err
    assert not out.exists() and not out.with_name("never.report.json").exists()
