"""record_demo records the REAL sim robot moving (start/stop via its services); the bag loads back.

The sim is driven with a constant joint velocity for about a second while the recorder runs;
the loaded, resampled trajectory must start at the sim's home pose, end where the sim ended
up, and have moved only the commanded joints, in the commanded directions.
"""

from __future__ import annotations

import numpy as np
from ros_graph import RosGraph
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from actionmap_teleop.data.joint_bags import load_joint_state_bags, read_joint_state_bag
from actionmap_teleop.nodes.record_demo import RecordDemoNode
from actionmap_teleop.nodes.sim_robot import SimRobotNode
from actionmap_teleop.robot.panda import ARM_JOINTS
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.bag import JOINT_STATE_TYPE, bag_topics, iter_messages
from actionmap_teleop.sim.panda_sim import JOINT_NAMES

COMMAND = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0, -0.3])  # rad/s: base yaw and wrist roll only


def test_records_the_sim_and_loads_its_motion(tmp_path, capfd) -> None:
    with RosGraph() as g:
        sim = g.add(SimRobotNode(context=g.context))
        rec = g.add(RecordDemoNode(context=g.context, overrides={"output_dir": str(tmp_path)}))
        home = sim.sim.q.copy()
        driver = g.node("driver")
        cmd = driver.create_publisher(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND, topics.CONTROL_QOS)
        start = driver.create_client(Trigger, "/record_demo/start")
        stop = driver.create_client(Trigger, "/record_demo/stop")
        assert g.spin_until(
            lambda: rec.received > 0 and start.service_is_ready() and stop.service_is_ready()
            and cmd.get_subscription_count() > 0,
            timeout=10.0,
        )

        assert g.call(stop).success is False  # nothing to stop yet
        started = g.call(start)
        assert started.success and started.message.startswith("recording demo_000"), started.message
        assert rec.recording == "demo_000"
        again = g.call(start)
        assert not again.success and "already recording demo_000" in again.message
        g.spin_for(0.1)  # some samples at the home pose first

        timer = driver.create_timer(0.02, lambda: cmd.publish(Float64MultiArray(data=COMMAND.tolist())))
        g.spin_for(1.0)
        driver.destroy_timer(timer)
        g.spin_for(0.4)  # command_timeout (0.2 s) halts the sim; record it at rest
        final = sim.sim.q.copy()

        stopped = g.call(stop)
        assert stopped.success and stopped.message.startswith("stopped demo_000"), stopped.message
        assert rec.recording is None
        assert g.spin_until(lambda: len(rec.saved) == 1, timeout=10.0)

    saved = rec.saved[0]
    assert saved.name == "demo_000" and saved.path == tmp_path / "demo_000" and saved.skipped == 0
    assert f"saved demo_000: {saved.samples} samples, {saved.duration:.1f} s" in capfd.readouterr().err
    assert bag_topics(saved.path) == {"/joint_states": JOINT_STATE_TYPE}
    raw = list(iter_messages(saved.path, ["/joint_states"]))
    assert len(raw) == saved.samples > 100  # ~1.5 s at 100 Hz
    assert list(raw[0].msg.name) == list(JOINT_NAMES)  # recorded as received: fingers too

    demos = load_joint_state_bags(tmp_path)
    assert len(demos) == 1 and demos.joint_names == ARM_JOINTS
    assert demos.sample_period == 0.01
    q = demos.trajectories[0]
    track = read_joint_state_bag(saved.path)
    assert q.shape == (int(np.floor(track.duration / 0.01 + 1e-9)) + 1, 7)
    assert abs(track.duration - saved.duration) < 1e-9  # both from the header stamps

    np.testing.assert_allclose(q[0], home, atol=1e-9)  # started at rest at home
    np.testing.assert_allclose(q[-1], final, atol=1e-9)  # ended at rest where the sim stopped
    moved = q[-1] - q[0]
    assert moved[0] > 0.1 and moved[6] < -0.1, moved  # nominally +-0.3 rad
    assert np.all(np.abs(moved[1:6]) < 1e-9), moved
    steps = np.diff(q, axis=0)  # monotone in the commanded directions
    assert np.all(steps[:, 0] >= -1e-12) and np.all(steps[:, 6] <= 1e-12)
