"""`train` refuses data that overflow float32 (finite in float64, e.g. radians x 1e200) with
exit 2 and a message, before training; it used to train on infinities, get NaN losses and
say "interrupted" (exit 130) though nobody pressed Ctrl-C."""

from __future__ import annotations

from train_support import smooth_demos, write_npz

from actionmap_teleop.cli.train import main


def test_values_beyond_float32_are_refused(capsys, tmp_path, record_property):
    data = write_npz(tmp_path / "huge.npz", [d * 1e200 for d in smooth_demos()])
    out = tmp_path / "never.pt"
    assert main(["--data", data, "--map", "scn", "--epochs", "2", "--no-progress", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    record_property("observed", "exit 2: " + last.split("': ", 1)[-1].split(", the precision")[0])
    assert "train: error:" in err and "overflow float32" in err and "e+200" in err, err
    assert "interrupted" not in err and "Traceback" not in err, err
    assert not out.exists() and list(tmp_path.iterdir()) == [tmp_path / "huge.npz"]
