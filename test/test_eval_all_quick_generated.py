"""`evaluate all --quick` on generated data only runs end to end, and a second call resumes from its cache."""

import json

import torch
from eval_quick_support import check_tables

from actionmap_teleop.cli.evaluate import main

torch.set_num_threads(1)


def test_evaluate_all_quick_on_generated_data_and_resume(quick_generated):
    tmp_path, first = quick_generated  # conftest: the run, shared with test_eval_all_quick_shared
    check_tables(tmp_path, ["planar", "cup"])
    assert first["runs"] == 18 and first["training_seconds_this_invocation"] > 0
    assert first["ema_by_data_set"] == {"planar": "0.2", "cup": "0.2"}  # METHOD §2: generated sets smoothed
    start = first["invocation"]
    assert (start["maps_in_set"], start["maps_done_at_start"], start["maps_trained"]) == (18, 0, 18), start
    before = (tmp_path / "regression.csv").read_text()
    # A second call finds every map in the cache: nothing is trained, the table is the same.
    assert main(["regression", "--quick", "--out", str(tmp_path), "--data", "none", "--threads", "1",
                 "--no-progress"]) == 0
    second = json.loads((tmp_path / "settings.json").read_text())
    assert second["experiments"] == ["regression"] and second["training_seconds_this_invocation"] == 0
    resumed = second["invocation"]  # the record says what it resumed from
    assert resumed["maps_done_at_start"] == resumed["maps_in_set"] > 0, resumed
    assert resumed["maps_trained"] == 0, resumed
    assert len(second["invocations"]) == 2
    assert (tmp_path / "regression.csv").read_text() == before
