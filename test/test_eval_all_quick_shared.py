"""`evaluate all --quick` on the shared RoboTasks9 data runs end to end (pose, joint and generated sets),
reusing the cached maps of an earlier run on other data (the generated sets' 18, from conftest's
quick_generated) and training only the rest."""

import shutil

import torch
from eval_quick_support import check_tables, run_quick
from shared_data import SHARED, needs_shared

torch.set_num_threads(1)


@needs_shared
def test_evaluate_all_quick_on_robotasks9(tmp_path, quick_generated):
    shutil.copytree(quick_generated[0] / "runs", tmp_path / "runs")
    info = run_quick(tmp_path, str(SHARED))
    tasks = ["bottle2shelf", "openbox"]
    check_tables(tmp_path, [f"pose:{t}" for t in tasks] + [f"joint:{t}" for t in tasks] + ["planar", "cup"])
    assert info["runs"] == 38
    ema = info["ema_by_data_set"]  # RoboTasks9 as published, the generated sets smoothed (METHOD §2)
    assert ema == {**{f"{space}:{t}": "none" for space in ("pose", "joint") for t in tasks},
                   "planar": "0.2", "cup": "0.2"}, ema
