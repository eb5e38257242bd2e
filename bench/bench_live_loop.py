"""The whole live loop across processes: control jitter, late cycles, latency, CPU and RSS per node.

    .venv/bin/python bench/bench_live_loop.py [--seconds 60] [--rates 100 500] [--rt-priority 0 50] [--light]
                                              [--executors lean rclpy]

Starts `sim_robot`, `joy_input` and `mapper` as three processes (each node at the given
rate) and, from this process, plays a joystick: the stick steps between centre and full
deflection every 100 ms, with 50 Hz autorepeat like the joy driver. Printed per rate and
per --rt-priority (the `realtime_priority` parameter of sim_robot and mapper, SCHED_FIFO
as ros2_control does it; 0 = normal scheduling; this recorder then runs at it too):
- late cycles by each control node's own count (`cycles`, `late_cycles` on its status,
  ros/realtime.py: a cycle starting more than 1.5 periods after the previous one);
- the period of the mapper's commands and of the sim's joint states: median and p99 of
  |period − 1/rate| (jitter) and the fraction of late cycles (a gap over 1.5 periods),
  as published (DDS source timestamps, header stamps) and as received here (that plus
  transport and this recorder's own scheduling on the same two cores). The mapper sends
  nothing while halted, so a halt shows up as one long gap there, not in its own count;
- Joy → command latency: from the Joy publish of a stick step to the first command that
  reflects it (median, p99);
- CPU (% of one core) and RSS (MiB) of each node's process, and this recorder's CPU;
- the host's steal time over the run (/proc/stat: on a virtual machine, time the hypervisor
  gave our vCPUs to other guests). On the development VM it was 24-28 % during one 100 Hz
  run, when the mapper's late cycles were 3.4 % (0 % in quieter runs);
- then the same run with a bare rclpy relay (bench/relay.py: Joy in, Float64MultiArray
  out on receipt, same topics, QoS and executor) in the mapper's place: the transport
  floor. A last table puts the mapper's Joy -> command median/p99 and late cycles beside
  the relay's (--no-relay skips it). The CPU model, ISA flags and matmul rate come first.

With --light the recorder does not subscribe to the joint states (about half its load at
500 Hz; the nodes' own counts need no recording). The recorder spins the package's
executor (`make_executor`: LeanExecutor unless ACTIONMAP_TELEOP_EXECUTOR=rclpy is set for the
bench itself; --executors picks the nodes'), not rclpy's by default: it shares
the two cores with the nodes it measures, and with rclpy's it took 30 % of a core at 500 Hz
with --light against 13-16 % (AVX2 AMD EPYC, 2026-12-17, two runs each, while the mapper's
late cycles went from 10.2 and 7.5 % to 1.7 and 4.1 %: a loaded, noisy machine). Each node's stderr goes to
<tmp>/bench_live_loop/<node>.log and is printed if it dies.
Where the Joy -> command time goes (AMD EPYC, avx2, 2 cores shared with other work, load
average 3-9; perf_counter around the mapper's callback parts in a short experiment, not
in this file): one Joy-triggered mapper step, `_on_action` → `_tick`, took ~170 µs median,
of it the MapCommand step ~35-50 µs (the lean NumPy step), the input checks (stamps,
joint pick) ~15-35 µs, building and publishing the command ~10-25 µs, and the status
(motion status, DiagnosticStatus build and publish, after the command went out) ~40 µs.
The latency itself is milliseconds and the same with the bare relay (bench/relay.py) in
the mapper's place: it goes to DDS, the two processes' executors waking up (joy_input,
then mapper or relay; rclpy's SingleThreadedExecutor rebuilds its wait set in Python for
every callback) and the scheduling of six busy processes on two cores, not to the step.
The sim drives the arm into a joint limit within seconds, after which a stick-on step
commands zero (stopped at the bound) and gives no latency sample: the mapper's runs
count fewer stick steps than the relay's.

`--executors lean rclpy` runs everything once per executor kind of the node processes (and the
relay): the package's LeanExecutor (ros/lean_executor.py, the default) and rclpy's
SingleThreadedExecutor (ACTIONMAP_TELEOP_EXECUTOR=rclpy), the baseline it replaced.

rclpy.experimental.EventsExecutor was tried for the nodes and is not offered: in this
Jazzy build it cannot call a subscription callback that takes MessageInfo (the sim's
command callback needs the DDS source timestamp to drop commands by age), and the
process dies with "SystemError: null argument to internal routine".
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from cpu_info import cpu_jiffies, print_header, steal_percent

from actionmap_teleop.graph import Interface, JoySource, live_loop, start_processes, with_overrides
from actionmap_teleop.ros.lean_executor import EXECUTOR_ENV, make_executor

DOMAIN = os.environ.get("ROS_DOMAIN_ID") or "43"  # parallel runs: give each its own ROS_DOMAIN_ID
LOG_DIR = Path(tempfile.gettempdir()) / f"bench_live_loop.{DOMAIN}"  # each node's stderr, for one that died
NODES = ("sim_robot", "joy_input", "mapper")
RELAY = Path(__file__).with_name("relay.py")


@dataclass
class Recording:
    commands: list[tuple[float, float]] = field(default_factory=list)  # (perf_counter, |qdot|)
    command_stamps: list[float] = field(default_factory=list)  # DDS source timestamps: the mapper's cycle
    states: list[float] = field(default_factory=list)  # arrival (perf_counter)
    state_stamps: list[float] = field(default_factory=list)  # the sim's header stamps (its own cycle)
    steps: list[tuple[float, bool]] = field(default_factory=list)  # (perf_counter, stick on?)
    # Each control node's own count (its status: cycles, late_cycles) at the start and end of the run.
    node_cycles: dict[str, list[tuple[int, int]]] = field(default_factory=dict)


def start_nodes(rate: float, rt_priority: int = 0, nodes: tuple[str, ...] = NODES, relay: bool = False,
                executor: str = "lean") -> dict[str, subprocess.Popen]:
    """The live loop's sim, joy_input and mapper (bundled SCN map) as processes, as `ros2 run` starts them.

    With `relay`, bench/relay.py (a bare Joy -> Float64MultiArray relay) runs in the
    mapper's place: the transport floor of the mapper's hop.
    """
    LOG_DIR.mkdir(exist_ok=True)
    rt = {"realtime_priority": rt_priority}
    loop = with_overrides(live_loop(Interface("scn"), JoySource("none")), {
        "sim_robot": {"rate_hz": rate, **rt}, "joy_input": rt, "mapper": {"rate_hz": rate, **rt}})
    specs = [spec for spec in loop if spec.name in nodes and not (relay and spec.name == "mapper")]
    names = [spec.name for spec in specs] + (["relay"] if relay else [])
    logs = {name: (LOG_DIR / f"{name}.log").open("w") for name in names}
    env = dict(os.environ, ROS_DOMAIN_ID=DOMAIN, **{EXECUTOR_ENV: executor})
    procs = start_processes(specs, env, logs)
    if relay:
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        procs["relay"] = subprocess.Popen([sys.executable, str(RELAY)], env=env, stdout=logs["relay"],
                                          stderr=subprocess.STDOUT)
    return procs


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def drive(seconds: float, publish_states: bool = False, rt_priority: int = 0,
          record_states: bool = True, status_nodes: tuple[str, ...] = ("sim_robot", "mapper")) -> Recording:
    """Play the stick and record commands and joint states until `seconds` have passed.

    Without a sim process, `publish_states` stands in for it with the home pose at 100 Hz.
    The recorder keeps every message (a deep queue) and, with rt_priority, runs at that
    SCHED_FIFO priority like the nodes, so that what it measures is not its own lateness.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState, Joy
    from std_msgs.msg import Float64MultiArray

    from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE
    from actionmap_teleop.ros import topics

    os.environ.update(ROS_DOMAIN_ID=DOMAIN, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rec, stick = Recording(), {"on": False}
    if rt_priority:  # before rclpy.init, so that the DDS threads inherit it
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
    rclpy.init()
    node = Node("bench_live_loop")
    record_qos = QoSProfile(depth=10_000, reliability=topics.CONTROL_QOS.reliability,
                            durability=topics.CONTROL_QOS.durability)

    def on_command(msg: Float64MultiArray, info: dict) -> None:
        rec.commands.append((time.perf_counter(), float(np.linalg.norm(msg.data))))
        rec.command_stamps.append(info["source_timestamp"] * 1e-9)

    node.create_subscription(Float64MultiArray, topics.JOINT_VELOCITY_COMMAND, on_command, record_qos)

    def on_state(msg: JointState) -> None:
        rec.states.append(time.perf_counter())
        rec.state_stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)

    if record_states:  # --light: leave the joint states alone, the recorder's largest load
        node.create_subscription(JointState, topics.JOINT_STATES, on_state, record_qos)
    def sample_cycles() -> None:
        """One status message from each control node: its (cycles, late_cycles) now.

        Subscribed only for this moment: status at 500 Hz from two nodes would double what
        the recorder has to take, on the cores the nodes need.
        """
        got: dict[str, tuple[int, int]] = {}

        def on_status(msg: DiagnosticStatus) -> None:
            values = {kv.key: kv.value for kv in msg.values}
            if "cycles" in values:
                got.setdefault(msg.name.lstrip("/"), (int(values["cycles"]), int(values["late_cycles"])))

        subs = [node.create_subscription(DiagnosticStatus, f"/{name}/status", on_status, topics.STATUS_QOS)
                for name in status_nodes]
        # Up to 10 s: a fresh subscription's DDS discovery took over 2 s on the loaded 2-core
        # machine (a run printed "no status"); the counts are differences of two samples.
        deadline = time.monotonic() + 10.0
        while len(got) < len(status_nodes) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        for sub in subs:
            node.destroy_subscription(sub)
        for name, counts in got.items():
            rec.node_cycles.setdefault(name, []).append(counts)

    joy_pub = node.create_publisher(Joy, topics.JOY, 10)

    def publish_joy() -> None:
        msg = Joy(axes=[0.0, 1.0 if stick["on"] else 0.0], buttons=[0] * 4)
        msg.header.stamp = node.get_clock().now().to_msg()
        joy_pub.publish(msg)

    def toggle() -> None:
        stick["on"] = not stick["on"]
        rec.steps.append((time.perf_counter(), stick["on"]))
        publish_joy()

    def publish_state() -> None:
        msg = JointState(name=list(ARM_JOINTS), position=READY_POSE.tolist())
        msg.header.stamp = node.get_clock().now().to_msg()
        state_pub.publish(msg)

    if publish_states:
        state_pub = node.create_publisher(JointState, topics.JOINT_STATES, topics.CONTROL_QOS)
        node.create_timer(0.01, publish_state)
    node.create_timer(0.02, publish_joy)
    # One executor for the whole run: rclpy.spin_once(node) adds and removes the node on
    # every call, which at 1000 messages/s costs the recorder more than the nodes it measures.
    executor = make_executor()
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 90.0
        while not rec.commands and time.monotonic() < deadline:  # start-up and discovery
            executor.spin_once(timeout_sec=0.05)
        rec.commands.clear()
        rec.command_stamps.clear()
        rec.states.clear()  # the run starts now, not at the first message
        rec.state_stamps.clear()
        sample_cycles()
        node.create_timer(0.1, toggle)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        sample_cycles()
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()
        if rt_priority:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return rec


def period_figures(times: list[float], rate: float) -> str:
    """Jitter of the gaps, and late cycles: gaps over 1.5 periods per expected cycle.

    The mapper also steps when a fresh action arrives (step_on_input), so its stream
    holds extra, early commands; those shorten gaps and are not late. Lateness is
    therefore counted per expected cycle (duration × rate), not per gap.
    """
    t = np.asarray(times)
    gaps = np.diff(t)
    if len(gaps) == 0:
        return "no messages"
    jitter = np.abs(gaps - 1.0 / rate) * 1e3
    expected = (t[-1] - t[0]) * rate
    late = np.sum(gaps > 1.5 / rate) / expected * 100
    return (f"{len(t)} msgs, |gap - period| median {np.median(jitter):.3f} ms "
            f"p99 {np.percentile(jitter, 99):.3f} ms, max gap {gaps.max() * 1e3:.1f} ms, "
            f"late cycles {late:.3f} %")


def latencies_ms(rec: Recording) -> np.ndarray:
    t = np.array([c[0] for c in rec.commands])
    moving = np.array([c[1] > 1e-9 for c in rec.commands])
    out = []
    for t_step, on in rec.steps:
        after = np.nonzero((t > t_step) & (moving == on))[0]
        if len(after):
            out.append(t[after[0]] - t_step)
    return np.asarray(out) * 1e3


def node_figures(counts: list[tuple[int, int]] | None) -> str:
    if not counts or len(counts) < 2:
        return "no status"
    cycles, late = counts[-1][0] - counts[0][0], counts[-1][1] - counts[0][1]
    return f"{late} of {cycles} cycles late, {100 * late / max(cycles, 1):.3f} %"


def bench(rate: float, seconds: float, rt_priority: int, light: bool = False,
          relay: bool = False, executor: str = "lean") -> dict[str, float]:
    """One run; prints its figures and returns the latency median/p99 (ms) and late-cycle %."""
    procs = start_nodes(rate, rt_priority, relay=relay, executor=executor)
    try:
        time.sleep(0.5)
        cpu0 = {n: cpu_seconds(p.pid) for n, p in procs.items()}
        own0 = cpu_seconds(os.getpid())
        t0, jiffies0 = time.monotonic(), cpu_jiffies()
        rec = drive(seconds, rt_priority=rt_priority, record_states=not light,
                    status_nodes=("sim_robot",) if relay else ("sim_robot", "mapper"))
        wall, steal = time.monotonic() - t0, steal_percent(jiffies0, cpu_jiffies())
        cpu = {n: (cpu_seconds(p.pid) - cpu0[n]) / wall * 100 for n, p in procs.items()}
        cpu["recorder (this process)"] = (cpu_seconds(os.getpid()) - own0) / wall * 100
        rss = {n: rss_mib(p.pid) for n, p in procs.items()}
    finally:
        for name, p in procs.items():
            if p.poll() is not None:
                print(f"   !! {name} exited with {p.returncode} during the run; its stderr is in "
                      f"{LOG_DIR / (name + '.log')}:\n" + (LOG_DIR / f"{name}.log").read_text()[-1500:])
        for p in procs.values():
            p.terminate()
        for name, p in procs.items():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                print(f"   !! {name} did not exit within 10 s of SIGTERM: killed")
                p.kill()
                p.wait()
    lat = latencies_ms(rec)
    sched = f"SCHED_FIFO priority {rt_priority}" if rt_priority else "default scheduling"
    what = "sim_robot, joy_input and the bare relay (bench/relay.py) in the mapper's place" if relay else (
        "three node processes")
    print(f"== {rate:g} Hz, {seconds:g} s, {what} ({executor} executors, {sched})")
    if not relay:
        print(f"   mapper's own count (its status): {node_figures(rec.node_cycles.get('mapper'))}")
    print(f"   sim's own count (its status): {node_figures(rec.node_cycles.get('sim_robot'))}")
    sender = "relay" if relay else "mapper"
    if relay:  # the relay answers each action only: no period of its own to judge
        print(f"   relay commands, as received: {len(rec.commands)} msgs (one per action)")
    else:
        print("   mapper commands, as published (DDS source stamps): "
              f"{period_figures(rec.command_stamps, rate)}")
        print(f"   mapper commands, as received: {period_figures([c[0] for c in rec.commands], rate)}")
    if not light:
        print(f"   sim joint states, as received: {period_figures(rec.states, rate)}")
        print(f"   sim joint states, as published (header stamps): {period_figures(rec.state_stamps, rate)}")
    print(f"   Joy -> command latency over {len(lat)} stick steps: median {np.median(lat):.2f} ms, "
          f"p99 {np.percentile(lat, 99):.2f} ms")
    print("   per node (CPU % of one core over the run including start-up, RSS MiB): " + ", ".join(
        f"{n} {cpu[n]:.0f} % {rss[n]:.0f} MiB" for n in procs)
          + f"; recorder (this process) {cpu['recorder (this process)']:.0f} %")
    print(f"   host steal time over the run: {steal:.1f} % of the machine's CPU time (the hypervisor "
          "running other guests on our vCPUs)")
    late = float("nan")
    counts = rec.node_cycles.get(sender)
    if counts and len(counts) >= 2:
        late = 100 * (counts[-1][1] - counts[0][1]) / max(counts[-1][0] - counts[0][0], 1)
    return {"median": float(np.median(lat)), "p99": float(np.percentile(lat, 99)), "late": late,
            "steal": steal}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 500.0])
    parser.add_argument("--light", action="store_true",
                        help="the recorder does not take the joint states (less load on the two cores)")
    parser.add_argument("--rt-priority", type=int, nargs="+", default=[0],
                        help="SCHED_FIFO priority of the node processes, 0: default scheduling (default 0)")
    parser.add_argument("--executors", nargs="+", choices=("lean", "rclpy"), default=["lean"],
                        help="executor kinds of the node processes, each a run (default: lean)")
    parser.add_argument("--no-relay", action="store_true",
                        help="skip the bare-relay run (the transport floor) after each mapper run")
    args = parser.parse_args()
    print_header()
    summary = []
    for rate in args.rates:
        for priority in args.rt_priority:
            for executor in args.executors:
                ours = bench(rate, args.seconds, priority, args.light, executor=executor)
                floor = None if args.no_relay else bench(rate, args.seconds, priority, args.light, relay=True,
                                                         executor=executor)
                summary.append((rate, priority, executor, ours, floor))
    print("== Joy -> command latency (ms), mapper vs the bare relay in its place, same QoS and executor")
    for rate, priority, executor, ours, floor in summary:
        line = (f"   {rate:5g} Hz rt {priority:2d} {executor:5s}: mapper median {ours['median']:.2f} "
                f"p99 {ours['p99']:.2f}, mapper late cycles {ours['late']:.3f} % "
                f"(steal {ours['steal']:.1f} %)")
        if floor:
            line += (f"; relay median {floor['median']:.2f} p99 {floor['p99']:.2f}; "
                     f"p99 mapper - relay {ours['p99'] - floor['p99']:+.2f} ms")
        print(line)


if __name__ == "__main__":
    main()
