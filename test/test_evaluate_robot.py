"""`evaluate --robot R`: the joint-space RoboTasks9 experiments on another arm, with the demos
that arm reaches (retargeted by IK); the experiments of the generated Panda sets are refused."""

from __future__ import annotations

import csv
import os
import subprocess
import sys

from shared_data import SHARED, needs_shared

EVALUATE = "import sys; from actionmap_teleop.cli.evaluate import main; sys.exit(main())"  # the entry point


def _evaluate(tmp_path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}  # the IK cache: not the user's
    return subprocess.run([sys.executable, "-c", EVALUATE, *args, "--out", str(tmp_path / "out"),
                           "--threads", "1", "--no-progress"],
                          capture_output=True, text=True, timeout=600, env=env)


@needs_shared
def test_regression_on_the_ur5_trains_on_its_reachable_demos(tmp_path):
    proc = _evaluate(tmp_path, "regression", "--quick", "--robot", "ur5", "--data", str(SHARED),
                     "--tasks", "pouring", "--maps", "scn")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "pouring on ur5: 8 of 9 demos reachable" in proc.stderr
    rows = list(csv.DictReader((tmp_path / "out" / "regression.csv").open()))
    assert {r["dataset"] for r in rows} == {"joint@ur5:pouring"} and {r["space"] for r in rows} == {"joint"}
    assert all(float(r["mse"]) > 0 for r in rows)
    assert "joint space (rad" in (tmp_path / "out" / "regression.md").read_text()
    # linearization: the same (cached) map, on the same data set
    proc = _evaluate(tmp_path, "linearization", "--quick", "--robot", "ur5", "--data", str(SHARED),
                     "--tasks", "pouring", "--maps", "scn")
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = list(csv.DictReader((tmp_path / "out" / "linearization.csv").open()))
    assert rows and {r["dataset"] for r in rows} == {"joint@ur5:pouring"}, rows[:2]


def test_experiments_of_the_generated_panda_sets_are_refused_on_another_arm(tmp_path):
    for args in (["teleop-sim", "--robot", "ur5"], ["regression", "--robot", "ur5", "--spaces", "pose"],
                 ["regression", "--robot", "no_such_arm"]):
        proc = _evaluate(tmp_path, *args, "--quick", "--data", "none")
        assert proc.returncode == 2, (args, proc.stderr)
        assert proc.stderr.startswith("evaluate: ") and "Traceback" not in proc.stderr, proc.stderr
    proc = _evaluate(tmp_path, "regression", "--quick", "--robot", "ur10", "--data", "none")
    assert proc.returncode == 2 and "--robot ur10 needs the RoboTasks9 folder" in proc.stderr
    assert not (tmp_path / "out" / "regression.csv").exists()
