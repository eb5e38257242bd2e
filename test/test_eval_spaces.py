"""`evaluate --spaces` picks the RoboTasks9 spaces of the regression table (and so what it trains)."""

from pathlib import Path

from actionmap_teleop.eval.experiments.suite import Lab, plan
from actionmap_teleop.nodes.evaluate import parse_args, settings_from


def regression_datasets(*args: str, tmp: Path) -> set[str]:
    ns = parse_args(["regression", "--data", str(tmp), "--tasks", "pouring", "scoop", "--generated", *args])
    return {spec.dataset for spec in plan("regression", Lab(settings_from(ns)))}


def test_default_is_pose_and_joint(tmp_path):
    assert regression_datasets(tmp=tmp_path) == {"pose:pouring", "pose:scoop", "joint:pouring", "joint:scoop"}


def test_joint_only_trains_no_pose_maps(tmp_path):
    assert regression_datasets("--spaces", "joint", tmp=tmp_path) == {"joint:pouring", "joint:scoop"}


def test_pose_only(tmp_path):
    assert regression_datasets("--spaces", "pose", tmp=tmp_path) == {"pose:pouring", "pose:scoop"}
