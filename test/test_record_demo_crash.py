"""A recording survives its recorder being killed: SIGKILL of the record_demo executable 4.5 s
into a demo leaves a bag holding nearly every message up to the last commit, and the
package's loader reads it (no metadata.yaml) and says how many messages it recovered.

Also the recovery itself, deterministically: a writer process killed inside a transaction
leaves exactly what it had committed.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from ros_graph import RosGraph
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from actionmap_teleop.data.joint_bags import load_joint_state_bags, read_joint_state_bag
from actionmap_teleop.robot.panda import ARM_JOINTS
from actionmap_teleop.ros import bag, topics

RECORD_S = 4.5  # s of recording before the kill
PERIOD = 0.01  # s: 100 Hz joint states
MAX_LOSS_S = 1.0  # what a crash may lose at most: the messages of the last second


def test_sigkill_mid_recording_keeps_all_but_the_last_second(tmp_path, caplog) -> None:
    published: list[float] = []  # monotonic time of each message i (position of joint 1 = i)
    with RosGraph() as g:
        env = {**os.environ, "ROS_DOMAIN_ID": str(g.domain_id)}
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
            started = g.call(start, timeout=10.0, settle=1.0)  # another process: see RosGraph.call
            assert started.success, started.message

            def publish() -> None:
                msg = JointState(name=list(ARM_JOINTS), position=[float(len(published))] + [0.0] * 6)
                msg.header.stamp = test.get_clock().now().to_msg()
                pub.publish(msg)
                published.append(time.monotonic())

            test.create_timer(PERIOD, publish)
            g.spin_for(RECORD_S)
            killed_at = time.monotonic()
            proc.send_signal(signal.SIGKILL)
            out = proc.communicate(timeout=10)[0]
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    assert proc.returncode == -signal.SIGKILL, out
    assert "recording demo_000" in out and "saved demo_000" not in out, out
    demo = tmp_path / "demo_000"
    assert not (demo / "metadata.yaml").exists()  # the writer never closed the bag

    with caplog.at_level(logging.WARNING, logger="actionmap_teleop.data.joint_bags"):
        demos = load_joint_state_bags(tmp_path)
    assert len(demos) == 1 and demos.trajectories[0].shape[1] == 7
    track = read_joint_state_bag(demo)
    recovered = np.rint(track.positions[:, 0]).astype(int)
    warning = next(r.getMessage() for r in caplog.records if "unfinished" in r.getMessage())
    assert f"recovered {len(recovered)} /joint_states message(s)" in warning, warning

    before = [i for i, t in enumerate(published) if t <= killed_at - MAX_LOSS_S]  # due to survive
    kept = set(recovered.tolist())
    missing = [i for i in before if i not in kept]
    lost_s = killed_at - published[recovered.max()]
    print(f"published {len(published)} in {RECORD_S} s, {len(before)} of them >= {MAX_LOSS_S} s before "
          f"the kill; recovered {len(recovered)} (missing of those: {len(missing)}); the last recovered "
          f"was published {lost_s:.2f} s before the kill")
    assert len(missing) <= 0.01 * len(before), missing  # nearly all (reliable, local: all in our runs)
    assert list(recovered) == sorted(kept) and recovered[0] == 0  # in order, from the start
    assert len(recovered) >= len(before) > 0.75 * RECORD_S / PERIOD
    assert lost_s < MAX_LOSS_S


WRITER = textwrap.dedent("""
    import os, signal, sys
    sys.path.insert(0, sys.argv[3])
    from actionmap_teleop.ros import bag
    stream = bag.BagStream(sys.argv[1], commit_period=3600.0)  # commits only when told to
    Time = bag.typestore().types["builtin_interfaces/msg/Time"]
    for i in range(100):
        if i == int(sys.argv[2]):
            stream.commit()
        stream.write("/clock_like", "builtin_interfaces/msg/Time", 10**9 + i, Time(sec=i, nanosec=0))
    os.kill(os.getpid(), signal.SIGKILL)  # inside the transaction of the messages after the commit
""")


@pytest.mark.parametrize("committed", [1, 60])
def test_a_writer_killed_inside_a_transaction_leaves_what_it_committed(tmp_path, committed) -> None:
    path = tmp_path / "bag"
    root = Path(bag.__file__).resolve().parents[2]  # the checkout this test imports
    proc = subprocess.run([sys.executable, "-c", WRITER, str(path), str(committed), str(root)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert bag.unfinished_storage(path) == [path / "bag.db3"]
    before = sorted(p.name for p in path.iterdir())
    assert bag.bag_topics(path) == {"/clock_like": "builtin_interfaces/msg/Time"}
    messages = list(bag.iter_messages(path))
    assert [m.msg.sec for m in messages] == list(range(committed))  # the first commit is at once
    assert sorted(p.name for p in path.iterdir()) == before  # reading changed nothing in the bag
