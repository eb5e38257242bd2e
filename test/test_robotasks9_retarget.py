"""RoboTasks9 retargeted to the UR5 by IK: reachable demos reproduce the hand poses within the
tolerance, inside the joint limits and without jumps; unreachable ones are counted, and
`train --robot ur5` trains on the reachable demos or refuses a task with none."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from shared_data import SHARED, needs_shared

from actionmap_teleop.data import robotasks9 as rt9
from actionmap_teleop.data.robotasks9_retarget import (
    demo_targets,
    max_joint_step,
    placement_for,
    retarget_task,
    settings_for,
)
from actionmap_teleop.robot.profile import GRASP_FRAME, bundled_profile

TASK = "pouring"  # one demo of nine is out of the UR5's reach (docs/results/robotasks9_reach.md)


@pytest.fixture(scope="module")
def ur5_pouring(tmp_path_factory):
    cache = tmp_path_factory.mktemp("ik_cache")
    return retarget_task(SHARED, TASK, bundled_profile("ur5"), cache_dir=cache), cache


@needs_shared
def test_reachable_demos_reproduce_the_hand_poses_within_limits(ur5_pouring):
    r, _ = ur5_pouring
    ur5 = bundled_profile("ur5")
    kin, lim, s = ur5.kinematics(GRASP_FRAME), ur5.joint_limits(), settings_for(ur5)
    poses = rt9.load_task_array(SHARED, TASK)
    reachable = [x.demo for x in r.reach if x.reachable]
    assert len(r.reach) == 9 and r.n_reachable == len(r.joints) == 8, r.reach
    for demo, joints in zip(reachable, r.joints, strict=True):
        positions, rotations = demo_targets(poses[demo], placement_for(ur5))
        assert joints.shape == (poses.shape[1], ur5.n_joints)
        assert np.all(joints >= lim.lower) and np.all(joints <= lim.upper)
        assert np.all(np.abs(np.diff(joints, axis=0)) <= max_joint_step(ur5) + 1e-12)
        for t in range(0, len(joints), 7):
            e = kin.pose_error(joints[t], positions[t], rotations[t])
            assert np.linalg.norm(e[:3]) <= s.max_position_error, (demo, t)
            assert np.linalg.norm(e[3:]) <= s.max_rotation_error, (demo, t)


@needs_shared
def test_an_unreachable_demo_says_where_and_the_cache_gives_the_same(ur5_pouring):
    r, cache = ur5_pouring
    (bad,) = [x for x in r.reach if not x.reachable]
    assert bad.failed_sample is not None and bad.reason in ("pose", "jump")
    again = retarget_task(SHARED, TASK, bundled_profile("ur5"), cache_dir=cache)
    assert again.from_cache and again.reach == r.reach
    assert all(np.array_equal(a, b) for a, b in zip(again.joints, r.joints, strict=True))


def test_placement_scales_like_the_scene_and_keeps_the_grasp_point():
    xarm = bundled_profile("xarm7")
    place = placement_for(xarm)
    assert place.scale == xarm.scene.scale == 0.9
    panda = rt9.recording_arm()
    p_hand, r_hand = panda.kinematics().forward(panda.home_pose())
    x, y, z, w = _quaternion(r_hand)
    pose = np.array([[*(p_hand * 100.0), w, x, y, z]])
    positions, rotations = demo_targets(pose, place)
    p_grasp, r_grasp = panda.kinematics(GRASP_FRAME).forward(panda.home_pose())
    np.testing.assert_allclose(positions[0], [0.9 * p_grasp[0], 0.9 * p_grasp[1], p_grasp[2]], atol=1e-9)
    # the xArm's tool frame at home is the Panda's (to its home's rounding): the demo's rotation
    assert abs(place.tool_yaw) < 1e-3
    np.testing.assert_allclose(rotations[0], r_grasp, atol=1e-3)
    assert abs(placement_for(bundled_profile("ur5")).tool_yaw - np.pi / 2) < 1e-3  # tool0 is turned 90°


def _quaternion(rot: np.ndarray) -> tuple[float, float, float, float]:
    import pinocchio as pin

    x, y, z, w = pin.Quaternion(rot).coeffs()
    return x, y, z, w


def _train(robot: str, data: str, out) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "actionmap_teleop.cli.train", "--robot", robot, "--data", data,
           "--map", "scn", "--epochs", "1", "--threads", "1", "--no-progress", "--out", str(out)]
    env = {**os.environ, "XDG_CACHE_HOME": str(out.parent / "cache")}  # the IK cache: not the user's
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)


def test_train_refuses_a_task_no_demo_of_which_the_arm_reaches(tmp_path):
    panda = rt9.recording_arm()
    p, r = panda.kinematics().forward(panda.home_pose())
    x, y, z, w = _quaternion(r)
    far = np.tile([(p[0] + 3.0) * 100.0, p[1] * 100.0, p[2] * 100.0, w, x, y, z], (2, 30, 1))  # 3 m away
    np.save(tmp_path / "far.npy", far)
    proc = _train("ur5", f"robotasks9:{tmp_path}/far", tmp_path / "far.pt")
    assert proc.returncode == 2, proc.stderr
    assert "none of its 2 demos is reachable by ur5" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "far.pt").exists()


@needs_shared
def test_train_on_ur5_uses_the_reachable_demos(tmp_path):
    proc = _train("ur5", f"robotasks9:{SHARED}/{TASK}", tmp_path / "ur5.pt")
    assert proc.returncode == 0, proc.stderr
    assert "8 of 9 demos reachable" in proc.stderr
    assert (tmp_path / "ur5.pt").is_file()
