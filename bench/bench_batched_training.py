#!/usr/bin/env python3
"""Maps per hour: K maps of one architecture trained batched (train.batched) against one at a time.

    python bench/bench_batched_training.py [--data robotasks9-pose:<dir>/<task>] [--threads 2 1]
                                           [--k 3] [--rounds 5] [--steps 20] [--epochs 1]
                                           [--variants scn scn-loss scl ae ae-loss]

For each variant (SCN, SCN (Loss), SCL, AE, AE (Loss); `scl-loss` on request) and torch
thread count, the K seeds' maps (seeds 0..K-1, the same data: the three seeds of one task and
kind, as `evaluate all` trains them) are stepped

* one at a time: K train.fused.FusedStep steps, one per map, the step `evaluate` trains
  with on an AVX2 CPU (train.autotune: fp32, no bf16 hardware; for SCN the C++ step,
  train.native, when it builds here);
* batched: one train.batched.BatchedStep step of the K maps;

in interleaved rounds (the order alternates, so both see the same load of a shared
machine), `--steps` timed steps per round after two untimed ones. Printed per variant and
thread count: the median and p99 of the time per step *per map* (batched: its step / K),
and maps per hour of 1000 epochs of this data set from the median, and the ratio
batched / one at a time. Then, per variant and thread count, end to end: `--epochs` epochs
of train_maps_batched against train_map K times (its default step: the Python fused one),
validation, checkpoints and all, maps per hour of 1000 epochs extrapolated from that, and
the largest weight difference between the
two (rounding only). The CPU model and ISA come first (bench/cpu_info.py), with the load
average: other processes on these cores slow both sides alike, not the ratio's sign.
"""

from __future__ import annotations

import argparse
import copy
import math
import statistics
import time
from pathlib import Path

import torch
from cpu_info import print_header

from actionmap_teleop.maps.models import MapConfig, build_map
from actionmap_teleop.train.batched import BatchedStep, covers, one_at_a_time, train_maps_batched
from actionmap_teleop.train.fused import FusedStep
from actionmap_teleop.train.native import NativeUnavailableError
from actionmap_teleop.train.native import load as load_native
from actionmap_teleop.train.pipeline import prepare_data
from actionmap_teleop.train.settings import TrainSettings

# The kinds train.batched covers, as `evaluate` names them (SCL has no "(Loss)" variant there;
# it is timed too, for completeness).
VARIANTS = {"scn": ("SCN", "scn", False), "scn-loss": ("SCN (Loss)", "scn", True),
            "scl": ("SCL", "scl", False), "scl-loss": ("SCL (Loss)", "scl", True),
            "ae": ("AE", "ae", False), "ae-loss": ("AE (Loss)", "ae", True)}
DEFAULT_DIR = Path(__file__).resolve().parents[2] / "shared" / "datasets" / "robotasks9"
EPOCHS_PER_MAP = 1000  # METHOD §3


def p99(values: list[float]) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, math.ceil(0.99 * len(s)) - 1)]


def per_hour(seconds_per_map: float) -> float:
    return 3600.0 / seconds_per_map if seconds_per_map > 0 else float("inf")


def native_ok(kind: str) -> bool:
    """Whether one-at-a-time SCN runs train.native's C++ step here (what `evaluate` picks on this CPU)."""
    if kind != "scn":
        return False
    try:
        load_native()
    except NativeUnavailableError as err:
        print(f"(native step unavailable, SCN one at a time is the Python fused step: {err})")
        return False
    return True


def time_steps(kind: str, odd: bool, k: int, u: torch.Tensor, batch: int, rounds: int, steps: int,
               map_config: MapConfig) -> dict[str, list[float]]:
    """Seconds per step and map of both ways, interleaved rounds over the data's first rows."""
    maps = []
    for seed in range(k):
        torch.manual_seed(seed)
        maps.append(build_map(kind, map_config))
    native = native_ok(kind)
    singles = [FusedStep(*copy.deepcopy(m), lr=1e-3, odd=odd, native=native) for m in maps]
    batched = BatchedStep([copy.deepcopy(m) for m in maps], lr=1e-3, odd=odd)
    n = u.shape[0]
    starts = [(i * batch) % max(1, n - batch + 1) for i in range(steps + 2)]
    d = u.shape[1] // 2
    rows = [u[s : s + batch].contiguous() for s in starts]
    stacked = [torch.stack([r] * k).contiguous() for r in rows]

    def one(i: int) -> None:
        for step in singles:
            step.step(rows[i], rows[i][:, :d], rows[i][:, d:])

    def both(i: int) -> None:
        batched.step(stacked[i], stacked[i][..., :d], stacked[i][..., d:])

    times: dict[str, list[float]] = {"one at a time": [], "batched": []}
    ways = [("one at a time", one), ("batched", both)]
    for r in range(rounds):
        for name, fn in ways if r % 2 == 0 else ways[::-1]:
            fn(0)
            fn(1)
            for i in range(2, steps + 2):
                t0 = time.perf_counter()
                fn(i)
                times[name].append((time.perf_counter() - t0) / k)
    return times


def end_to_end(kind: str, odd: bool, k: int, split, epochs: int, map_config: MapConfig):
    settings = [TrainSettings(kind, epochs=epochs, seed=s, odd_loss=odd) for s in range(k)]
    part = (split.train.x, split.train.xdot, split.val.x, split.val.xdot)
    t0 = time.perf_counter()
    ones = one_at_a_time(settings, [part] * k, map_config)
    t_one = time.perf_counter() - t0
    t0 = time.perf_counter()
    bat = train_maps_batched(settings, [part] * k, map_config)
    t_bat = time.perf_counter() - t0
    diff = max(float((p.detach() - q.detach()).abs().max()) for a, b in zip(ones, bat, strict=True)
               for p, q in zip([*a.encoder.parameters(), *a.decoder.parameters()],
                               [*b.encoder.parameters(), *b.decoder.parameters()], strict=True))
    return t_one, t_bat, diff


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=f"robotasks9-pose:{DEFAULT_DIR}/pouring")
    parser.add_argument("--threads", type=int, nargs="+", default=[2, 1])
    parser.add_argument("--k", type=int, default=3, help="maps per batched step (seeds)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=20, help="timed steps per round")
    parser.add_argument("--epochs", type=int, default=1, help="end-to-end epochs per way (0: skip)")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--variants", nargs="+", default=["scn", "scn-loss", "scl", "ae", "ae-loss"],
                        choices=[k for k, (_, kind, odd) in VARIANTS.items() if covers(kind, odd)])
    args = parser.parse_args()
    print_header()
    split = prepare_data(args.data, joint_space=False)
    n, d = split.train.x.shape
    steps_per_epoch = -(-n // args.batch_size)
    map_config = MapConfig(state_dim=d)
    u = torch.cat([torch.as_tensor(split.train.x, dtype=torch.float32),
                   torch.as_tensor(split.train.xdot, dtype=torch.float32)], dim=1)
    u = (u - u.mean(0)) / u.std(0).clamp_min(1e-6)  # normalised-scale rows (the step's speed only)
    print(f"data: {args.data}: {n} training tuples, {steps_per_epoch} steps of {args.batch_size} per epoch; "
          f"K = {args.k}; maps per hour of {EPOCHS_PER_MAP} epochs")
    print(f"{'variant':11} {'threads':>7} {'way':14} {'median ms/step/map':>19} {'p99':>7} "
          f"{'maps/hour':>9} {'ratio':>6}")
    for threads in args.threads:
        torch.set_num_threads(threads)
        for key in args.variants:
            label, kind, odd = VARIANTS[key]
            t = time_steps(kind, odd, args.k, u, args.batch_size, args.rounds, args.steps, map_config)
            med = {w: statistics.median(s) for w, s in t.items()}
            for way, s in t.items():
                rate = per_hour(med[way] * steps_per_epoch * EPOCHS_PER_MAP)
                ratio = med["one at a time"] / med[way]
                print(f"{label:11} {threads:7d} {way:14} {med[way] * 1e3:19.2f} {p99(s) * 1e3:7.2f} "
                      f"{rate:9.2f} {ratio:6.2f}", flush=True)
    for threads in args.threads if args.epochs > 0 else []:
        print(f"end to end ({args.epochs} epoch(s), validation and checkpoints included; one at a time: "
              f"train_map's default step, the Python fused one), {threads} thread(s):")
        torch.set_num_threads(threads)
        for key in args.variants:
            label, kind, odd = VARIANTS[key]
            t_one, t_bat, diff = end_to_end(kind, odd, args.k, split, args.epochs, map_config)
            scale = EPOCHS_PER_MAP / args.epochs / args.k
            print(f"  {label:11} one at a time {per_hour(t_one * scale):7.2f} maps/h, batched "
                  f"{per_hour(t_bat * scale):7.2f} maps/h, ratio {t_one / t_bat:.2f}; "
                  f"largest weight difference {diff:.1e}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
