"""Messages lacking a joint, with NaN/Inf or mismatched lengths are skipped and counted; the
rest are recorded as received, and unstamped ones are timed by their arrival."""

from __future__ import annotations

import math

import numpy as np
from ros_graph import RosGraph
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from actionmap_teleop.data.joint_bags import load_joint_state_bags, read_joint_state_bag
from actionmap_teleop.nodes.record_demo import RecordDemoNode
from actionmap_teleop.robot.panda import ARM_JOINTS
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.bag import iter_messages

NAMES = ["panda_finger_joint1", *reversed(ARM_JOINTS)]  # reordered, with an extra joint


def test_bad_messages_are_skipped_and_counted(tmp_path, capfd) -> None:
    with RosGraph() as g:
        rec = g.add(RecordDemoNode(context=g.context, overrides={"output_dir": str(tmp_path)}))
        test = g.node("states")
        pub = test.create_publisher(JointState, topics.JOINT_STATES, 100)
        start = test.create_client(Trigger, "/record_demo/start")
        stop = test.create_client(Trigger, "/record_demo/stop")
        assert g.spin_until(lambda: pub.get_subscription_count() > 0 and start.service_is_ready()
                            and stop.service_is_ready(), timeout=10.0)
        assert g.call(start).success

        good = 0
        bad = [
            JointState(name=list(ARM_JOINTS[:6]), position=[0.0] * 6),  # panda_joint7 missing
            JointState(name=NAMES, position=[0.0, math.nan] + [0.0] * 6),  # NaN in panda_joint7
            JointState(name=NAMES, position=[0.0] * 7 + [math.inf]),  # Inf in panda_joint1
            JointState(name=NAMES, position=[0.0] * 3),  # 8 names, 3 positions
        ]
        for i in range(30):
            if i % 6 == 3:
                pub.publish(bad[(i // 6) % len(bad)])
            else:
                q = 0.01 * i + np.arange(7)
                pub.publish(JointState(name=NAMES, position=[0.04, *reversed(q.tolist())]))  # unstamped
                good += 1
            g.spin_for(0.01)
        assert g.spin_until(lambda: rec.received == 30, timeout=5.0), rec.received
        assert g.call(stop).success
        assert g.spin_until(lambda: len(rec.saved) == 1, timeout=10.0)

    saved = rec.saved[0]
    assert rec.skipped == 5 and saved.skipped == 5 and saved.samples == good == 25
    err = capfd.readouterr().err
    assert "skipping a /joint_states message: missing joint(s) panda_joint7" in err
    assert f"saved demo_000: 25 samples, {saved.duration:.1f} s, 5 message(s) skipped" in err

    msgs = [m.msg for m in iter_messages(saved.path, ["/joint_states"])]
    assert len(msgs) == 25 and all(list(m.name) == NAMES for m in msgs)
    assert all(m.header.stamp.sec == 0 and m.header.stamp.nanosec == 0 for m in msgs)  # untouched
    track = read_joint_state_bag(saved.path)
    assert track.skipped == 0 and 0.2 < track.duration < 5.0  # arrival times: ~0.3 s apart
    assert abs(track.duration - saved.duration) < 1e-9
    q = load_joint_state_bags(tmp_path).trajectories[0]
    np.testing.assert_allclose(q[0], np.arange(7), atol=1e-12)
    np.testing.assert_allclose(q[-1] - np.arange(7), np.full(7, q[-1][0]), atol=1e-12)  # joints in order
