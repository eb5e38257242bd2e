"""Demonstrations -> (x, ẋ) tuples: EMA, stride, seeded 90/5/5 split, train-only statistics."""


import numpy as np
import pytest
from shared_data import SHARED

from actionmap_teleop.data.demos import Demonstrations
from actionmap_teleop.data.preprocess import (
    Normalisation,
    ema,
    finite_differences,
    make_tuples,
    split_tuples,
)


def demos_of(n=9, samples=120, dim=7, seed=0) -> Demonstrations:
    rng = np.random.default_rng(seed)
    trajs = [np.cumsum(rng.normal(size=(samples, dim)), axis=0) for _ in range(n)]
    return Demonstrations.from_arrays(trajs, 1 / 60, source="random walks")


def test_ema_matches_a_hand_computation():
    x = np.array([[0.0, 10.0], [1.0, 10.0], [2.0, 0.0], [2.0, 0.0]])
    # y0 = x0; y1 = .2*1 + .8*0 = .2; y2 = .2*2 + .8*.2 = .56; y3 = .2*2 + .8*.56 = .848
    expected = np.array([[0.0, 10.0], [0.2, 10.0], [0.56, 8.0], [0.848, 6.4]])
    np.testing.assert_allclose(ema(x), expected, atol=1e-12)
    np.testing.assert_array_equal(ema(x, gamma=1.0), x)
    with pytest.raises(ValueError, match="gamma"):
        ema(x, gamma=0.0)


def test_differences_span_three_samples_at_every_start():
    t = np.arange(10.0)[:, None]
    x, xdot = finite_differences(t**2, stride=3)
    assert x.shape == xdot.shape == (7, 1)
    np.testing.assert_array_equal(x[:, 0], np.arange(7.0) ** 2)
    np.testing.assert_array_equal(xdot[:, 0], (np.arange(7.0) + 3) ** 2 - np.arange(7.0) ** 2)
    with pytest.raises(ValueError, match="more than 3 samples"):
        finite_differences(t[:3], stride=3)


def test_tuples_are_smoothed_then_differenced_per_trajectory():
    demos = Demonstrations.from_arrays([np.arange(6.0)[:, None], 100 + np.arange(5.0)[:, None]], 0.1)
    x, xdot, which = make_tuples(demos)
    assert x.shape == (3 + 2, 1)
    np.testing.assert_array_equal(which, [0, 0, 0, 1, 1])
    s0 = ema(np.arange(6.0)[:, None])
    np.testing.assert_allclose(x[:3], s0[:3])
    np.testing.assert_allclose(xdot[:3], s0[3:] - s0[:3])
    assert x[3, 0] == 100.0  # the second trajectory's EMA restarts from its own first sample


def test_split_sizes_disjoint_and_seeded():
    demos = demos_of()
    n = 9 * (120 - 3)
    split = split_tuples(demos, seed=3)
    sizes = (len(split.train), len(split.val), len(split.test))
    assert sum(sizes) == n
    for size, f in zip(sizes, (0.9, 0.05, 0.05), strict=True):
        assert abs(size - f * n) <= 1
    parts = [split.train.index, split.val.index, split.test.index]
    assert not set(parts[0]) & set(parts[2]) and not set(parts[0]) & set(parts[1])
    assert not set(parts[1]) & set(parts[2])
    np.testing.assert_array_equal(np.sort(np.concatenate(parts)), np.arange(n))
    # Rows are the tuples their index names.
    x, xdot, _ = make_tuples(demos)
    np.testing.assert_array_equal(split.test.x, x[split.test.index])
    np.testing.assert_array_equal(split.test.xdot, xdot[split.test.index])
    # A seed fixes the split; another seed gives another one (and another fingerprint).
    same = split_tuples(demos, seed=3)
    np.testing.assert_array_equal(same.test.index, split.test.index)
    assert same.fingerprint == split.fingerprint
    other = split_tuples(demos, seed=4)
    assert not np.array_equal(other.test.index, split.test.index)
    assert other.fingerprint != split.fingerprint
    assert split.stride == 3 and split.gamma == 0.2 and split.split_by == "tuples"
    assert split.velocity_to_per_second == pytest.approx(20.0)
    assert split.metadata()["sizes"] == list(sizes)


def test_statistics_come_from_training_tuples_only():
    demos = demos_of(seed=1)
    split = split_tuples(demos)
    fitted = Normalisation.fit(split.train.x, split.train.xdot)
    np.testing.assert_array_equal(split.normalisation.state_mean, fitted.state_mean)
    np.testing.assert_array_equal(split.normalisation.state_std, fitted.state_std)
    assert split.normalisation.velocity_scale == fitted.velocity_scale
    x, xdot, _ = make_tuples(demos)
    assert not np.allclose(Normalisation.fit(x, xdot).state_mean, fitted.state_mean, rtol=0, atol=1e-12)
    # Changing only test tuples' source values leaves the statistics alone: split by trajectory
    # and perturb the test demo.
    by_traj = split_tuples(demos, split_by="trajectories", seed=0)
    test_demo = int(by_traj.test.trajectory[0])
    trajs = [t.copy() for t in demos.trajectories]
    trajs[test_demo] += 1000.0
    moved = split_tuples(Demonstrations.from_arrays(trajs, 1 / 60), split_by="trajectories", seed=0)
    np.testing.assert_array_equal(moved.normalisation.state_mean, by_traj.normalisation.state_mean)
    assert moved.normalisation.velocity_scale == by_traj.normalisation.velocity_scale


def test_velocity_scale_has_no_shift():
    demos = Demonstrations.from_arrays([np.linspace(0, 1, 50)[:, None] * np.ones(3)] * 9, 1 / 60)
    norm = split_tuples(demos, min_train_tuples=10).normalisation
    v = np.array([[0.3, -0.2, 0.1]])
    np.testing.assert_array_equal(norm.normalise_velocity(np.zeros(3)), np.zeros(3))
    np.testing.assert_allclose(norm.normalise_velocity(-v), -norm.normalise_velocity(v))
    np.testing.assert_allclose(norm.denormalise_velocity(norm.normalise_velocity(v)), v)
    x = np.array([[0.5, 0.2, 0.9]])
    np.testing.assert_allclose(norm.denormalise_state(norm.normalise_state(x)), x)
    assert np.all(norm.state_std >= 0.05)  # floor: constant-ish coordinates are not blown up
    back = Normalisation.from_dict(norm.to_dict())
    np.testing.assert_array_equal(back.state_mean, norm.state_mean)


def test_split_by_trajectories_keeps_demos_whole():
    demos = demos_of()
    split = split_tuples(demos, split_by="trajectories", seed=2)
    sets = [set(split.train.trajectory), set(split.val.trajectory), set(split.test.trajectory)]
    assert [len(s) for s in sets] == [7, 1, 1]
    assert not (sets[0] & sets[1] or sets[0] & sets[2] or sets[1] & sets[2])
    assert len(split.train) == 7 * 117


def test_bad_input_is_refused_clearly():
    demos = demos_of(n=2, samples=100)
    with pytest.raises(ValueError, match=r"only \d+ training tuples .* min_train_tuples=256"):
        split_tuples(demos)
    assert len(split_tuples(demos, min_train_tuples=100).train) > 100
    short = Demonstrations.from_arrays([np.zeros((3, 7))], 1 / 60, source="short")
    with pytest.raises(ValueError, match="short: trajectory 0 has 3 samples"):
        split_tuples(short)
    with pytest.raises(ValueError, match="fractions"):
        split_tuples(demos_of(), fractions=(0.8, 0.1, 0.05))
    with pytest.raises(ValueError, match="split_by"):
        split_tuples(demos_of(), split_by="demos")
    with pytest.raises(TypeError, match="Demonstrations"):
        split_tuples([np.zeros((10, 7))])


@pytest.mark.skipif(SHARED is None, reason="RoboTasks9 not found (set ROBOTASKS9_DIR or provide "
                    "<repo>/../shared/datasets/robotasks9)")
def test_shared_task_gives_the_expected_tuple_counts():
    from actionmap_teleop.data.robotasks9 import load_poses, zscore_poses

    normed, _ = zscore_poses(load_poses(SHARED, "pouring"))
    split = split_tuples(normed, seed=0)
    assert (len(split.train), len(split.val), len(split.test)) == (8075, 449, 449)  # 9 x 997 tuples
    assert split.sample_period == pytest.approx(1 / 60)
    assert np.all(np.isfinite(split.train.xdot))
