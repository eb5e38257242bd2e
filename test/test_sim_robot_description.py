"""sim_robot publishes the URDF it simulates on /robot_description, latched as
robot_state_publisher does: a subscriber joining late gets it, it parses, its moving
joints are the JointState's, and every mesh it names is a file on this machine."""

from __future__ import annotations

import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path
from urllib.parse import unquote, urlparse

import pinocchio as pin
import pytest
import yaml
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from ros_graph import RosGraph
from sim_probe import SimProbe
from std_msgs.msg import String

from actionmap_teleop.robot.panda import find_panda_urdf, mesh_uris
from actionmap_teleop.ros import topics


def _late_description(g: RosGraph, probe: SimProbe) -> str:
    g.spin_for(0.5)  # the sim published its description at start-up, long before we subscribe
    got: list[String] = []
    late = g.node("late_viewer")
    late.create_subscription(String, topics.ROBOT_DESCRIPTION, got.append, topics.LATCHED_QOS)
    assert g.spin_until(lambda: bool(got), 5.0), "a late subscriber got no /robot_description"
    g.spin_for(0.2)
    assert len(got) == 1, "published more than once"
    return got[0].data


def test_late_subscriber_gets_a_urdf_with_the_joint_states_joints_and_existing_meshes() -> None:
    assert topics.LATCHED_QOS.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert topics.LATCHED_QOS.reliability == ReliabilityPolicy.RELIABLE and topics.LATCHED_QOS.depth == 1
    with RosGraph() as g:
        probe = SimProbe(g)
        urdf = _late_description(g, probe)
        joint_names = list(probe.states[-1].name)

    model = pin.buildModelFromXML(urdf)  # what robot_state_publisher and the sim read
    assert list(model.names)[1:] == joint_names
    root = ET.fromstring(urdf)
    moving = [j.get("name") for j in root.iter("joint") if j.get("type") != "fixed"]
    assert moving == joint_names
    assert {link.get("name") for link in root.iter("link")} >= {"panda_link0", "panda_hand"}

    uris = mesh_uris(urdf)
    assert len(uris) == len(mesh_uris(find_panda_urdf().read_text())) >= 10  # visuals and collisions
    assert "package://" not in urdf
    for uri in uris:
        parsed = urlparse(uri)
        assert parsed.scheme == "file", uri
        assert Path(unquote(parsed.path)).is_file(), uri
    assert any(u.endswith(".dae") for u in uris) and any(u.endswith(".stl") for u in uris)


def test_ros2_topic_echo_gets_the_description() -> None:
    """The real ros2 CLI (a separate process, its own discovery) receives the latched URDF."""
    ros2 = shutil.which("ros2")
    if ros2 is None:
        pytest.skip("the ros2 CLI is not on PATH (../shared/tools/ros2cli installs it)")
    with RosGraph() as g:
        probe = SimProbe(g)
        env = dict(os.environ, ROS_DOMAIN_ID=str(g.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        cmd = [ros2, "topic", "echo", "--once", "--no-daemon", "--full-length",
               "--qos-durability", "transient_local", "--qos-reliability", "reliable",
               topics.ROBOT_DESCRIPTION, "std_msgs/msg/String"]
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            assert g.spin_until(lambda: proc.poll() is not None, 30.0), "ros2 topic echo got nothing in 30 s"
        finally:
            if proc.poll() is None:
                proc.kill()
        out = proc.stdout.read()
        assert proc.returncode == 0, out
    urdf = yaml.safe_load(out.split("\n---")[0])["data"]
    assert list(pin.buildModelFromXML(urdf).names)[1:] == list(probe.states[-1].name)
    assert "file://" in urdf and "package://" not in urdf
