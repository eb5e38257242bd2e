"""Auto-segmentation on the real sim: nothing is recorded at rest; motion starts a demo that
keeps the start pose; `idle_timeout` at rest ends it, with the trailing rest dropped."""

from __future__ import annotations

import numpy as np
from ros_graph import RosGraph
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from actionmap_teleop.data.joint_bags import load_joint_state_bags, read_joint_state_bag
from actionmap_teleop.nodes.record_demo import RecordDemoNode
from actionmap_teleop.nodes.sim_robot import SimRobotNode
from actionmap_teleop.ros import topics

COMMAND = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.4]  # rad/s, wrist roll
IDLE = 0.6  # s


def test_motion_starts_and_rest_ends_a_demo(tmp_path) -> None:
    with RosGraph() as g:
        sim = g.add(SimRobotNode(context=g.context))
        rec = g.add(RecordDemoNode(context=g.context, overrides={
            "output_dir": str(tmp_path), "auto_segment": True, "start_speed": 0.05, "idle_timeout": IDLE}))
        home = sim.sim.q.copy()
        driver = g.node("driver")
        cmd = driver.create_publisher(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND, topics.CONTROL_QOS)
        assert g.spin_until(lambda: rec.received > 0 and cmd.get_subscription_count() > 0, timeout=10.0)
        g.spin_for(IDLE + 0.2)
        assert rec.recording is None and not rec.saved  # at rest: nothing starts

        timer = driver.create_timer(0.02, lambda: cmd.publish(Float64MultiArray(data=COMMAND)))
        assert g.spin_until(lambda: rec.recording == "demo_000", timeout=5.0)
        g.spin_for(0.5)
        driver.destroy_timer(timer)
        assert rec.recording == "demo_000"  # still moving until the command times out
        assert g.spin_until(lambda: len(rec.saved) == 1, timeout=IDLE + 5.0)
        final = sim.sim.q.copy()
        g.spin_for(0.3)
        assert rec.recording is None and len(rec.saved) == 1  # rest again: no new demo

    track = read_joint_state_bag(rec.saved[0].path)
    q = load_joint_state_bags(tmp_path).trajectories[0]
    # Pre-roll: the first sample is from before the motion (within one 10 ms step of home).
    assert np.max(np.abs(track.positions[0] - home)) <= 0.4 * 0.011, track.positions[0] - home
    np.testing.assert_allclose(q[-1], final, atol=1e-3)  # ends where the sim stopped
    assert q[-1][6] - q[0][6] > 0.1
    # Trailing rest dropped: far less than idle_timeout of samples at the final pose remain.
    at_rest = np.all(np.abs(track.positions - track.positions[-1]) < 1e-12, axis=1)
    assert not at_rest.all()
    rest_from = len(at_rest) - int(np.argmax(~at_rest[::-1]))  # first sample of the trailing rest
    trailing = track.times[-1] - track.times[rest_from]
    assert trailing < IDLE / 2, trailing


def test_stop_mid_motion_waits_for_rest_before_the_next_demo(tmp_path) -> None:
    with RosGraph() as g:
        g.add(SimRobotNode(context=g.context))
        rec = g.add(RecordDemoNode(context=g.context, overrides={
            "output_dir": str(tmp_path), "auto_segment": True, "start_speed": 0.05, "idle_timeout": IDLE}))
        driver = g.node("driver")
        cmd = driver.create_publisher(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND, topics.CONTROL_QOS)
        stop = driver.create_client(Trigger, "/record_demo/stop")
        assert g.spin_until(lambda: rec.received > 0 and cmd.get_subscription_count() > 0
                            and stop.service_is_ready(), timeout=10.0)

        def move(seconds: float) -> None:
            timer = driver.create_timer(0.02, lambda: cmd.publish(Float64MultiArray(data=COMMAND)))
            g.spin_for(seconds)
            driver.destroy_timer(timer)

        timer = driver.create_timer(0.02, lambda: cmd.publish(Float64MultiArray(data=COMMAND)))
        assert g.spin_until(lambda: rec.recording == "demo_000", timeout=5.0)
        g.spin_for(0.2)
        assert g.call(stop).success
        g.spin_for(0.4)  # still moving
        driver.destroy_timer(timer)
        assert rec.recording is None
        g.spin_for(0.4)  # at rest: re-armed
        move(0.3)
        assert rec.recording == "demo_001"
        assert g.spin_until(lambda: len(rec.saved) == 2, timeout=IDLE + 5.0)
    assert [d.name for d in rec.saved] == ["demo_000", "demo_001"]
