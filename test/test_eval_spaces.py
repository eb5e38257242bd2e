"""`evaluate --spaces` picks the RoboTasks9 spaces of the regression table and the linearisation
(and so what they train: `--spaces joint` trains no pose-space map)."""

from pathlib import Path

from actionmap_teleop.cli.evaluate import parse_args, settings_from
from actionmap_teleop.eval.experiments.suite import Lab, plan


def planned_datasets(*args: str, tmp: Path, experiment: str = "regression") -> set[str]:
    ns = parse_args([experiment, "--data", str(tmp), "--tasks", "pouring", "scoop", "--generated", *args])
    return {spec.dataset for spec in plan(experiment, Lab(settings_from(ns)))}


def test_default_is_pose_and_joint(tmp_path):
    assert planned_datasets(tmp=tmp_path) == {"pose:pouring", "pose:scoop", "joint:pouring", "joint:scoop"}


def test_joint_only_trains_no_pose_maps(tmp_path):
    assert planned_datasets("--spaces", "joint", tmp=tmp_path) == {"joint:pouring", "joint:scoop"}


def test_pose_only(tmp_path):
    assert planned_datasets("--spaces", "pose", tmp=tmp_path) == {"pose:pouring", "pose:scoop"}


def test_linearisation_and_lipschitz_follow_the_spaces(tmp_path):
    for experiment in ("linearization", "lipschitz"):
        assert planned_datasets("--spaces", "joint", tmp=tmp_path, experiment=experiment) == {
            "joint:pouring", "joint:scoop"}
    assert planned_datasets(tmp=tmp_path, experiment="linearization") == {
        "pose:pouring", "pose:scoop", "joint:pouring", "joint:scoop"}
