"""The executables as separate processes: joy_player -> joy_input -> /action, over DDS.

joy_player exits by itself (code 0) when the bag ends; joy_input stops cleanly on SIGINT.
"""

import os
import signal
import subprocess
import sys

import pytest
from rclpy.qos import QoSProfile
from ros_graph import RosGraph
from sensor_msgs.msg import Joy

from actionmap_teleop.ros import topics
from actionmap_teleop.ros.bag import write_joy_bag


def _start(module, domain_id, *ros_args):
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain_id)}
    cmd = [sys.executable, "-m", f"actionmap_teleop.nodes.{module}", "--ros-args", *ros_args]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_player_and_joy_input_processes(tmp_path):
    # 1.5 s: stick up for 1 s, then centred; 20 Hz.
    samples = [(int(i * 0.05e9), [0.0, 1.0 if i < 20 else 0.0], [0]) for i in range(30)]
    write_joy_bag(tmp_path / "bag", samples)
    got: list[Joy] = []
    with RosGraph() as g:
        listener = g.node("listener").create_subscription(Joy, topics.ACTION, got.append,
                                                          QoSProfile(depth=100))
        joy_input = _start("joy_input", g.domain_id)
        player = None
        try:
            # The player waits for joy_input only: the listener must hear joy_input first (discovery
            # took seconds in a CI run, which then saw none of the 1.5 s played).
            assert g.spin_until(lambda: listener.get_publisher_count() >= 1, timeout=30.0), \
                "the listener never matched joy_input's /action"
            player = _start("joy_player", g.domain_id, "-p", f"bag_path:={tmp_path / 'bag'}")
            assert g.spin_until(lambda: player.poll() is not None, timeout=40.0), "player did not exit"
            out = player.communicate()[0]
            assert player.returncode == 0, out
            assert "finished: played 30 messages" in out
            g.spin_for(0.3)
            up = [m for m in got if m.axes[1] > 0.9]
            assert len(up) >= 15, len(got)
            assert list(got[-1].axes) == [0.0, 0.0]  # the player's final zero, mapped
        finally:
            if player is not None and player.poll() is None:
                player.kill()
            joy_input.send_signal(signal.SIGINT)
            try:
                rc = joy_input.wait(timeout=10)
            except subprocess.TimeoutExpired:
                joy_input.kill()
                pytest.fail("joy_input did not stop on SIGINT")
        assert rc == 0, joy_input.communicate()[0]
