"""Mapper speed: one control step (lean, TorchScript, eager, plain NumPy: same run), Joy -> command latency.

    .venv/bin/python bench/bench_mapper.py [--steps 3000] [--seconds 10] [--rates 100 500]

Prints the CPU (model, ISA flags, fp32 matmul rate: bench/cpu_info.py) first; figures
from different CPUs differ ~4x, so compare the ratios of one run.

Part 1 times one mapper step on one state (a fresh random state and action every step),
for the bundled SCN, SCL and AE maps, in one process on one thread, the variants taking
turns in blocks of 25 steps (same machine load for all; the mapper runs only one):
- `lean`: `MapCommand` as the mapper runs it (the default: maps.lean_step + the Python
  limiter; limits and checks included);
- `torchscript`: `MapCommand.definition`, the TorchScript module + NumPy limits;
- `eager`: the same definition with the weights in an eager `DeployedMap`;
- `numpy plain`: a forward only (no limits, no checks) of the same map written the
  straightforward way: weights as float64 arrays, `np.tanh(W @ x + b)` per layer.
Ratios are of medians. Measured on an AMD EPYC (avx2+ fma+ avx512f-, 2 cores shared
with other work, load average ~6), SCN: lean 28 µs median (p99 102 µs), TorchScript
220 µs, numpy plain 58 µs (7.8x and 2.03x; in two earlier runs 2.0x and 1.98x); the
other p99s were milliseconds (other tenants' preemption). Quote the run's own output.

Part 2 runs `joy_input` and `mapper` as processes and, from this process, publishes Joy
and JointState and listens to the joint-velocity commands over DDS (bench_live_loop.py's
stick and measures: the latency is from the Joy publish of a stick step to the first
command that reflects it; a cycle is late when no command came for 1.5 periods).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from bench_live_loop import drive, latencies_ms, period_figures, start_nodes
from cpu_info import print_header

ROOT = Path(__file__).resolve().parents[1]
KINDS = ("scn", "scl", "ae")
BLOCK = 25  # steps of one variant in a row: one variant's weights do not evict the next's every step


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


def plain_numpy(action_map):
    """f(q, a) in rad/s, the straightforward NumPy way (float64 arrays, one expression per layer)."""
    meta = action_map.metadata
    w = {k: v.detach().double().numpy() for k, v in action_map.module.state_dict().items()}
    mean, std = w["state_mean"], w["state_std"]
    a_scale, v_scale = float(w["action_scale"]), float(w["velocity_scale"]) * action_map._per_second
    limit = meta.max_action_norm

    def dense(prefix: str, x: np.ndarray, final_tanh: bool) -> np.ndarray:
        idx = sorted({int(k[len(prefix):].split(".")[0]) for k in w if k.startswith(prefix)})
        for j, i in enumerate(idx):
            x = w[f"{prefix}{i}.weight"] @ x + w[f"{prefix}{i}.bias"]
            if j < len(idx) - 1 or final_tanh:
                x = np.tanh(x)
        return x

    layers = sorted({int(k.split(".")[2]) for k in w if k.startswith("decoder.layers.")})
    tensor = [(w[f"decoder.layers.{i}.H"].reshape(len(w[f"decoder.layers.{i}.B"]), -1),
               w[f"decoder.layers.{i}.B"]) for i in layers]

    def forward(q: np.ndarray, a: np.ndarray) -> np.ndarray:
        norm = np.linalg.norm(a)
        if norm > limit:
            a = a * (limit / norm)
        x, a = (q - mean) / std, a * a_scale
        if meta.kind == "scn":
            phi, z = dense("decoder.phi.", x, True), a
            for i, (H, B) in enumerate(tensor):
                z = H @ np.outer(phi, z).ravel() + B @ z
                if i < len(tensor) - 1:
                    z = np.tanh(z)
            return z * v_scale
        if meta.kind == "scl":
            m = dense("decoder.net.", x, False).reshape(len(q), -1)
            cols = []
            for j in range(m.shape[1]):
                v = m[:, j]
                for u in cols:
                    v = v - (v @ u) * u
                cols.append(v / max(np.linalg.norm(v), 1e-12))
            return np.stack(cols, axis=1) @ a * v_scale
        return dense("decoder.net.", np.concatenate([x, a]), False) * v_scale

    return forward


def bench_step(steps: int) -> None:
    import torch

    from actionmap_teleop.control.map_command import MapCommand
    from actionmap_teleop.maps.model_file import load_map
    from actionmap_teleop.resources import model_file
    from actionmap_teleop.robot.panda import READY_POSE

    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    print(f"== one mapper step on one state, {steps} steps each, in turns of {BLOCK}, 1 thread")
    for kind in KINDS:
        scripted = load_map(model_file(f"{kind}.pt"))
        eager = load_map(model_file(f"{kind}.pt"))
        eager.module = eager_copy(scripted)
        lean = MapCommand(scripted)
        assert lean.lean is not None, f"no lean step for {kind}"
        plain = plain_numpy(scripted)
        probe = (READY_POSE + 0.1, np.array([0.3, -0.5]))
        assert np.allclose(plain(*probe), scripted.joint_velocity(*probe), atol=1e-5), "plain forward wrong"
        steps_by_name = {"lean": lean, "torchscript": lean.definition,
                         "eager": MapCommand(eager, lean=False), "numpy plain": plain}
        times: dict[str, list[float]] = {name: [] for name in steps_by_name}
        for _ in range(0, steps, BLOCK):
            block = [(READY_POSE + rng.normal(0, 0.05, 7), rng.uniform(-1, 1, 2)) for _ in range(BLOCK)]
            for name, step in steps_by_name.items():  # interleaved by block: same machine load for all
                for q, a in block:
                    t0 = time.perf_counter()
                    step(q, a)
                    times[name].append(time.perf_counter() - t0)
        med = {name: np.median(t) for name, t in times.items()}
        for i, (name, t) in enumerate(times.items()):
            extra = ("   torchscript/lean {:.1f}x   numpy plain/lean {:.2f}x".format(
                med["torchscript"] / med["lean"], med["numpy plain"] / med["lean"]) if name == "lean"
                else f"   {name}/lean {med[name] / med['lean']:.1f}x")
            print(f"{kind.upper() if i == 0 else '':4s} {name:12s} {percentiles(t)}{extra}")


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
    parser.add_argument("--rates", type=float, nargs="*", default=[100.0, 500.0],
                        help="latency runs (none: the step only)")
    args = parser.parse_args()
    print_header()
    bench_step(args.steps)
    for rate in args.rates:
        bench_latency(rate, args.seconds)


if __name__ == "__main__":
    main()
