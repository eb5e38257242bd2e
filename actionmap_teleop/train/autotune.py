"""Training picks its path for the CPU it runs on (`train`, `evaluate`: "auto"), by a rule.

The fast loop runs its step in Python (train.fused) or, for SCN, in C++ (`native`), on one
process of T threads or split over P processes of one thread (`processes`; train.loop's
docstring). The rule is what the measurements support (the figures and the CPUs they come
from: README, "Which path trains"; bench/bench_training.py measures them again):

* native for SCN where the CPU has the C++ step's vector kernels (avx512f, or avx2 and
  fma) and the step is built, or the run is long enough to pay for building it
  (NATIVE_BUILD_MIN_STEPS); its portable loops for other CPUs never timed faster;
* P = min(the run's threads, the cores, MAX_AUTO_PROCESSES) processes where P > 1 on
  x86-64 (the shared-memory handshake needs its store order), else one process;
* a run shorter than MIN_FAST_PATH_STEPS: the fast fp32 loop on one process (the
  baseline), since starting the workers or loading the native step costs seconds.

`read_cpu()` gives the CPU's model, feature flags and the cores this process may use
(tests pass fake ones); `auto_settings()` applies the rule to a TrainSettings, keeping
the fields the caller pinned (explicit flags). The chosen settings are ordinary settings,
so a run repeats exactly for the path it chose, and the report records it (training.
processes, native, matmul_precision, torch_threads, path_choice: the Choice's log line).
"""

from __future__ import annotations

import os
import platform
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import torch

from . import native as native_step
from .settings import TrainSettings

AUTO = "auto"
PINNABLE = ("processes", "native", "threads")  # what auto chooses unless pinned
MAX_AUTO_PROCESSES = 4
MIN_FAST_PATH_STEPS = 2_000  # a shorter run stays on the baseline (starting workers costs seconds)
NATIVE_BUILD_MIN_STEPS = 20_000  # a run this long pays for building the native step (~30 s)
NATIVE_KERNELS = (("avx512f",), ("avx2", "fma"))  # the C++ step's vector kernels: one of these sets


@dataclass(frozen=True)
class CpuInfo:
    """What the choice depends on: the CPU's model and flags, and the cores we may use."""

    model: str
    flags: frozenset[str]
    cores: int
    machine: str = "x86_64"
    capability: str = ""  # torch.backends.cpu.get_cpu_capability(): the ATen kernels it runs

    @property
    def native_kernels(self) -> bool:
        """Whether the C++ step has vector kernels for this CPU (NATIVE_KERNELS)."""
        return any(all(f in self.flags for f in need) for need in NATIVE_KERNELS)

    @property
    def x86_64(self) -> bool:
        return self.machine.lower() in ("x86_64", "amd64")

    def features(self) -> str:
        """The features that matter here, present and absent: 'avx2 fma; no avx512f amx_bf16 avx512_bf16'."""
        names = ("avx2", "fma", "avx512f", "amx_tile", "amx_bf16", "avx512_bf16")
        have = [f for f in names if f in self.flags]
        lack = [f for f in names if f not in self.flags]
        text = " ".join(have) or "no SIMD flags read"
        return text + (f"; no {' '.join(lack)}" if lack and have else "")

    def describe(self) -> str:
        cap = f", torch kernels {self.capability}" if self.capability else ""
        return f"{self.model} ({self.features()}{cap}), {self.cores} core{'s' * (self.cores != 1)}"


def read_cpu(cpuinfo: str | None = None, cores: int | None = None) -> CpuInfo:
    """This machine's CpuInfo (or the one /proc/cpuinfo text `cpuinfo` describes)."""
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text(errors="replace")
        except OSError:
            cpuinfo = ""
    model, flags = "", frozenset()
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        key = key.strip()
        if key in ("model name", "Model") and not model:
            model = value.strip()
        elif key in ("flags", "Features") and not flags:
            flags = frozenset(value.split())
    model = model or platform.processor() or platform.machine()
    if cores is None:
        try:
            cores = len(os.sched_getaffinity(0))
        except (AttributeError, OSError):
            cores = os.cpu_count() or 1
    try:
        capability = torch.backends.cpu.get_cpu_capability()
    except Exception:  # older torch
        capability = ""
    return CpuInfo(model or "unknown CPU", flags, max(1, cores), platform.machine(), capability)


@dataclass(frozen=True)
class TrainPath:
    """One way to run the fast loop: TrainSettings' processes and native, and torch threads."""

    processes: int = 1
    native: bool = False
    threads: int = 1  # torch threads of a one-process path; a P-process path runs 1 per process

    @property
    def name(self) -> str:
        step = "native" if self.native else "fast"
        where = (f"{self.processes} processes" if self.processes > 1
                 else f"1 process, {self.threads} thread{'s' * (self.threads != 1)}")
        return f"{step} fp32, {where}"

    def fields(self) -> dict:
        return {"processes": self.processes, "native": self.native}


@dataclass(frozen=True)
class Choice:
    path: TrainPath
    reason: str  # one line: what was chosen and why, naming the CPU's features

    @property
    def log_line(self) -> str:
        return f"path: {self.path.name}: {self.reason}"


def baseline(threads: int) -> TrainPath:
    """The fast fp32 loop on one process: what a short run takes."""
    return TrainPath(1, False, max(1, threads))


def _native_rule(kind: str, cpu: CpuInfo, native_ok: str | None) -> tuple[bool, str]:
    if not native_step.covers(kind):
        return False, "native off: it covers SCN maps only"
    if native_ok is not None:
        return False, f"native off: {native_ok}"
    if not cpu.native_kernels:
        return False, "native off: no avx512f or avx2 + fma kernels for this CPU"
    return True, "native: SCN, with the CPU's vector kernels"


def _process_rule(cpu: CpuInfo, threads: int) -> tuple[int, str]:
    p = min(threads, cpu.cores, MAX_AUTO_PROCESSES)
    if p <= 1:
        return 1, f"1 process: {threads} thread{'s' * (threads != 1)} for this run"
    if not cpu.x86_64:
        return 1, f"processes off: the shared-memory handshake needs x86-64, this is {cpu.machine}"
    return p, f"{p} processes: {p} cores"


def choose_path(kind: str, cpu: CpuInfo, threads: int, steps: int,
                pinned: Mapping[str, object] | None = None, native_ok: str | None = None) -> Choice:
    """The path to train on by the module docstring's rule, the fields in `pinned` (PINNABLE)
    kept as given. threads: the cores this run may use; steps: the run's optimiser steps;
    native_ok: None when the native step can run here now, else why not (native_status)."""
    pinned = dict(pinned or {})
    threads = max(1, int(pinned.get("threads", threads)))
    native, why_native = _native_rule(kind, cpu, native_ok)
    processes, why_processes = _process_rule(cpu, threads)
    why = [why_native, why_processes]
    if steps < MIN_FAST_PATH_STEPS:
        native, processes = False, 1
        why = [f"a run of {steps} steps: one process, no native step unless asked for (starting "
               "them costs seconds)"]
    if "native" in pinned and "processes" in pinned:
        why = ["the only path the pinned settings leave"]
    native = bool(pinned.get("native", native))
    processes = int(pinned.get("processes", processes))
    path = TrainPath(processes, native, threads if processes == 1 else 1)
    return Choice(path, f"{cpu.describe()}: " + "; ".join(why))


# ---------------------------------------------------------------------------- native availability


def native_status(kind: str, total_steps: int, build: bool | None = None) -> str | None:
    """None when the native step can run here now, else why not. It is built (~30 s) only
    when `build` is True, or None and the run has at least NATIVE_BUILD_MIN_STEPS steps."""
    if not native_step.covers(kind):
        return "it covers SCN maps only"
    short = build is False or (build is None and total_steps < NATIVE_BUILD_MIN_STEPS)
    if short and not native_step.is_built():
        return (f"not built yet, and building it (~30 s) would not pay off in {total_steps} steps "
                "(train --native builds it)")
    try:
        native_step.load()
    except native_step.NativeUnavailableError as err:
        return str(err)
    return None


# ---------------------------------------------------------------------------- for TrainSettings


def auto_settings(settings: TrainSettings, pinned: Mapping[str, object] | None = None, *,
                  threads: int | None = None, n_train: int, cpu: CpuInfo | None = None,
                  build_native: bool | None = None) -> tuple[TrainSettings, Choice]:
    """`settings` with processes and native chosen for this CPU (those not in `pinned`, which
    keeps the caller's), and the Choice (its path.threads: the torch threads to train with).
    threads: the cores this run may use (default: torch's)."""
    pinned = dict(pinned or {})
    threads = int(pinned.get("threads", threads or torch.get_num_threads()))
    cpu = cpu or read_cpu()
    if settings.loop != "fast":
        path = TrainPath(1, False, threads)
        return settings, Choice(path, f"{cpu.describe()}: the {settings.loop} loop was asked for")
    steps = settings.epochs * -(-n_train // settings.batch_size)
    native_ok = None  # pinned on: the caller's (TrainSettings checks it, loading builds it)
    if pinned.get("native") is False:
        native_ok = "not asked for (--no-native)"
    elif "native" not in pinned and steps >= MIN_FAST_PATH_STEPS:  # a short run never loads it
        native_ok = native_status(settings.kind, steps, build_native)
    choice = choose_path(settings.kind, cpu, threads, steps, pinned, native_ok)
    chosen = replace(settings, **choice.path.fields(), path_choice=choice.log_line)
    return chosen, choice


__all__ = ["AUTO", "Choice", "CpuInfo", "TrainPath", "auto_settings", "baseline", "choose_path",
           "native_status", "read_cpu"]
