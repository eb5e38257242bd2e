"""`evaluate all --quick` on the shared RoboTasks9 data runs end to end (pose, joint and generated sets)."""

import torch
from eval_quick_support import check_tables, run_quick
from shared_data import SHARED, needs_shared

torch.set_num_threads(1)


@needs_shared
def test_evaluate_all_quick_on_robotasks9(tmp_path):
    info = run_quick(tmp_path, str(SHARED))
    tasks = ["bottle2shelf", "openbox"]
    check_tables(tmp_path, [f"pose:{t}" for t in tasks] + [f"joint:{t}" for t in tasks] + ["planar", "cup"])
    assert info["runs"] == 38
