"""Mapper speed: one control step (TorchScript vs eager, same run) and Joy -> command latency.

    .venv/bin/python bench/bench_mapper.py [--steps 3000] [--seconds 10] [--rates 100 500]

Part 1 times `MapCommand` on one state, as the mapper's timer runs it, for the bundled
SCN, SCL and AE maps: with the TorchScript module from the model file, and with the same
weights in an eager `DeployedMap`, interleaved in one process on one thread.

Part 2 runs `joy_input` + `mapper` in a child process and, from this process, publishes
Joy and JointState and listens to the joint-velocity commands over DDS. The stick steps
between 0 and full deflection every 100 ms; the latency is the time from the Joy publish
of a step to the first command that reflects it (it includes waiting for the mapper's
next timer tick, so its floor is about half a period). A cycle is late when the gap
between two commands exceeds 1.5 periods.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
KINDS = ("scn", "scl", "ae")


def percentiles(samples_s: list[float]) -> str:
    us = np.asarray(samples_s) * 1e6
    return f"median {np.median(us):7.1f} us   p99 {np.percentile(us, 99):7.1f} us"


def eager_copy(action_map):
    """The file's weights in an eager DeployedMap (same maths, no TorchScript)."""
    import torch

    from actionmap_teleop.maps.model_file import DeployedMap
    from actionmap_teleop.maps.models import build_map

    meta = action_map.metadata
    _, decoder = build_map(meta.kind)
    eager = DeployedMap(decoder, torch.tensor(meta.state_mean), torch.tensor(meta.state_std),
                        meta.velocity_scale, meta.action_scale)
    eager.load_state_dict(action_map.module.state_dict())
    return eager.eval()


def bench_step(steps: int) -> None:
    import torch

    from actionmap_teleop.control.map_command import MapCommand
    from actionmap_teleop.maps.model_file import load_map
    from actionmap_teleop.resources import model_file
    from actionmap_teleop.robot.panda import READY_POSE

    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    print(f"== one mapper step (MapCommand on one state), {steps} steps each, 1 thread")
    for kind in KINDS:
        scripted = load_map(model_file(f"{kind}.pt"))
        eager = load_map(model_file(f"{kind}.pt"))
        eager.module = eager_copy(scripted)
        commands = {"torchscript": MapCommand(scripted), "eager": MapCommand(eager)}
        times: dict[str, list[float]] = {name: [] for name in commands}
        for _ in range(steps):
            q = READY_POSE + rng.normal(0, 0.05, 7)
            a = rng.uniform(-1, 1, 2)
            for name, command in commands.items():  # interleaved: same machine load for both
                t0 = time.perf_counter()
                command(q, a)
                times[name].append(time.perf_counter() - t0)
        ts, ea = np.median(times["torchscript"]), np.median(times["eager"])
        print(f"{kind.upper():4s} torchscript {percentiles(times['torchscript'])}")
        print(f"{'':4s} eager       {percentiles(times['eager'])}   eager/torchscript {ea / ts:.2f}x")


def run_child(rate: float) -> None:
    """joy_input + mapper on one executor (the process under test)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from actionmap_teleop.nodes.joy_input import JoyInputNode
    from actionmap_teleop.nodes.mapper import MapperNode

    rclpy.init()
    executor = SingleThreadedExecutor()
    for node in (JoyInputNode(), MapperNode(overrides={"rate_hz": rate})):
        executor.add_node(node)
    with contextlib.suppress(KeyboardInterrupt):
        executor.spin()


def bench_latency(rate: float, seconds: float) -> None:
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState, Joy
    from std_msgs.msg import Float64MultiArray

    from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE
    from actionmap_teleop.ros import topics

    env = dict(os.environ, ROS_DOMAIN_ID="42", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    child = subprocess.Popen([sys.executable, __file__, "--child", str(rate)], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.environ.update(ROS_DOMAIN_ID="42", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rclpy.init()
    node = Node("bench_mapper")
    arrivals: list[tuple[float, float]] = []  # (perf_counter, |command|)
    node.create_subscription(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND,
                             lambda m: arrivals.append((time.perf_counter(), float(np.linalg.norm(m.data)))),
                             topics.CONTROL_QOS)
    joy_pub = node.create_publisher(Joy, topics.JOY, 10)
    state_pub = node.create_publisher(JointState, topics.JOINT_STATES, topics.CONTROL_QOS)
    steps: list[tuple[float, bool]] = []  # (perf_counter of the Joy publish, stick on?)
    stick = {"on": False}

    def publish_joy() -> None:
        msg = Joy(axes=[0.0, 1.0 if stick["on"] else 0.0], buttons=[0] * 4)
        msg.header.stamp = node.get_clock().now().to_msg()
        joy_pub.publish(msg)

    def publish_state() -> None:
        msg = JointState(name=list(ARM_JOINTS), position=READY_POSE.tolist())
        msg.header.stamp = node.get_clock().now().to_msg()
        state_pub.publish(msg)

    def toggle() -> None:
        stick["on"] = not stick["on"]
        steps.append((time.perf_counter(), stick["on"]))
        publish_joy()

    node.create_timer(0.01, publish_state)
    node.create_timer(0.02, publish_joy)  # a joy driver's autorepeat
    try:
        deadline = time.monotonic() + 60.0
        while not arrivals and time.monotonic() < deadline:  # child start-up and discovery
            rclpy.spin_once(node, timeout_sec=0.05)
        node.create_timer(0.1, toggle)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.01)
    finally:
        child.terminate()
        child.wait(timeout=10)
        node.destroy_node()
        rclpy.shutdown()
    report_latency(rate, steps, arrivals)


def report_latency(rate: float, steps: list[tuple[float, bool]], arrivals: list[tuple[float, float]]) -> None:
    t = np.array([a[0] for a in arrivals])
    moving = np.array([a[1] > 1e-9 for a in arrivals])
    latencies = []
    for t_step, on in steps:
        after = np.nonzero((t > t_step) & (moving == on))[0]
        if len(after):
            latencies.append(t[after[0]] - t_step)
    window = t[t >= steps[0][0]] if steps else t
    gaps = np.diff(window)
    late = float(np.mean(gaps > 1.5 / rate)) if len(gaps) else float("nan")
    lat, gap = np.asarray(latencies) * 1e3, gaps * 1e3
    print(f"== {rate:g} Hz mapper, two processes: {len(window)} commands, {len(latencies)} stick steps")
    print(f"   Joy -> command latency: median {np.median(lat):.2f} ms   p99 {np.percentile(lat, 99):.2f} ms")
    print(f"   command period: median {np.median(gap):.2f} ms   p99 {np.percentile(gap, 99):.2f} ms"
          f"   late cycles (> 1.5 periods): {late * 100:.2f} %")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 500.0])
    parser.add_argument("--child", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        run_child(args.child)
        return
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}")
    bench_step(args.steps)
    for rate in args.rates:
        bench_latency(rate, args.seconds)


if __name__ == "__main__":
    main()
