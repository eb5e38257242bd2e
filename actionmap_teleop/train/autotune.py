"""Training picks its fastest path for the CPU it runs on (`train`, `evaluate`: "auto").

The fast loop has several ways to run a step (train.loop's docstring): the Python fused
step or the C++ one (`native`), fp32 or bf16 GEMM operands (`precision`), on one process
of T threads or split over P processes of one thread (`processes`). Which is fastest
depends on the CPU: bf16 pays only with bf16 matrix hardware (AMX, AVX512-BF16; on an
AVX2-only CPU it runs ~3x slower than fp32), and the C++ step lost to the Python one on one
process of an AVX2 EPYC until it had AVX2 kernels, while it won on AVX-512 machines. So
nothing is assumed:

* `read_cpu()`: the CPU's model and feature flags (/proc/cpuinfo, torch's
  get_cpu_capability()) and the cores this process may use; tests pass fake ones.
* `candidates()`: the paths that may run here: bf16 only with `amx_bf16` or
  `avx512_bf16`, native only for what it covers (SCN, fp32) and when it is built or the
  run is long enough to pay the ~30 s build, processes > 1 only on x86-64 and on as many
  cores. The baseline, the fast fp32 loop on one process of T threads, is always one.
* `calibrate()`: a short timing of each candidate's step on the run's batch shape,
  interleaved rounds, the median round of each (a shared machine's other tenants make
  multi-threaded steps swing by 10x from round to round): about a second for the
  one-process paths and one process's share of the P-process ones, then the best
  P-process path for real (its workers spawned once: a few seconds) against the
  one-process paths, because on a loaded machine the processes' spin handshake can cost
  several times what the share predicts (measured: a 3.9 ms share, a 20 ms real step).
  The timings are cached per CPU model, flags, torch version, map, batch shape and the
  source of the steps timed in ~/.cache/actionmap_teleop/autotune.json, so repeated runs
  do not calibrate again, and changed code is timed anew.
* `choose_path()`: the fastest candidate, but the baseline unless another is at least
  MARGIN faster: never a path slower than the fast fp32 loop on one process (as far as
  the calibration can tell), and a reason naming the CPU's features and the timings.
* `auto_settings()`: all of the above for a TrainSettings: the fields the caller pinned
  (explicit flags) are kept, the others chosen; a run shorter than MIN_CALIBRATE_STEPS
  uses cached timings or else the baseline. The chosen settings are ordinary
  settings, so a run repeats exactly for the path it chose (recorded in the report:
  training.processes, native, matmul_precision, torch_threads, path_choice).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import platform
import statistics
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import torch

from ..maps.models import MapConfig, build_map
from . import native as native_step
from .data_parallel import DataParallelStep, parameter_parts
from .fused import FusedStep
from .settings import TrainSettings

AUTO = "auto"
PINNABLE = ("processes", "native", "precision", "threads")  # what auto chooses unless pinned
MARGIN = 0.05  # another path must be this much faster than the baseline to be chosen
DP_OVERHEAD = 1.15  # a P-process step vs one process's share, on free cores (calibrate(spawn=False))
MAX_AUTO_PROCESSES = 4
MIN_ROWS_PER_PROCESS = 32
MIN_CALIBRATE_STEPS = 2_000  # a shorter run uses cached timings or the baseline (calibrating costs seconds)
NATIVE_BUILD_MIN_STEPS = 20_000  # a run this long pays for building the native step (~30 s)
CALIBRATION_S = 1.0  # timing budget of a calibration (plus warm-up and setup)
MIN_ROUND_CALLS = 8  # calls per path and round at least (see _interleaved)
UNTIMED_CALLS = 2  # calls before each timed round
CALIBRATION_VERSION = 4  # part of the cache key: bump when calibrate() changes what it measures
BF16_FLAGS = ("amx_bf16", "avx512_bf16")


@dataclass(frozen=True)
class CpuInfo:
    """What the choice depends on: the CPU's model and flags, and the cores we may use."""

    model: str
    flags: frozenset[str]
    cores: int
    machine: str = "x86_64"
    capability: str = ""  # torch.backends.cpu.get_cpu_capability(): the ATen kernels it runs

    @property
    def bf16(self) -> bool:
        """bf16 matrix hardware: AMX-BF16 tiles or AVX512-BF16 dot products."""
        return any(f in self.flags for f in BF16_FLAGS)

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

    def key(self) -> str:
        return f"{self.machine}|{self.model}|{' '.join(sorted(self.flags))}"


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
    """One way to run the fast loop: TrainSettings' processes/native/precision, torch threads."""

    processes: int = 1
    native: bool = False
    precision: str = "fp32"
    threads: int = 1  # torch threads of a one-process path; a P-process path runs 1 per process

    @property
    def name(self) -> str:
        step = "native" if self.native else "fast"
        where = (f"{self.processes} processes" if self.processes > 1
                 else f"1 process, {self.threads} thread{'s' * (self.threads != 1)}")
        return f"{step} {self.precision}, {where}"

    def fields(self) -> dict:
        return {"processes": self.processes, "native": self.native, "precision": self.precision}


@dataclass(frozen=True)
class Choice:
    path: TrainPath
    reason: str  # one line: what was chosen and why, naming the CPU's features
    timings: dict[str, float] = field(default_factory=dict)  # path name -> seconds per step
    excluded: tuple[str, ...] = ()  # why other paths were not candidates
    calibrated: str = ""  # "now", "cached" or "" (not timed)

    @property
    def log_line(self) -> str:
        return f"path: {self.path.name}: {self.reason}"


def baseline(threads: int) -> TrainPath:
    """The fast fp32 loop on one process: what auto is never slower than."""
    return TrainPath(1, False, "fp32", max(1, threads))


def candidates(kind: str, odd_loss: bool, cpu: CpuInfo, threads: int,
               pinned: Mapping[str, object] | None = None, native_ok: str | None = None,
               ) -> tuple[list[TrainPath], list[str]]:
    """The paths that may run here, baseline first, and why the others may not.

    threads: the cores this run may use (a one-process path's torch threads, a P-process
    path's P). native_ok: None when the native step can be used, else why not (see
    native_status). pinned: fields fixed by the caller (PINNABLE), kept as given.
    """
    pinned = dict(pinned or {})
    threads = max(1, int(pinned.get("threads", threads)))
    why: list[str] = []
    precisions = ["fp32"]
    if cpu.bf16:
        precisions.append("bf16")
    else:
        why.append("bf16 off: no amx_bf16 or avx512_bf16")
    natives = [False]
    if native_ok is None and native_step.covers(kind, odd_loss, "fp32"):
        natives.append(True)
    elif not native_step.covers(kind, odd_loss, "fp32"):
        why.append("native off: it covers SCN maps only")
    else:
        why.append(f"native off: {native_ok}")
    procs = [1]
    p = min(threads, cpu.cores, MAX_AUTO_PROCESSES)
    if p > 1 and cpu.x86_64:
        procs.append(p)
    elif p > 1:
        why.append(f"processes off: the shared-memory handshake needs x86-64, this is {cpu.machine}")
    out = []
    for prec in precisions:
        for nat in natives:
            if nat and prec != "fp32":
                continue
            for n in procs:
                out.append(TrainPath(n, nat, prec, threads if n == 1 else 1))
    for key in ("processes", "native", "precision"):
        if key in pinned:
            out = [c for c in out if getattr(c, key) == pinned[key]]
    if not out:  # a pinned value auto would not choose (e.g. --precision bf16 without bf16 hardware)
        n = int(pinned.get("processes", 1))
        out = [TrainPath(n, bool(pinned.get("native", False)), str(pinned.get("precision", "fp32")),
                         threads if n == 1 else 1)]
    base = baseline(threads)
    out.sort(key=lambda c: c != base)  # the baseline first (when allowed)
    return out, why


def choose_path(kind: str, odd_loss: bool, cpu: CpuInfo, threads: int,
                timings: Mapping[str, float] | None = None, pinned: Mapping[str, object] | None = None,
                native_ok: str | None = None, calibrated: str = "") -> Choice:
    """The path to train on: the fastest candidate per `timings` (seconds per step by path
    name), the baseline unless another is at least MARGIN faster; without timings the
    baseline (or the one candidate the pinned fields leave)."""
    cands, why = candidates(kind, odd_loss, cpu, threads, pinned, native_ok)
    timings = dict(timings or {})
    base = cands[0]
    timed = [c for c in cands if c.name in timings and math.isfinite(timings[c.name])]
    if len(cands) == 1 or not timed:
        chosen = base
        how = ("the only path the pinned settings leave" if len(cands) == 1 else
               calibrated or "not calibrated")
        summary = ""
    else:
        ref = base if base in timed else timed[0]
        t_ref = timings[ref.name]
        chosen = min(timed, key=lambda c: timings[c.name])
        if chosen != ref and timings[chosen.name] > t_ref / (1 + MARGIN):
            chosen = ref  # within the margin: keep the simpler path
        gain = t_ref / timings[chosen.name]
        how = (f"{1e3 * timings[chosen.name]:.2f} ms/step, {gain:.2f}x {ref.name}" if chosen != ref else
               f"{1e3 * t_ref:.2f} ms/step, no other path {100 * MARGIN:.0f} % faster")
        summary = "; timed " + ", ".join(f"{c.name} {1e3 * timings[c.name]:.2f}"
                                         for c in sorted(timed, key=lambda c: timings[c.name]))
        if calibrated:
            summary += f" ms ({calibrated})"
    reason = f"{cpu.describe()}: {how}{summary}" + "".join(f"; {w}" for w in why)
    return Choice(chosen, reason, {c.name: timings[c.name] for c in timed}, tuple(why), calibrated)


# ---------------------------------------------------------------------------- native availability


def native_status(kind: str, odd_loss: bool, total_steps: int, build: bool | None = None) -> str | None:
    """None when the native step can run here now, else why not. It is built (~30 s) only
    when `build` is True, or None and the run has at least NATIVE_BUILD_MIN_STEPS steps."""
    if not native_step.covers(kind, odd_loss, "fp32"):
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


# ---------------------------------------------------------------------------- calibration


def _runner(path: TrainPath, enc, dec, odd: bool, u: torch.Tensor, lr: float) -> Callable[[], None]:
    step = FusedStep(copy.deepcopy(enc), copy.deepcopy(dec), lr, odd, matmul_precision=path.precision,
                     native=path.native)
    B, d = u.shape[0], u.shape[1] // 2
    if path.processes == 1:
        x, xd = u[:, :d], u[:, d:]
        return lambda: step.step(u, x, xd)
    rows = u[: -(-B // path.processes)]
    part = parameter_parts(step.flat.param.numel(), path.processes)[0]
    theirs = [torch.zeros_like(step.flat.param.grad) for _ in range(path.processes - 1)]
    x, xd = rows[:, :d], rows[:, d:]

    def one_share() -> None:  # what each of P processes does per step (train.data_parallel)
        step.flat.cast_lowp()
        step.gradients(rows, x, xd, B)
        step.adam.step(part, theirs)

    return one_share


def _interleaved(runs: dict[str, tuple[TrainPath, Callable[[], None]]], budget_s: float) -> dict[str, float]:
    """The median round's seconds per call of each run: rounds in rotating order, each path's
    round after UNTIMED_CALLS untimed calls (a new thread count, workers that went to
    sleep, caches the other paths filled). The
    median, not the fastest round: on a shared machine a multi-threaded step swings with
    the other tenants (measured here: 9 ms in one round, 100+ in others), and a training
    run lives through the typical rounds, not the lucky one."""
    times: dict[str, list[float]] = {name: [] for name in runs}
    t0 = time.perf_counter()
    for p, run in runs.values():  # warm-up (buffers, first calls), and how long a call takes
        torch.set_num_threads(p.threads)
        for _ in range(3):
            run()
    per_call = (time.perf_counter() - t0) / (3 * len(runs))
    # ~1/30 of the budget per path and round, but never fewer than MIN_ROUND_CALLS calls:
    # after another path's round a step's first calls run on cold caches and, for P
    # processes, a worker just woken; a training epoch is 32 steps in a row.
    reps = max(MIN_ROUND_CALLS, int(budget_s / 30 / max(per_call, 1e-6)))
    names = list(runs)
    deadline = time.perf_counter() + budget_s
    r = 0
    while r < 3 or (time.perf_counter() < deadline and r < 40):
        for name in names[r % len(names):] + names[: r % len(names)]:
            p, run = runs[name]
            torch.set_num_threads(p.threads)
            for _ in range(UNTIMED_CALLS):
                run()
            t0 = time.perf_counter()
            for _ in range(reps):
                run()
            times[name].append((time.perf_counter() - t0) / reps)
        r += 1
    return {name: statistics.median(ts) for name, ts in times.items()}


def calibrate(kind: str, odd_loss: bool, paths: Iterable[TrainPath], *, state_dim: int = 7,
              batch_size: int = 256, map_config: MapConfig | None = None, lr: float = 1e-3,
              budget_s: float = CALIBRATION_S, spawn: bool = True) -> dict[str, float]:
    """Seconds per training step of each path on a batch_size-row batch.

    First every one-process path, and one process's share of every P-process path (the
    gradient of B/P rows and Adam on 1/P of the parameters, one thread), interleaved. Then,
    per process count, the path with the fastest share runs for real (spawn=True: a
    train.data_parallel.DataParallelStep, its workers started once, a few seconds) against
    the fastest one-process path: on a loaded machine the processes' spin handshake can
    cost several times what the share predicts. The other paths of that count get its
    time scaled by their share. spawn=False: share × DP_OVERHEAD (P free cores assumed).
    """
    paths = list(paths)
    threads0 = torch.get_num_threads()
    rng_state = torch.get_rng_state()
    closers: list[Callable[[], None]] = []
    try:
        torch.manual_seed(12345)
        enc, dec = build_map(kind, map_config or MapConfig(state_dim=state_dim))
        g = torch.Generator().manual_seed(0)
        u = torch.cat([torch.randn(batch_size, state_dim, generator=g),
                       0.3 * torch.randn(batch_size, state_dim, generator=g)], dim=1).contiguous()
        runs = {p.name: (p, _runner(p, enc, dec, odd_loss, u, lr)) for p in paths}
        share = _interleaved(runs, budget_s)
        out = {p.name: share[p.name] for p in paths if p.processes == 1}
        for n in sorted({p.processes for p in paths if p.processes > 1}):
            group = [p for p in paths if p.processes == n]
            lead = min(group, key=lambda p: share[p.name])
            real = lead.name
            if spawn:
                rows = u.clone()
                enc_p, dec_p = copy.deepcopy(enc), copy.deepcopy(dec)
                step = FusedStep(enc_p, dec_p, lr, odd_loss, matmul_precision=lead.precision,
                                 native=lead.native)
                dp = DataParallelStep(step, enc_p, dec_p, rows, n)
                closers.append(dp.close)
                one = [p for p in paths if p.processes == 1]
                versus = {p.name: runs[p.name] for p in one}
                versus[real] = (lead, lambda dp=dp: dp.step_rows(0, batch_size))
                timed = _interleaved(versus, budget_s / 2)
                t_real = timed[real]
                for p in one:  # as timed beside it: the same machine state
                    out[p.name] = timed[p.name]
            else:
                t_real = share[real] * DP_OVERHEAD
            for p in group:
                out[p.name] = t_real * share[p.name] / share[real]
        return out
    finally:
        for close in closers:
            close()
        torch.set_num_threads(threads0)
        torch.set_rng_state(rng_state)


def cache_file() -> Path:
    """The calibration cache ($ACTIONMAP_TELEOP_AUTOTUNE_CACHE overrides; "" turns it off)."""
    env = os.environ.get("ACTIONMAP_TELEOP_AUTOTUNE_CACHE")
    if env is not None:
        return Path(env) if env else Path()
    return Path.home() / ".cache" / "actionmap_teleop" / "autotune.json"


def _timed_code() -> str:
    """A digest of the steps calibrate() times: a change to any of them (a new AVX2 kernel in
    the native step, say) must be timed again, not judged by the old code's cached figures."""
    here = Path(__file__).parent
    digest = hashlib.sha256()
    for name in ("fused.py", "data_parallel.py", native_step.SOURCE.name):
        try:
            digest.update((here / name).read_bytes())
        except OSError:
            digest.update(name.encode())
    return digest.hexdigest()[:16]


def _cache_key(cpu: CpuInfo, kind: str, odd: bool, paths: list[TrainPath], state_dim: int, batch: int,
               map_config: MapConfig | None) -> str:
    text = json.dumps([CALIBRATION_VERSION, cpu.key(), cpu.cores, torch.__version__, _timed_code(), kind, odd,
                       state_dim, batch, repr(map_config or MapConfig(state_dim=state_dim)),
                       [p.name for p in paths]])
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _read_cache(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def cached_calibration(cpu: CpuInfo, kind: str, odd: bool, paths: list[TrainPath], *, state_dim: int,
                       batch_size: int, map_config: MapConfig | None = None, lr: float = 1e-3,
                       run: bool = True) -> tuple[dict[str, float], str]:
    """calibrate()'s timings, from the cache when this CPU, torch and shape were timed before;
    (timings, "cached" or "calibrated now"); ({}, "") when not cached and not `run`."""
    path = cache_file()
    key = _cache_key(cpu, kind, odd, paths, state_dim, batch_size, map_config)
    if path != Path():
        entry = _read_cache(path).get(key)
        if isinstance(entry, dict) and isinstance(entry.get("timings"), dict):
            timings = {k: float(v) for k, v in entry["timings"].items()}
            if all(p.name in timings for p in paths):
                return timings, "cached"
    if not run:
        return {}, ""
    timings = calibrate(kind, odd, paths, state_dim=state_dim, batch_size=batch_size,
                        map_config=map_config, lr=lr)
    if path != Path():
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            data = _read_cache(path)
            data[key] = {"cpu": cpu.model, "flags": cpu.features(), "torch": torch.__version__,
                         "kind": kind, "odd_loss": odd, "batch_size": batch_size, "timings": timings,
                         "when": time.strftime("%Y-%m-%d %H:%M:%S")}
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps(data, indent=1) + "\n")
            os.replace(tmp, path)
        except OSError:
            pass  # a cache we cannot write only costs the next run a calibration
    return timings, "calibrated now"


# ---------------------------------------------------------------------------- for TrainSettings


def auto_settings(settings: TrainSettings, pinned: Mapping[str, object] | None = None, *,
                  threads: int | None = None, n_train: int, state_dim: int = 7,
                  map_config: MapConfig | None = None, cpu: CpuInfo | None = None,
                  calibrate_paths: bool = True, build_native: bool | None = None,
                  ) -> tuple[TrainSettings, Choice]:
    """`settings` with processes, native and precision chosen for this CPU (those not in
    `pinned`, which keeps the caller's), and the Choice (its path.threads: the torch
    threads to train with). threads: the cores this run may use (default: torch's)."""
    pinned = dict(pinned or {})
    threads = int(pinned.get("threads", threads or torch.get_num_threads()))
    cpu = cpu or read_cpu()
    if settings.loop != "fast":
        path = TrainPath(1, False, "fp32", threads)
        return settings, Choice(path, f"{cpu.describe()}: the {settings.loop} loop was asked for")
    steps = settings.epochs * -(-n_train // settings.batch_size)
    native_ok = None  # pinned on: the caller's (TrainSettings checks it, loading builds it)
    if pinned.get("native") is False:
        native_ok = "not asked for (--no-native)"
    elif "native" not in pinned:
        native_ok = native_status(settings.kind, settings.odd_loss, steps, build_native)
    cands, _ = candidates(settings.kind, settings.odd_loss, cpu, threads, pinned, native_ok)
    timings, how = {}, ""
    if calibrate_paths and len(cands) > 1:
        timings, how = cached_calibration(cpu, settings.kind, settings.odd_loss, cands, state_dim=state_dim,
                                          batch_size=settings.batch_size, map_config=map_config,
                                          lr=settings.lr, run=steps >= MIN_CALIBRATE_STEPS)
        if not timings:
            how = (f"not calibrated: {steps} steps is too short a run to pay for timing the paths "
                   "(no timings cached for this CPU and map)")
    choice = choose_path(settings.kind, settings.odd_loss, cpu, threads, timings, pinned, native_ok, how)
    chosen = replace(settings, **choice.path.fields(), path_choice=choice.log_line)
    return chosen, choice


__all__ = ["AUTO", "Choice", "CpuInfo", "TrainPath", "auto_settings", "baseline", "cached_calibration",
           "calibrate", "candidates", "choose_path", "native_status", "read_cpu"]
