"""The CPU a benchmark ran on: model, the ISA flags that decide its speed, a large-matmul rate.

Machines of this kind have been an Intel CPU with AVX-512 and AMX and an AMD EPYC with
AVX2 + FMA only, about 4x slower at matmul: every figure a bench prints is read next
to this header, and only ratios measured in the same run compare across machines.

    from cpu_info import print_header      # bench scripts run with bench/ on sys.path
    print_header()
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

FLAGS = ("avx2", "fma", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16")


def cpu_model_and_flags() -> tuple[str, set[str]]:
    """(model name, set of flags) from /proc/cpuinfo; the platform's name and no flags elsewhere."""
    model, flags = platform.processor() or platform.machine(), set()
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return model, flags
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip()
        if key == "model name" and value.strip():
            model = value.strip()
        elif key == "flags":
            flags = set(value.split())
        if flags and model:
            break
    return model, flags


def matmul_gflops(n: int = 2048, reps: int = 5, threads: int | None = None) -> float:
    """fp32 torch matmul n×n rate in GFLOP/s (best of `reps`) on `threads` (default: torch's own)."""
    import torch

    before = torch.get_num_threads()
    if threads:
        torch.set_num_threads(threads)
    try:
        a, b = torch.randn(n, n), torch.randn(n, n)
        torch.mm(a, b)
        best = float("inf")
        for _ in range(reps):
            t0 = time.perf_counter()
            torch.mm(a, b)
            best = min(best, time.perf_counter() - t0)
        return 2 * n**3 / best / 1e9
    finally:
        torch.set_num_threads(before)


def cpu_jiffies() -> tuple[int, int]:
    """(steal, total) CPU time of the whole machine so far, from /proc/stat; (0, 0) elsewhere.
    Steal is time a virtual machine's vCPUs wanted to run and the hypervisor ran someone else."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
    except (OSError, IndexError):
        return 0, 0
    values = [int(v) for v in fields[:8]]  # user nice system idle iowait irq softirq steal
    return (values[7] if len(values) > 7 else 0), sum(values)


def steal_percent(before: tuple[int, int], after: tuple[int, int]) -> float:
    """Steal time between two cpu_jiffies() readings, % of all CPU time (nan when unknown)."""
    total = after[1] - before[1]
    return 100.0 * (after[0] - before[0]) / total if total > 0 else float("nan")


def header(matmul: bool = True) -> str:
    model, flags = cpu_model_and_flags()
    isa = " ".join(f"{f}{'+' if f in flags else '-'}" for f in FLAGS)
    lines = [f"cpu: {model}; {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}",
             f"isa: {isa}"]
    if matmul:
        one = matmul_gflops(threads=1)
        alln = matmul_gflops(threads=os.cpu_count() or 1)
        lines.append(f"fp32 2048² torch matmul: {one:.0f} GFLOP/s on 1 thread, "
                     f"{alln:.0f} on {os.cpu_count()}")
    return "\n".join(lines)


def print_header(matmul: bool = True) -> None:
    print(header(matmul), flush=True)


if __name__ == "__main__":
    print_header()
