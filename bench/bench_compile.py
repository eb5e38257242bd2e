#!/usr/bin/env python3
"""torch.compile (Inductor's CPU code generation) on a training step vs the hand-written steps.

    python bench/bench_compile.py [--kind scn] [--odd-loss] [--threads 2] [--steps 30] [--rounds 5]

One mini-batch step (256 rows of 7-D pose-like data, forward + backward + Adam) of the same
map, timed in interleaved rounds on this CPU (the fastest round of each; other tenants
of a shared machine only add time):

  reference           maps.losses.map_loss, loss.backward(), torch.optim.Adam (train.loop's definition)
  compiled reference  the same with the loss compiled by torch.compile (Inductor: forward and
                      backward kernels generated in C++ for this CPU, built with g++) and
                      Adam(fused=True); a second batch size (the epoch's short last batch)
                      compiles again unless shapes are dynamic, so both are timed
  fused               train.fused.FusedStep (loop="fast", the default path)
  native              train.native (SCN only: the step and Adam in C++)

Prints the CPU (model, flags), the compile time (first call of each batch size) and the
step times. Nothing here is used by training: it is the experiment behind the README's
torch.compile paragraph.
"""

from __future__ import annotations

import argparse
import copy
import os
import time

import torch

from actionmap_teleop.maps.losses import map_loss
from actionmap_teleop.maps.models import KINDS, build_map
from actionmap_teleop.train import native as native_step
from actionmap_teleop.train.autotune import read_cpu
from actionmap_teleop.train.fused import FusedStep


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kind", default="scn", choices=KINDS)
    parser.add_argument("--odd-loss", action="store_true")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--steps", type=int, default=30, help="steps per timed round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--batch", type=int, default=256)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    cpu = read_cpu()
    print(f"CPU {cpu.describe()}; torch {torch.__version__}, {args.threads} thread(s); load average "
          f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    odd, B = args.odd_loss, args.batch
    g = torch.Generator().manual_seed(0)
    x, xd = torch.randn(B, 7, generator=g), 0.3 * torch.randn(B, 7, generator=g)
    u = torch.cat([x, xd], 1).contiguous()
    short = 139  # pouring's last batch: 8075 = 31 * 256 + 139
    torch.manual_seed(0)
    enc0, dec0 = build_map(args.kind)

    steps = {}
    enc, dec = copy.deepcopy(enc0), copy.deepcopy(dec0)
    opt = torch.optim.Adam([*enc.parameters(), *dec.parameters()], lr=1e-3)

    def reference():
        loss = map_loss(enc, dec, x, xd, odd).total
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    steps["reference"] = reference

    cenc, cdec = copy.deepcopy(enc0), copy.deepcopy(dec0)
    copt = torch.optim.Adam([*cenc.parameters(), *cdec.parameters()], lr=1e-3, fused=True)
    compiled_loss = torch.compile(lambda a, b: map_loss(cenc, cdec, a, b, odd).total)

    def compiled(a=x, b=xd):
        loss = compiled_loss(a, b)
        copt.zero_grad(set_to_none=True)
        loss.backward()
        copt.step()

    compile_s = []
    try:
        for rows in (B, short):
            t0 = time.perf_counter()
            compiled(x[:rows], xd[:rows])
            compile_s.append(time.perf_counter() - t0)
        steps["compiled reference"] = compiled
        print(f"torch.compile: first step {compile_s[0]:.1f} s (compile, {B} rows), "
              f"{compile_s[1]:.1f} s more for the {short}-row batch")
    except Exception as err:  # no compiler, an Inductor failure: say why
        print(f"torch.compile failed: {type(err).__name__}: {str(err).strip().splitlines()[0]}")

    fused = FusedStep(copy.deepcopy(enc0), copy.deepcopy(dec0), 1e-3, odd)
    steps["fused"] = lambda: fused.step(u, x, xd)
    if native_step.covers(args.kind):
        try:
            nat = FusedStep(copy.deepcopy(enc0), copy.deepcopy(dec0), 1e-3, odd, native=True)
            steps["native"] = lambda: nat.step(u, x, xd)
        except native_step.NativeUnavailableError as err:
            print(f"no native step: {err}")
    for run in steps.values():
        for _ in range(3):
            run()
    best = {name: float("inf") for name in steps}
    names = list(steps)
    for r in range(args.rounds):
        for name in names[r % len(names):] + names[: r % len(names)]:
            t0 = time.perf_counter()
            for _ in range(args.steps):
                steps[name]()
            best[name] = min(best[name], (time.perf_counter() - t0) / args.steps)
    ref = best["reference"]
    for name, t in best.items():
        print(f"  {name:18s}: {1e3 * t:7.2f} ms/step ({1e3 * t * 32:6.1f} s / 1000 epochs of 32 steps), "
              f"{ref / t:5.2f}x the reference")
    print(f"load average at end {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
