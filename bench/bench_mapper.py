"""Mapper speed: one control step (TorchScript vs eager, same run) and Joy -> command latency.

    .venv/bin/python bench/bench_mapper.py [--steps 3000] [--seconds 10] [--rates 100 500]

Part 1 times `MapCommand` on one state, as the mapper's timer runs it, for the bundled
SCN, SCL and AE maps: with the TorchScript module from the model file, and with the same
weights in an eager `DeployedMap`, interleaved in one process on one thread.

Part 2 runs `joy_input` and `mapper` as processes and, from this process, publishes Joy
and JointState and listens to the joint-velocity commands over DDS (bench_live_loop.py's
stick and measures: the latency is from the Joy publish of a stick step to the first
command that reflects it; a cycle is late when no command came for 1.5 periods).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from bench_live_loop import drive, latencies_ms, period_figures, start_nodes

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


def bench_latency(rate: float, seconds: float) -> None:
    """joy_input and mapper as processes; this one plays the stick and stands in for the sim."""
    procs = start_nodes(rate, nodes=("joy_input", "mapper"))
    try:
        rec = drive(seconds, publish_states=True)
    finally:
        for proc in procs.values():
            proc.terminate()
            proc.wait(timeout=10)
    lat = latencies_ms(rec)
    print(f"== {rate:g} Hz mapper, joy_input and mapper processes, {len(lat)} stick steps")
    print(f"   Joy -> command latency: median {np.median(lat):.2f} ms   p99 {np.percentile(lat, 99):.2f} ms")
    print(f"   commands: {period_figures([c[0] for c in rec.commands], rate)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 500.0])
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}")
    bench_step(args.steps)
    for rate in args.rates:
        bench_latency(rate, args.seconds)


if __name__ == "__main__":
    main()
