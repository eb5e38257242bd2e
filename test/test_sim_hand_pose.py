"""The sim's hand pose is PandaKinematics' forward kinematics, in PandaSim and on /hand_pose."""

import mujoco
import numpy as np
from ros_graph import RosGraph
from sim_probe import SimProbe, stamp_s

from actionmap_teleop.robot.panda import READY_POSE, PandaKinematics, joint_limits
from actionmap_teleop.sim.panda_sim import PandaSim


def rotation(quat_wxyz: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat_wxyz, dtype=float))
    return mat.reshape(3, 3)


def test_hand_pose_agrees_with_pinocchio_over_random_poses():
    kin, sim, limits = PandaKinematics(), PandaSim(), joint_limits()
    rng = np.random.default_rng(0)
    checked = 0
    while checked < 25:
        q = rng.uniform(limits.lower, limits.upper)
        if sim.contacts(q):
            continue
        r = sim.reset(home=q)
        p, R = kin.forward(q)
        np.testing.assert_allclose(r.hand_position, p, atol=1e-9)
        np.testing.assert_allclose(rotation(r.hand_quaternion), R, atol=1e-9)
        checked += 1


def test_hand_pose_topic_matches_the_joint_state():
    kin = PandaKinematics()
    with RosGraph() as graph:
        probe = SimProbe(graph)
        probe.stream([0.3, -0.2, 0.2, 0.3, -0.3, 0.2, 0.4], 0.3)
        graph.spin_for(0.05)
    poses = {stamp_s(m): m for m in probe.poses}
    pairs = [(s, poses[stamp_s(s)]) for s in probe.states if stamp_s(s) in poses]
    moved = [(s, m) for s, m in pairs if not np.allclose(np.array(s.position[:7]), READY_POSE)]
    assert len(moved) > 5
    for state, msg in moved:
        assert msg.header.frame_id == "panda_link0"
        p, R = kin.forward(np.array(state.position[:7]))
        pos, o = msg.pose.position, msg.pose.orientation
        np.testing.assert_allclose([pos.x, pos.y, pos.z], p, atol=1e-9)
        np.testing.assert_allclose(rotation([o.w, o.x, o.y, o.z]), R, atol=1e-9)
