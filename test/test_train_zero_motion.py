"""Demonstrations that do not move (every joint constant, or changing by less than
pipeline.MIN_MOTION over a stride) are refused with exit 2: a map trained on them used to
be written as a success."""

from __future__ import annotations

import numpy as np
import pytest
from train_support import smooth_demos, write_npz

from actionmap_teleop.cli.train import main
from actionmap_teleop.train.pipeline import MIN_MOTION


@pytest.mark.parametrize("wiggle", [0.0, MIN_MOTION / 100], ids=["constant", "below-threshold"])
def test_demonstrations_without_motion_are_refused(capsys, tmp_path, wiggle, record_property):
    rng = np.random.default_rng(0)
    still = [d[:1] + wiggle * rng.uniform(-1, 1, d.shape) for d in smooth_demos()]  # each demo at its start
    data = write_npz(tmp_path / "still.npz", still)
    out = tmp_path / "never.pt"
    assert main(["--data", data, "--map", "scn", "--epochs", "2", "--no-progress", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    record_property("observed", f"{'constant' if wiggle == 0 else 'wiggle 1e-8'}: exit 2, "
                                + last[last.find("the largest"):].split(";")[0])
    assert "train: error:" in err and "do not move" in err and "Traceback" not in err, err
    assert not out.exists()
