#!/usr/bin/env python3
"""Training speed: the fast loop `train` uses vs the textbook PyTorch loop.

    python bench/bench_training.py [--data robotasks9-pose:<dir>/<task>] [--threads 1 2]
                                   [--epochs 4] [--rounds 7] [--kind scn]

Trains the same model (same initial weights, same mini-batches) with several loops on one
RoboTasks9 task in pose space: the reference (autograd + torch.optim.Adam) and the fast
loop, on T torch threads, and for T > 1 the fast loop again with each mini-batch split over
T processes of one thread each ("fast fp32 Tp": TrainSettings.processes, train --processes),
and for SCN the native step (the step and Adam in C++, train --native) on one process and
on T, and "auto", the path `train` chooses by default (train.autotune's rule: these are the
figures it rests on, README "Which path trains"), in interleaved rounds of
`--epochs` epochs (the order rotates) so all see the same machine load (other processes
share these cores: the load average is printed). Prints, per loop and thread count, the
median (min–max) seconds per 1000 epochs, samples/s, achieved GFLOP/s (the same FLOP
count for all: torch.utils.flop_counter on the reference step, forward + backward) next to
a measured large fp32 matmul rate, the last epoch's training loss (all train the same
weights from the same start, so these agree up to the drift of rounding differences), and
each fast loop's speed-up over the reference (median of the per-round ratios, and the
ratio of the fastest rounds: other tenants of a shared machine only ever add time). Only
training epochs are timed, and in every round each loop first runs one untimed epoch (in
training the worker processes never idle for long; here they wait while the other loops
run).
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import time
from dataclasses import replace
from pathlib import Path

import torch
from cpu_info import print_header
from torch.utils.flop_counter import FlopCounterMode

from actionmap_teleop.data.preprocess import Normalisation
from actionmap_teleop.maps.losses import map_loss
from actionmap_teleop.maps.models import KINDS, build_map
from actionmap_teleop.train.autotune import auto_settings
from actionmap_teleop.train.loop import _FastLoop, _ReferenceLoop
from actionmap_teleop.train.native import NativeUnavailableError
from actionmap_teleop.train.native import covers as covers_native
from actionmap_teleop.train.native import load as load_native
from actionmap_teleop.train.pipeline import prepare_data
from actionmap_teleop.train.settings import TrainSettings

DEFAULT_DIR = Path(__file__).resolve().parents[2] / "shared" / "datasets" / "robotasks9"


def matmul_gflops(n: int = 2048, reps: int = 10) -> float:
    a, b = torch.randn(n, n), torch.randn(n, n)
    torch.mm(a, b)
    t0 = time.perf_counter()
    for _ in range(reps):
        torch.mm(a, b)
    return 2 * n**3 * reps / (time.perf_counter() - t0) / 1e9


def step_flops(kind: str, x: torch.Tensor, xdot: torch.Tensor, batch: int, odd: bool) -> int:
    """FLOPs of one epoch of reference steps (matmuls, forward + backward), as torch counts them."""
    enc, dec = build_map(kind)
    total = 0
    n = x.shape[0]
    for size in [batch] * (n // batch) + ([n % batch] if n % batch else []):
        with FlopCounterMode(display=False) as counter:
            map_loss(enc, dec, x[:size], xdot[:size], odd).total.backward()
        total += counter.get_total_flops()
    return total


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=f"robotasks9-pose:{DEFAULT_DIR}/pouring")
    parser.add_argument("--kind", default="scn", choices=KINDS)
    parser.add_argument("--odd-loss", action="store_true")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--epochs", type=int, default=4, help="epochs per timed round")
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    print_header(matmul=False)  # CPU model and ISA flags; the matmul rate follows per thread count

    split = prepare_data(args.data, joint_space=False)
    norm = Normalisation.fit(split.train.x, split.train.xdot)
    x = torch.tensor(norm.normalise_state(split.train.x), dtype=torch.float32)
    xdot = torch.tensor(norm.normalise_velocity(split.train.xdot), dtype=torch.float32)
    n = x.shape[0]
    cfg = TrainSettings(kind=args.kind, odd_loss=args.odd_loss)
    flops = step_flops(args.kind, x, xdot, cfg.batch_size, cfg.odd_loss)
    print(f"data {args.data}: {n} training tuples, {-(-n // cfg.batch_size)} steps/epoch; "
          f"{args.kind}{' (Loss)' if args.odd_loss else ''}; {flops / 1e9:.2f} GFLOP per epoch (counted)")
    print(f"torch {torch.__version__}, {os.cpu_count()} CPUs; load average at start "
          f"{' '.join(f'{v:.2f}' for v in os.getloadavg())} (the machine is shared)")

    native = covers_native(args.kind)
    if native:
        try:
            load_native()
        except NativeUnavailableError as err:
            print(f"no native loops: {err}")
            native = False
    for threads in args.threads:
        torch.set_num_threads(threads)
        peak = matmul_gflops()
        torch.manual_seed(0)
        enc, dec = build_map(args.kind)
        loops = {}
        # (name, loop, processes, native)
        variants = [("reference", _ReferenceLoop, 1, False), ("fast fp32", _FastLoop, 1, False)]
        if threads > 1:  # the same cores as processes of one thread each (train --processes)
            variants += [(f"fast fp32 {threads}p", _FastLoop, threads, False)]
        if native:
            variants += [("native fp32", _FastLoop, 1, True)]
            if threads > 1:
                variants += [(f"native fp32 {threads}p", _FastLoop, threads, True)]
        auto, choice = auto_settings(cfg, threads=threads, n_train=n)  # train's default
        print(f"auto on {threads} thread(s): {choice.log_line}")
        variants += [("auto", _FastLoop, auto.processes, auto.native)]
        for name, cls, processes, nat in variants:
            e, d = copy.deepcopy(enc), copy.deepcopy(dec)
            loops[name] = cls(e, d, x, xdot, replace(cfg, processes=processes, native=nat), lambda: None)
        gen = torch.Generator().manual_seed(0)
        times: dict[str, list[float]] = {name: [] for name in loops}
        losses: dict[str, float] = {}
        for loop in loops.values():  # warm-up epoch (allocations, first-call costs)
            loop.epoch(torch.randperm(n, generator=torch.Generator().manual_seed(99)))
        for r in range(args.rounds):
            perms = [torch.randperm(n, generator=gen) for _ in range(args.epochs)]
            names = list(loops)
            order = names[r % len(names) :] + names[: r % len(names)]  # each loop goes first in turn
            for name in order:
                loops[name].epoch(perms[0])  # untimed: wakes the loop's worker processes, refills caches
                t0 = time.perf_counter()
                for perm in perms:
                    losses[name] = loops[name].epoch(perm)
                times[name].append((time.perf_counter() - t0) / args.epochs)
        print(f"\n{threads} thread(s): large matmul (2048²) {peak:.0f} GFLOP/s")
        for loop in loops.values():
            loop.finish()  # ends the worker processes
        for name, ts in times.items():
            med = statistics.median(ts)
            print(f"  {name:14s}: {med * 1000:7.1f} s / 1000 epochs (min {min(ts) * 1000:.1f}, max "
                  f"{max(ts) * 1000:.1f}; {args.rounds} rounds of {args.epochs}), {n / med:9.0f} samples/s, "
                  f"{flops / med / 1e9:6.1f} GFLOP/s ({100 * flops / med / 1e9 / peak:.0f} % of matmul), "
                  f"last epoch loss {losses[name]:.5f}")
        for name in list(loops)[1:]:
            ratios = [r / f for r, f in zip(times["reference"], times[name], strict=True)]
            print(f"  speed-up {name} vs reference: median {statistics.median(ratios):.2f}x "
                  f"(per-round min {min(ratios):.2f}, max {max(ratios):.2f}; fastest rounds "
                  f"{min(times['reference']) / min(times[name]):.2f}x)")
    print(f"\nload average at end {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
