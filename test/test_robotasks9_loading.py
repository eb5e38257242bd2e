"""Loading RoboTasks9 tasks in pose space: the shared files, small fixtures, and clear errors."""

from pathlib import Path

import numpy as np
import pytest
from shared_data import SHARED, needs_shared

from actionmap_teleop.data.robotasks9 import (
    ALL_TASKS,
    PUBLISHED_SHAPE,
    REGRESSION_TASKS,
    SAMPLE_PERIOD,
    PoseNormalisation,
    available_tasks,
    load_poses,
    load_task_array,
    zscore_poses,
)


def fixture_poses(rng: np.random.Generator, demos: int = 3, samples: int = 20) -> np.ndarray:
    pos = rng.normal([40.0, 0.0, 30.0], 5.0, size=(demos, samples, 3))
    quat = rng.normal(size=(demos, samples, 4))
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    return np.concatenate([pos, quat], axis=-1)


def write_task(directory: Path, task: str, array) -> Path:
    file = directory / f"{task}.npy"
    np.save(file, array)
    return file


def test_loads_a_generated_task(tmp_path):
    poses = fixture_poses(np.random.default_rng(0))
    write_task(tmp_path, "tiny", poses)
    demos = load_poses(tmp_path, "tiny")
    assert len(demos) == 3 and demos.dim == 7 and demos.sample_period == SAMPLE_PERIOD
    assert demos.joint_names is None
    np.testing.assert_array_equal(np.stack(demos.trajectories), poses)
    assert demos.fingerprint.startswith("sha256:")
    assert load_poses(tmp_path, "tiny").fingerprint == demos.fingerprint  # reproducible
    assert available_tasks(tmp_path) == ("tiny",)


def test_missing_directory_is_named(tmp_path):
    missing = tmp_path / "nowhere"
    with pytest.raises(FileNotFoundError, match="nowhere"):
        load_poses(missing, "pouring")


def test_unknown_task_lists_available_ones(tmp_path):
    rng = np.random.default_rng(1)
    write_task(tmp_path, "alpha", fixture_poses(rng))
    write_task(tmp_path, "beta", fixture_poses(rng))
    with pytest.raises(ValueError, match=r"unknown RoboTasks9 task 'gamma'.*alpha, beta"):
        load_poses(tmp_path, "gamma")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="no .npy files"):
        load_poses(empty, "pouring")


@pytest.mark.parametrize("shape", [(9, 1000, 6), (9000, 7), (9, 1000, 7, 1), (0, 10, 7)])
def test_wrong_shape_is_refused(tmp_path, shape):
    write_task(tmp_path, "bad", np.ones(shape))
    with pytest.raises(ValueError, match=r"wrong shape"):
        load_task_array(tmp_path, "bad")


def test_nan_is_refused_with_its_place(tmp_path):
    poses = fixture_poses(np.random.default_rng(2))
    poses[1, 7, 2] = np.nan
    write_task(tmp_path, "nan", poses)
    with pytest.raises(ValueError, match=r"NaN/Inf.*demo 1, sample 7, column pz"):
        load_poses(tmp_path, "nan")


def test_non_float_and_non_unit_quaternions_are_refused(tmp_path):
    write_task(tmp_path, "ints", np.ones((2, 5, 7), dtype=np.int64))
    with pytest.raises(ValueError, match="floating-point"):
        load_poses(tmp_path, "ints")
    poses = fixture_poses(np.random.default_rng(3))
    poses[0, 4, 3:] *= 2.0
    write_task(tmp_path, "quat", poses)
    with pytest.raises(ValueError, match=r"not unit quaternions \(demo 0, sample 4"):
        load_poses(tmp_path, "quat")
    (tmp_path / "junk.npy").write_bytes(b"not a numpy file")
    with pytest.raises(ValueError, match="cannot read"):
        load_poses(tmp_path, "junk")


def test_zscore_convention_and_its_inverse(tmp_path):
    poses = fixture_poses(np.random.default_rng(4), demos=4, samples=50)
    write_task(tmp_path, "tiny", poses)
    demos = load_poses(tmp_path, "tiny")
    normed, stats = zscore_poses(demos)
    stacked = normed.stacked()
    np.testing.assert_allclose(stacked[:, :3].mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(stacked[:, :3].std(axis=0), 1.0, atol=1e-12)
    np.testing.assert_array_equal(stacked[:, 3:], demos.stacked()[:, 3:])  # quaternion kept as is
    np.testing.assert_allclose(stats.invert(stacked), demos.stacked(), atol=1e-12)
    np.testing.assert_allclose(stats.position_mean, poses[..., :3].reshape(-1, 3).mean(axis=0))
    # Differences are scaled, never shifted (odd maps): zero stays zero, sign flips commute.
    d = np.random.default_rng(5).normal(size=(10, 7))
    np.testing.assert_array_equal(stats.apply_velocity(np.zeros(7)), np.zeros(7))
    np.testing.assert_allclose(stats.apply_velocity(-d), -stats.apply_velocity(d))
    np.testing.assert_allclose(stats.invert_velocity(stats.apply_velocity(d)), d)
    back = PoseNormalisation.from_dict(stats.to_dict())
    np.testing.assert_array_equal(back.position_mean, stats.position_mean)
    np.testing.assert_array_equal(back.position_std, stats.position_std)
    assert normed.fingerprint != demos.fingerprint


@needs_shared
def test_shared_files_load_as_published():
    assert set(REGRESSION_TASKS) <= set(ALL_TASKS)
    assert set(ALL_TASKS) <= set(available_tasks(SHARED))
    for task in ALL_TASKS:
        demos = load_poses(SHARED, task)
        assert np.stack(demos.trajectories).shape == PUBLISHED_SHAPE, task
        quats = demos.stacked()[:, 3:]
        np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-6)
    # Positions are centimetres in the base frame: tens of cm, inside the Panda's ~85 cm reach.
    pos = load_poses(SHARED, "pouring").stacked()[:, :3]
    assert 10.0 < np.abs(pos).max() < 100.0


@needs_shared
def test_shared_regression_tasks_zscore():
    for task in REGRESSION_TASKS:
        normed, stats = zscore_poses(load_poses(SHARED, task))
        np.testing.assert_allclose(normed.stacked()[:, :3].std(axis=0), 1.0, atol=1e-9)
        assert np.all(stats.position_std > 1.0), task  # cm: the hand moves by more than 1 cm
