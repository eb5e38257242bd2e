"""The EMA is a setting of the data set (METHOD §2): none for RoboTasks9 (the samples as published),
γ = 0.2 for our own recordings and generated demos; `--ema` overrides it, and maps trained under
other preprocessing never meet in the run cache."""

import numpy as np
import pytest
from shared_data import SHARED, needs_shared

from actionmap_teleop.cli.evaluate import parse_args, settings_from
from actionmap_teleop.data.preprocess import GAMMA, default_ema, ema_label, parse_ema
from actionmap_teleop.eval.experiments.datasets import DataSizes, ema_of, load_dataset
from actionmap_teleop.eval.experiments.suite import Lab
from actionmap_teleop.robot.profile import load_profile
from actionmap_teleop.train.pipeline import prepare_data
from actionmap_teleop.train.sources import parse_source

SIZES = DataSizes(planar_demos=3, planar_heldout=1)


def test_the_default_depends_on_the_source():
    assert ema_of("pose:pouring") is None and ema_of("joint:pouring") is None
    assert ema_of("cup") == GAMMA == 0.2 and ema_of("planar") == GAMMA
    assert default_ema("robotasks9") is None
    for text, gamma in [("robotasks9:/d/pouring", None), ("robotasks9-pose:/d/pouring", None),
                        ("bags:/d/demos", GAMMA), ("npz:/d/demos.npz", GAMMA), ("scripted-cup:3", GAMMA)]:
        assert default_ema(parse_source(text).ema_source) == gamma, text


def test_an_explicit_setting_wins_and_bad_ones_are_refused():
    assert ema_of("pose:pouring", "0.2") == 0.2 and ema_of("cup", "none") is None
    assert parse_ema("none") is None and parse_ema("0.5") == 0.5 and ema_label(None) == "none"
    for bad in ("0", "1.5", "nan", "smooth"):
        with pytest.raises(ValueError, match="EMA must be"):
            parse_ema(bad)
    with pytest.raises(SystemExit):
        parse_args(["regression", "--ema", "2"])


def test_the_preprocessing_is_in_the_split_its_fingerprint_and_the_held_out_demos():
    smoothed = load_dataset("planar", None, SIZES)
    raw = load_dataset("planar", None, SIZES, ema="none")
    assert smoothed.ema == 0.2 and raw.ema is None and raw.split.gamma is None
    assert smoothed.split.fingerprint != raw.split.fingerprint
    assert not np.array_equal(smoothed.split.train.x, raw.split.train.x)
    assert not np.array_equal(smoothed.heldout[0], raw.heldout[0])


def test_maps_of_other_preprocessing_get_other_cache_files(tmp_path):
    def spec(*flags):
        ns = parse_args(["regression", "--data", str(tmp_path), "--out", str(tmp_path / "out"), *flags])
        return Lab(settings_from(ns)).spec("pose:pouring", "scn", 0)

    auto, smoothed, plain = spec(), spec("--ema", "0.2"), spec("--ema", "none")
    assert auto == plain and auto.ema == "none" and smoothed.ema == "0.2"
    assert auto.name.endswith("-emanone") and smoothed.name.endswith("-ema0.2")
    assert auto.files(tmp_path) != smoothed.files(tmp_path)
    cup = Lab(settings_from(parse_args(["regression", "--data", "none"]))).spec("cup", "scn", 0)
    assert cup.ema == "0.2"


def _npz(path, rng):
    home = load_profile("panda").home_pose()  # a walk from home stays within the joint limits
    trajs = {f"demo{i}": home + np.cumsum(rng.normal(scale=0.01, size=(200, 7)), axis=0) for i in range(3)}
    np.savez(path, sample_period=0.01, **trajs)
    return path


def test_train_prepares_each_source_with_its_default(tmp_path):
    data = f"npz:{_npz(tmp_path / 'rec.npz', np.random.default_rng(0))}"
    assert prepare_data(data).gamma == 0.2  # a recording: smoothed
    assert prepare_data(data, ema="none").gamma is None


@needs_shared
def test_robotasks9_is_used_as_published():
    split = prepare_data(f"robotasks9-pose:{SHARED}/pouring", joint_space=False)
    assert split.gamma is None
    assert load_dataset("pose:pouring", SHARED).split.fingerprint == split.fingerprint
