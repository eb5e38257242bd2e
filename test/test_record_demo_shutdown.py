"""Shutting down while recording saves the current demo: destroying the node in-process, and
Ctrl-C (SIGINT) or SIGTERM of the record_demo executable."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import numpy as np
import pytest
from ros_graph import RosGraph
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from actionmap_teleop.data.joint_bags import load_joint_state_bags
from actionmap_teleop.nodes.record_demo import RecordDemoNode
from actionmap_teleop.robot.panda import ARM_JOINTS
from actionmap_teleop.ros import topics


def publish_states(g: RosGraph, node, pub, n: int) -> None:
    for i in range(n):
        msg = JointState(name=list(ARM_JOINTS), position=(0.01 * i + np.zeros(7)).tolist())
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)
        g.spin_for(0.01)


def test_destroying_the_node_saves_the_demo(tmp_path) -> None:
    with RosGraph() as g:
        rec = g.add(RecordDemoNode(context=g.context, overrides={"output_dir": str(tmp_path)}))
        test = g.node("states")
        pub = test.create_publisher(JointState, topics.JOINT_STATES, 100)
        assert g.spin_until(lambda: pub.get_subscription_count() > 0, timeout=10.0)
        assert rec.start_demo("test")[0]
        publish_states(g, test, pub, 20)
        assert g.spin_until(lambda: rec.received == 20, timeout=5.0)
        assert not rec.saved
    # RosGraph destroyed the node: the demo was written before destroy_node returned.
    assert [d.name for d in rec.saved] == ["demo_000"] and rec.saved[0].samples == 20
    assert load_joint_state_bags(tmp_path).trajectories[0].shape[1] == 7


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_sigint_of_the_executable_saves_the_demo(tmp_path, sig) -> None:
    with RosGraph() as g:
        # PYTHONFAULTHANDLER: a crash (one SIGSEGV at SIGINT in CI, not reproduced) shows its stack.
        env = {**os.environ, "ROS_DOMAIN_ID": str(g.domain_id), "PYTHONFAULTHANDLER": "1"}
        proc = subprocess.Popen(
            [sys.executable, "-m", "actionmap_teleop.nodes.record_demo", "--ros-args",
             "-p", f"output_dir:={tmp_path}"],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )
        try:
            test = g.node("states")
            pub = test.create_publisher(JointState, topics.JOINT_STATES, 100)
            start = test.create_client(Trigger, "/record_demo/start")
            assert g.spin_until(lambda: start.service_is_ready() and pub.get_subscription_count() > 0,
                                timeout=30.0), "record_demo did not come up"
            assert g.call(start, timeout=10.0, settle=1.0).success  # another process: see RosGraph.call
            publish_states(g, test, pub, 30)
            g.spin_for(0.2)
            proc.send_signal(sig)
            try:
                out = proc.communicate(timeout=20)[0]
            except subprocess.TimeoutExpired:
                proc.kill()
                pytest.fail(f"record_demo did not stop on {sig.name}")
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 0, out
    assert "recording demo_000" in out and "saved demo_000: 30 samples" in out, out
    q = load_joint_state_bags(tmp_path).trajectories[0]
    np.testing.assert_allclose(q[0], np.zeros(7), atol=1e-12)
