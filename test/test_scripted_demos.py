"""Scripted cup-task demos: deterministic, valid joint trajectories that do the task in the scene."""

import dataclasses

import numpy as np
import pytest

from actionmap_teleop.data.demos import Demonstrations
from actionmap_teleop.data.scripted_demos import (
    GRIP_FRAME,
    SOURCE,
    cup_task_via_points,
    hand_paths,
    make_cup_demos,
    plot_demos,
    scripted_cup_demos,
)
from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE, PandaKinematics, joint_limits
from actionmap_teleop.sim.panda_sim import PandaSim
from actionmap_teleop.sim.scene import load_scene

N_DEMOS = 3
PERIOD = 0.01


@pytest.fixture(scope="module")
def generated():
    return make_cup_demos(N_DEMOS, seed=0, sample_period=PERIOD)


@pytest.fixture(scope="module")
def demos(generated) -> Demonstrations:
    return generated[0]


@pytest.fixture(scope="module")
def paths(demos):
    return hand_paths(demos, GRIP_FRAME)


def _inside(xy: np.ndarray, obj) -> np.ndarray:
    """Which xy points lie inside the object's footprint."""
    half = np.array(obj.size[:2]) / 2
    return np.all(np.abs(xy - np.array(obj.position[:2])) <= half, axis=-1)


def test_container_fields(demos):
    assert len(demos) == N_DEMOS
    assert demos.joint_names == ARM_JOINTS
    assert demos.source == SOURCE
    assert demos.sample_period == PERIOD
    assert demos.fingerprint.startswith("sha256:")


def test_same_seed_same_arrays_other_seed_differs(demos):
    again = scripted_cup_demos(N_DEMOS, seed=0, sample_period=PERIOD)
    assert again.fingerprint == demos.fingerprint
    for a, b in zip(demos.trajectories, again.trajectories, strict=True):
        np.testing.assert_array_equal(a, b)
    other = scripted_cup_demos(1, seed=1, sample_period=PERIOD)
    assert other.fingerprint != demos.fingerprint
    a, b = demos.trajectories[0], other.trajectories[0]
    assert a.shape != b.shape or np.abs(a - b).max() > 1e-3


def test_demos_differ_from_each_other(demos):
    lengths = {len(t) for t in demos.trajectories}
    assert len(lengths) > 1, "durations should vary between demos"


def test_every_sample_within_limits_and_collision_free(demos):
    lim = joint_limits()
    sim = PandaSim()
    for i, traj in enumerate(demos.trajectories):
        assert np.all(traj >= lim.lower) and np.all(traj <= lim.upper), f"demo {i} leaves the joint limits"
        speed = np.abs(np.diff(traj, axis=0)) / PERIOD
        assert np.all(speed <= lim.velocity), f"demo {i} is faster than the velocity limits"
        for t, q in enumerate(traj):
            contact = sim.first_contact(q)
            assert contact is None, f"demo {i} sample {t}: {contact.describe()}"


def test_starts_at_the_home_hand_pose(demos):
    kin = PandaKinematics()  # panda_hand
    home_p, home_r = kin.forward(READY_POSE)
    for traj in demos.trajectories:
        p, r = kin.forward(traj[0])
        np.testing.assert_allclose(p, home_p, atol=1e-6)
        np.testing.assert_allclose(r, home_r, atol=1e-6)


def test_reports(generated):
    demos, reports = generated
    assert [r.index for r in reports] == list(range(N_DEMOS))
    for r, traj in zip(reports, demos.trajectories, strict=True):
        assert r.samples == len(traj)
        assert r.duration == pytest.approx((len(traj) - 1) * PERIOD)
        assert 8.0 < r.duration < 30.0, r.describe()
        assert r.worst_position_error < 1e-3 and r.worst_rotation_error < 1e-3, r.describe()
        assert np.radians(60) <= r.pour_angle <= np.radians(90)


def test_does_the_task_in_order(paths):
    scene = load_scene()
    via = {vp.name: np.array(vp.position) for vp in cup_task_via_points(scene)}
    red, green, cup = scene.object("red_container"), scene.object("green_bin"), scene.object("cup")
    for i, (p, tilt) in enumerate(paths):
        d_pre = np.linalg.norm(p - via["pre_grasp"], axis=1)
        d_grasp = np.linalg.norm(p - via["grasp"], axis=1)
        assert d_pre.min() < 0.03 and d_grasp.min() < 0.03, f"demo {i} misses the cup"
        t_grasp = int(np.argmin(d_grasp))
        assert p[t_grasp, 2] < cup.top, f"demo {i}: the grip point does not go below the cup's rim"
        pouring = np.flatnonzero(tilt > np.radians(45))
        assert len(pouring) > 50, f"demo {i} hardly pours"
        assert np.all(_inside(p[pouring, :2], red)), f"demo {i} pours outside the red container"
        assert np.all(p[pouring, 2] > red.top), f"demo {i} pours below the container's rim"
        # The hand points down everywhere else: any tilt happens over the red container.
        tilted = tilt > np.radians(10)
        assert np.all(_inside(p[tilted, :2], red)), f"demo {i} tilts away from the red container"
        over_green = np.flatnonzero(_inside(p[:, :2], green) & (p[:, 2] > green.top))
        assert len(over_green) > 0, f"demo {i} never gets over the green bin"
        assert t_grasp < pouring[0] and pouring[-1] < over_green[0], f"demo {i} does the steps out of order"
        assert _inside(p[-1, :2], green) and tilt[-1] < np.radians(10), f"demo {i} does not end over the bin"
        assert p[-1, 2] < p[over_green[0], 2] - 0.02, f"demo {i} does not lower to release"


def test_via_points_follow_the_scene_config():
    scene = load_scene()
    red = scene.object("red_container")
    x, y, z = red.position
    moved = dataclasses.replace(red, position=(x - 0.15, y + 0.03, z))
    objects = tuple(moved if o.name == red.name else o for o in scene.objects)
    scene2 = dataclasses.replace(scene, objects=objects)
    (p, tilt), = hand_paths(scripted_cup_demos(1, seed=0, scene=scene2))
    pouring = tilt > np.radians(45)
    assert pouring.any()
    assert np.all(_inside(p[pouring, :2], moved))
    assert not np.any(_inside(p[pouring, :2], red)), "the pour ignored the moved container"


def test_plot_writes_a_png(demos, tmp_path):
    out = plot_demos(demos, tmp_path / "demos.png")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


@pytest.mark.parametrize(
    "kwargs",
    [dict(n_demos=0), dict(sample_period=0.0), dict(sample_period=float("nan")), dict(duration_jitter=1.5),
     dict(pour_range_deg=(80.0, 60.0))],
)
def test_bad_arguments_are_refused(kwargs):
    with pytest.raises(ValueError):
        make_cup_demos(**kwargs)
