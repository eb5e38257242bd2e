"""`evaluate --jobs 2` trains in worker processes and gives the same table as training in-process."""

import json

import torch
from eval_quick_support import rows

from actionmap_teleop.cli.evaluate import main

torch.set_num_threads(1)
ARGS = ["regression", "--quick", "--data", "none", "--generated", "planar", "--maps", "scn", "ae",
        "--threads", "1", "--no-progress"]


def test_two_training_processes_reproduce_the_serial_table(tmp_path):
    serial, parallel = tmp_path / "serial", tmp_path / "parallel"
    assert main([*ARGS, "--out", str(serial)]) == 0
    assert main([*ARGS, "--out", str(parallel), "--jobs", "2"]) == 0
    info = json.loads((parallel / "settings.json").read_text())
    assert info["training_processes"] == 2 and info["training_seconds_this_invocation"] > 0
    assert len(list((parallel / "runs" / "planar").glob("*.json"))) == 2
    def table(out):  # every column but the training wall time
        return [{k: v for k, v in r.items() if k != "train_seconds"} for r in rows(out, "regression.csv")]

    assert table(parallel) == table(serial) and len(table(serial)) == 2
