"""Poses -> Panda joints by IK: round trip through FK, convergence, refusal, and the disk cache."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from shared_data import SHARED, needs_shared

from actionmap_teleop.data.robotasks9 import (
    REGRESSION_TASKS,
    IKConversionError,
    IKSettings,
    load_joints,
    load_task_array,
    poses_to_joints,
)
from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE, PandaKinematics, quaternion_to_rotation


@pytest.fixture(scope="module")
def kin():
    return PandaKinematics()


def poses_of(kin: PandaKinematics, joints: np.ndarray) -> np.ndarray:
    """(demos, samples, 7) joints -> RoboTasks9-style poses: cm and (qw, qx, qy, qz)."""
    out = np.empty(joints.shape[:2] + (7,))
    for d in range(joints.shape[0]):
        for t in range(joints.shape[1]):
            p, r = kin.forward(joints[d, t])
            x, y, z, w = pin.Quaternion(r).coeffs()
            out[d, t] = [*(p * 100.0), w, x, y, z]
    return out


def assert_fk_reproduces(kin, joints, poses, step=1, pos_tol=1e-3, rot_tol=1e-2):
    """FK of the joints matches the poses within pos_tol m / rot_tol rad; returns the worst errors."""
    worst = np.zeros(2)
    rot = quaternion_to_rotation(poses[..., 3:])
    for d in range(joints.shape[0]):
        for t in range(0, joints.shape[1], step):
            p, r = kin.forward(joints[d, t])
            worst = np.maximum(worst, [np.linalg.norm(p - poses[d, t, :3] / 100.0),
                                       np.linalg.norm(pin.log3(r.T @ rot[d, t]))])
    assert worst[0] < pos_tol and worst[1] < rot_tol, worst
    return worst


def generated_joints(demos=2, samples=40) -> np.ndarray:
    t = np.linspace(0.0, 1.0, samples)[:, None]
    out = []
    for d in range(demos):
        phase = np.arange(7) * 0.7 + d
        out.append(READY_POSE + 0.25 * np.sin(2 * np.pi * t + phase) * np.linspace(1.0, 0.5, 7))
    return np.stack(out)


def test_quaternion_to_rotation_matches_pinocchio():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(20, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    r = quaternion_to_rotation(q)
    for qi, ri in zip(q, r, strict=True):
        np.testing.assert_allclose(ri, pin.Quaternion(*qi).toRotationMatrix(), atol=1e-12)  # (w, x, y, z)
    np.testing.assert_allclose(quaternion_to_rotation(-q), r, atol=1e-12)  # q and -q: one rotation


def test_ik_converges_to_its_tolerance(kin):
    # A pose near the ready pose from the ready pose: the loop must stop on the task error,
    # not run all its iterations against the null-space pull.
    q_goal = READY_POSE + np.array([0.2, 0.1, -0.1, 0.2, 0.1, -0.1, 0.3])
    p, r = kin.forward(q_goal)
    q, err = kin.ik(p, r, READY_POSE, tolerance=1e-9, max_iterations=100)
    assert err < 1e-9
    p2, r2 = kin.forward(q)
    np.testing.assert_allclose(p2, p, atol=1e-9)


def test_generated_demo_round_trip(kin):
    joints = generated_joints()
    poses = poses_of(kin, joints)
    q, residuals = poses_to_joints(poses, task="generated", kinematics=kin)
    assert q.shape == joints.shape
    assert_fk_reproduces(kin, q, poses, pos_tol=1e-5, rot_tol=1e-5)
    assert [r.demo for r in residuals] == [0, 1]
    for r in residuals:
        assert r.position_error < 1e-5 and r.rotation_error < 1e-5 and r.start == "q_rest"
    # Seeded with the previous sample, the IK follows smoothly: no jumps to another branch.
    assert np.abs(np.diff(q, axis=1)).max() < 0.2
    limits = kin.limits
    assert np.all(q >= limits.lower) and np.all(q <= limits.upper)


def test_unreachable_sample_is_refused_by_name(kin):
    poses = poses_of(kin, generated_joints(samples=12))
    poses[1, 5, :3] = [300.0, 0.0, 50.0]  # 3 m away: out of reach
    with pytest.raises(IKConversionError, match=r"task 'farpose', demo 1: .*sample 5") as info:
        poses_to_joints(poses, task="farpose", settings=IKSettings(restarts=2), kinematics=kin)
    assert (info.value.task, info.value.demo, info.value.sample) == ("farpose", 1, 5)
    assert info.value.position_error > 1.0


def test_cache_hit_returns_the_cached_array(tmp_path, kin):
    data, cache = tmp_path / "data", tmp_path / "cache"
    data.mkdir()
    np.save(data / "tiny.npy", poses_of(kin, generated_joints(samples=15)))
    first = load_joints(data, "tiny", cache_dir=cache, kinematics=kin)
    assert not first.from_cache and first.cache_file.is_file() and first.cache_file.parent == cache
    assert first.demonstrations.joint_names == ARM_JOINTS
    mtime = first.cache_file.stat().st_mtime_ns
    second = load_joints(data, "tiny", cache_dir=cache, kinematics=kin)
    assert second.from_cache and second.key == first.key
    assert second.cache_file.stat().st_mtime_ns == mtime  # not rewritten
    for a, b in zip(first.demonstrations.trajectories, second.demonstrations.trajectories, strict=True):
        np.testing.assert_array_equal(a, b)
    assert second.demonstrations.fingerprint == first.demonstrations.fingerprint
    assert second.residuals == first.residuals

    # Proof that a hit reads the file rather than recomputing: doctor the cached joints.
    with np.load(first.cache_file) as z:
        content = {k: z[k] for k in z.files}
    content["joints"] = content["joints"] + 1.0
    np.savez(first.cache_file, **content)
    doctored = load_joints(data, "tiny", cache_dir=cache, kinematics=kin)
    assert doctored.from_cache
    np.testing.assert_array_equal(doctored.demonstrations.trajectories[0],
                                  first.demonstrations.trajectories[0] + 1.0)

    # A corrupt cache is recomputed; other settings or other input data are other keys.
    first.cache_file.write_bytes(b"garbage")
    again = load_joints(data, "tiny", cache_dir=cache, kinematics=kin)
    assert not again.from_cache
    np.testing.assert_array_equal(again.demonstrations.trajectories[0], first.demonstrations.trajectories[0])
    other = load_joints(data, "tiny", cache_dir=cache, kinematics=kin, settings=IKSettings(damping=2e-4))
    assert not other.from_cache and other.key != first.key and other.cache_file != first.cache_file
    np.save(data / "tiny.npy", poses_of(kin, generated_joints(samples=16)))
    assert load_joints(data, "tiny", cache_dir=cache, kinematics=kin).key != first.key


def test_default_cache_dir_follows_xdg(tmp_path, monkeypatch, kin):
    from actionmap_teleop.data.robotasks9 import default_cache_dir

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "actionmap_teleop"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert default_cache_dir() == Path.home() / ".cache" / "actionmap_teleop"


@needs_shared
def test_shared_task_round_trip(tmp_path, kin):
    """Full conversion of one regression task; FK reproduces every 10th published pose."""
    task = "pouring"
    assert task in REGRESSION_TASKS
    conv = load_joints(SHARED, task, cache_dir=tmp_path, kinematics=kin)
    joints = np.stack(conv.demonstrations.trajectories)
    assert joints.shape == (9, 1000, 7)
    worst = assert_fk_reproduces(kin, joints, load_task_array(SHARED, task), step=10)
    assert len(conv.residuals) == 9
    assert conv.worst_position_error < 1e-4 and conv.worst_rotation_error < 1e-3
    print(f"\n{task}: IK {conv.seconds:.2f} s for 9x1000 poses; worst residual "
          f"{conv.worst_position_error:.2e} m / {conv.worst_rotation_error:.2e} rad; "
          f"FK check every 10th sample {worst[0]:.2e} m / {worst[1]:.2e} rad")
