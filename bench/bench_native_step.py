#!/usr/bin/env python3
"""What a native (C++) fused step would gain: SCN's plain objective, Python vs C++ ATen calls.

    python bench/bench_native_step.py [--batches 128 256] [--rounds 6]

Compiles bench/native/scn_step.cpp with torch.utils.cpp_extension (g++ and ninja; about
half a minute the first time), a line-for-line C++ copy of FusedStep._plain for SCN
(forward and backward into the same preallocated buffers and the same flat gradient).
Checks that both write bit-identical gradients and losses, then times one forward +
backward (no Adam) of each at one thread, interleaved in rounds, and prints the median and
p99 microseconds and the ratio of the medians. Not used by training: an experiment for
issue 4 (the training speed target).
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time
from pathlib import Path

import torch
from torch.utils.cpp_extension import load

from actionmap_teleop.maps.models import build_map
from actionmap_teleop.train.fused import FusedStep

SOURCE = Path(__file__).resolve().parent / "native" / "scn_step.cpp"


def mlp_args(mlp, B: int) -> tuple:
    acts, pre, gin = mlp._buffers(B)
    layers = mlp.layers
    return ([L[0] for L in layers], [L[1] for L in layers], [L[2] for L in layers], [L[3] for L in layers],
            acts, pre, gin, [L[4] for L in layers])


def native_args(step: FusedStep, u: torch.Tensor, x: torch.Tensor, xdot: torch.Tensor) -> tuple:
    """The C++ function's arguments: the step's own weights, gradients and buffers for this batch size."""
    B, dec, none = x.shape[0], step.dec, torch.empty(0)
    bufs = dec._buffers(B)
    dec.phi.forward(x)  # allocates φ's buffers for B
    return (*mlp_args(step.enc, B), *mlp_args(dec.phi, B),
            [L[0] for L in dec.layers], [L[1] for L in dec.layers], [L[2] for L in dec.layers],
            [L[3] for L in dec.layers], dec.outer_forward, dec.go_route,
            [none if hp is None else hp for hp in dec.hperm],
            [b["out"] for b in bufs], [b["gz"] for b in bufs], [b["gpre"] for b in bufs],
            [b["pzf"] if "pzf" in b else b["y"] for b in bufs],
            [b["go"] if "go" in b else b["pgphi"] for b in bufs],
            [b.get("pgz", none) for b in bufs], *dec._gphi[B], step._buffers(B)["diff"], step.loss_sum,
            u, x, xdot, float(B))


def timed(f, reps: int = 200) -> list[float]:
    for _ in range(30):
        f()
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        out.append(time.perf_counter() - t0)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[128, 256])
    parser.add_argument("--rounds", type=int, default=6)
    args = parser.parse_args()
    t0 = time.perf_counter()
    build = Path.home() / ".cache" / "actionmap_teleop" / "bench_native"
    build.mkdir(parents=True, exist_ok=True)
    ext = load("actionmap_scn_step", [str(SOURCE)], extra_cflags=["-O2"], build_directory=str(build))
    print(f"built {SOURCE.name} in {time.perf_counter() - t0:.1f} s; torch {torch.__version__}, 1 thread")
    torch.set_num_threads(1)
    torch.manual_seed(0)
    enc, dec = build_map("scn")
    py = FusedStep(copy.deepcopy(enc), copy.deepcopy(dec), 1e-3, odd=False)
    cx = FusedStep(copy.deepcopy(enc), copy.deepcopy(dec), 1e-3, odd=False)
    g = torch.Generator().manual_seed(0)
    for B in args.batches:
        u = torch.cat([torch.randn(B, 7, generator=g), 0.3 * torch.randn(B, 7, generator=g)], dim=1)
        x, xdot = u[:, :7], u[:, 7:]
        nargs = native_args(cx, u, x, xdot)
        py._plain(u, x, xdot, B)
        ext.scn_plain(*nargs)
        same = (torch.equal(py.flat.param.grad, cx.flat.param.grad)
                and py.take_loss_sum() == cx.take_loss_sum())
        times: dict[str, list[float]] = {"python": [], "native": []}
        for _ in range(args.rounds):
            times["python"] += timed(lambda: py._plain(u, x, xdot, B))  # noqa: B023 (called right here)
            times["native"] += timed(lambda: ext.scn_plain(*nargs))  # noqa: B023
        med = {k: statistics.median(v) for k, v in times.items()}
        p99 = {k: sorted(v)[int(0.99 * len(v))] for k, v in times.items()}
        print(f"batch {B}: gradients and loss bit-identical: {same}")
        for k in times:
            print(f"  {k:6s}: median {med[k] * 1e6:7.0f} us, p99 {p99[k] * 1e6:7.0f} us")
        print(f"  native / python: {med['native'] / med['python']:.2f} of the time "
              f"({len(times['native'])} steps each)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
