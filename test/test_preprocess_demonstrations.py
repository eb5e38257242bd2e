"""The Demonstrations container's validation and the data-set fingerprint."""

import numpy as np
import pytest

from actionmap_teleop.data.demos import Demonstrations, dataset_fingerprint
from actionmap_teleop.robot.panda import ARM_JOINTS


def test_valid_demonstrations():
    trajs = [np.zeros((5, 7)), np.ones((8, 7))]
    demos = Demonstrations.from_arrays(trajs, 0.01, joint_names=ARM_JOINTS, source="test")
    assert len(demos) == 2 and demos.dim == 7 and demos.num_samples == 13
    assert demos.stacked().shape == (13, 7)
    assert demos.joint_names == ARM_JOINTS
    trajs[0][0, 0] = 5.0  # the container keeps its own read-only copy
    assert demos.trajectories[0][0, 0] == 0.0
    with pytest.raises(ValueError):
        demos.trajectories[0][0, 0] = 1.0


def test_missing_or_empty_data_is_refused():
    with pytest.raises(ValueError, match="empty"):
        Demonstrations.from_arrays([], 0.01, source="nothing")
    with pytest.raises(ValueError, match="no data"):
        Demonstrations.from_arrays(None, 0.01, source="nothing")
    with pytest.raises(ValueError, match="trajectory 1 is empty"):
        Demonstrations.from_arrays([np.zeros((3, 7)), np.zeros((0, 7))], 0.01)


def test_nan_and_inconsistent_joint_counts_are_refused():
    bad = np.zeros((4, 7))
    bad[2, 3] = np.nan
    nan_msg = r"trajectory 1 holds 1 NaN/Inf values \(first at sample 2, column 3\)"
    with pytest.raises(ValueError, match=nan_msg):
        Demonstrations.from_arrays([np.zeros((4, 7)), bad], 0.01)
    counts_msg = "inconsistent joint counts: trajectory 0 has 7 columns, trajectory 1 has 6"
    with pytest.raises(ValueError, match=counts_msg):
        Demonstrations.from_arrays([np.zeros((4, 7)), np.zeros((4, 6))], 0.01)
    with pytest.raises(ValueError, match="2 joint names for 7 columns"):
        Demonstrations.from_arrays([np.zeros((4, 7))], 0.01, joint_names=("a", "b"))
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        Demonstrations.from_arrays([np.zeros(4)], 0.01)
    for period in (0.0, -1.0, float("nan"), "fast"):
        with pytest.raises(ValueError, match="sample_period"):
            Demonstrations.from_arrays([np.zeros((4, 7))], period)


def test_fingerprint_names_data_and_settings():
    a = [np.arange(6.0).reshape(3, 2)]
    fp = dataset_fingerprint(a, {"stride": 3})
    assert fp.startswith("sha256:") and len(fp) == len("sha256:") + 64
    assert dataset_fingerprint([a[0].copy()], {"stride": 3}) == fp
    assert dataset_fingerprint(a, {"stride": 4}) != fp
    assert dataset_fingerprint([a[0] + 1e-12], {"stride": 3}) != fp
    assert dataset_fingerprint([a[0].reshape(2, 3)], {"stride": 3}) != fp  # shape counts
    assert dataset_fingerprint(a, {"b": 1, "a": 2}) == dataset_fingerprint(a, {"a": 2, "b": 1})
