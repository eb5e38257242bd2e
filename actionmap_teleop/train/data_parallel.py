"""Data-parallel fast steps: each mini-batch split over several processes, one core each.

Why: a 256-row step is too small for torch's intra-op threads to use a second core well,
while two processes that each compute the gradient of half the rows on one thread run side
by side at full speed (the figures: README, "Which path trains"; bench/bench_training.py).

Weights, gradients and the Adam moments live in shared memory: each worker process holds
a FusedStep of the same map whose flat weights and Adam moments ARE the main process's,
and every process has its own flat gradient buffer, which the others can read. The flat
parameter is cut into one part per process (the optimiser state sharded, as in ZeRO-1),
so the gradient sum and Adam, about a tenth of a step, are split too. Per step

1. the main process posts each worker its rows [start, stop) of the epoch's shuffled
   copy (shared too);
2. every process computes the gradient of its rows into its own buffer and says so;
3. once all gradients are there, every process adds the others' gradients to its own for
   its part of the parameters (in process order) and runs Adam on that part;
4. the main process waits until every part is updated; the caller then projects.

Every part is divided by the whole batch's size (FusedStep.gradients), so the parts sum
to the batch gradient: the same step up to rounding, which makes results repeat for a
fixed process count but differ in the last bits from a one-process run.

Handshakes are sequence numbers in a small shared int64 array, polled in a spin loop: a
step is short, and waking a sleeping process would cost a good part of it. A worker
that has waited longer than IDLE_SPIN_S (the main process validating between epochs, or
another loop training) blocks on an Event that the next post sets, instead of burning
its core or waking up often (frequent wake-ups slow down whatever else runs there).
The handshake relies on the stores of one process becoming visible to another in program
order, which x86-64 guarantees; other CPUs are refused (processes=1 still works there).
"""

from __future__ import annotations

import os
import platform
import signal
import time
import traceback
from dataclasses import dataclass

import numpy as np
import torch
import torch.multiprocessing as mp
from torch import Tensor, nn

from .fused import FusedStep

IDLE_SPIN_S = 0.02  # a worker idle for longer (more than a validation pass) blocks until the next post
IDLE_RECHECK_S = 0.05  # a blocked worker looks at the control array this often anyway
WORKER_TIMEOUT_S = 60.0  # a step's worker that has not answered by then has failed
START_TIMEOUT_S = 120.0  # spawning a worker imports torch: seconds, more on a loaded machine
# Columns of the control array, one row per worker.
SEQ, START, STOP, BATCH, DONE, BLOCKED, MAIN_DONE, UPDATED = range(8)
# SEQ: step number posted by the main process; DONE: the worker's gradient is ready; MAIN_DONE:
# the main process's is; UPDATED: the worker's part of the weights has its Adam step.
FAILED = -2  # DONE value of a worker that raised
EXIT = -1  # SEQ value that ends a worker


def check_processes(processes: int) -> None:
    """Raise ValueError unless `processes` data-parallel processes can run here."""
    if not isinstance(processes, int) or processes < 1:
        raise ValueError(f"processes must be an integer >= 1, got {processes!r}")
    if processes > 1 and platform.machine().lower() not in ("x86_64", "amd64"):
        raise ValueError(f"processes > 1 needs an x86-64 CPU (store order of the shared-memory "
                         f"handshake); this is {platform.machine()}")


def split_rows(start: int, stop: int, parts: int) -> list[tuple[int, int]]:
    """[start, stop) in `parts` contiguous pieces, the first ones one row longer when uneven."""
    n = stop - start
    bounds = [start + k * (n // parts) + min(k, n % parts) for k in range(parts + 1)]
    return list(zip(bounds[:-1], bounds[1:], strict=True))


def parameter_parts(n: int, processes: int) -> list[slice]:
    """The part of an n-element flat parameter each process updates (process 0: the main one)."""
    return [slice(s, e) for s, e in split_rows(0, n, processes)]


def others(grads: list[Tensor], own: int) -> list[Tensor]:
    """The other processes' gradient buffers, in process order (what process `own` adds to its own)."""
    return [g for q, g in enumerate(grads) if q != own]


@dataclass(frozen=True)
class _WorkerSpec:
    encoder: nn.Module  # the map's modules: their structure (the weights come from `param`)
    decoder: nn.Module
    odd: bool
    native: bool
    lr: float
    state_dim: int  # rows hold [x, ẋ]: x is the first state_dim columns


@dataclass(frozen=True)
class _Shared:
    """The tensors every process sees (shared memory)."""

    param: Tensor  # flat weights
    moments: tuple[Tensor, Tensor]  # Adam's m and v, flat
    grads: list[Tensor]  # one flat gradient buffer per process, the main process's first
    losses: list[Tensor]  # one 0-dim loss sum per worker
    rows: Tensor  # [x, ẋ] of the epoch's shuffled data
    control: Tensor  # (workers, 8) int64: the handshake columns above


def _worker_main(rank: int, spec: _WorkerSpec, shared: _Shared, wake) -> None:
    """A worker process: steps of the rows the main process posts, until told to exit."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is for the main process; it ends us
    torch.set_num_threads(1)
    everyone = shared.control.numpy()
    ctrl = everyone[rank]
    parent = os.getppid()
    me = rank + 1  # process index: the main process is 0
    try:
        step = FusedStep(spec.encoder, spec.decoder, lr=spec.lr, odd=spec.odd,
                         adopt=(shared.param, shared.grads[me]), native=spec.native)
        step.adam.m, step.adam.v = shared.moments
        step.loss_sum = shared.losses[rank]
        part = parameter_parts(shared.param.numel(), len(shared.grads))[me]
        theirs = others(shared.grads, me)
        d = spec.state_dim
        ctrl[DONE] = 0  # ready
        seen = 0
        while True:
            seq = _wait_for_post(ctrl, seen, wake, parent)
            if seq == EXIT:
                return
            start, stop, batch = int(ctrl[START]), int(ctrl[STOP]), int(ctrl[BATCH])
            if stop > start:
                u = shared.rows[start:stop]
                step.gradients(u, u[:, :d], u[:, d:], batch)
            else:  # a batch shorter than the process count: nothing to add
                step.flat.param.grad.zero_()
            seen = seq
            ctrl[DONE] = seq
            if not _wait_for_gradients(everyone, ctrl, seq, parent):
                return
            step.adam.step(part, theirs)  # adds the other gradients of our part first
            ctrl[UPDATED] = seq
    except BaseException:
        traceback.print_exc()
        ctrl[DONE] = FAILED
        raise


def _wait_for_gradients(everyone: np.ndarray, ctrl: np.ndarray, seq: int, parent: int) -> bool:
    """Spin until every process has its gradient of step `seq`; False: stop (told to, or orphaned)."""
    spins = 0
    while ctrl[MAIN_DONE] != seq or (everyone[:, DONE] != seq).any():
        spins += 1
        if spins & 0x3FF == 0 and (ctrl[SEQ] == EXIT or os.getppid() != parent):
            return False
    return True


def _wait_for_post(ctrl: np.ndarray, seen: int, wake, parent: int) -> int:
    t_idle = time.monotonic() + IDLE_SPIN_S
    spins = 0
    while ctrl[SEQ] == seen:
        spins += 1
        if spins & 0x3FF == 0 and time.monotonic() > t_idle:
            ctrl[BLOCKED] = 1  # the main process sets `wake` when it posts and sees this
            while ctrl[SEQ] == seen:
                # A post that raced with BLOCKED = 1 can miss the Event: the timeout covers it.
                wake.wait(IDLE_RECHECK_S)
                wake.clear()
                if os.getppid() != parent:  # the main process died without telling us
                    return EXIT
            ctrl[BLOCKED] = 0
    return int(ctrl[SEQ])


class DataParallelStep:
    """FusedStep.step over `processes` processes: this one and processes − 1 workers.

    `rows` (R, 2d) holds [x, ẋ] of the data; step_rows(start, stop) trains on rows[start:stop].
    The rows tensor and the step's weights move to shared memory, so write the rows in
    place (e.g. index_select(..., out=rows)). Call close() when done (finish of the loop).
    Workers are spawned, so a script that trains this way needs the usual
    `if __name__ == "__main__":` guard.
    """

    def __init__(self, step: FusedStep, encoder: nn.Module, decoder: nn.Module, rows: Tensor,
                 processes: int) -> None:
        check_processes(processes)
        self.step, self.rows, self.processes = step, rows, processes
        self.d = rows.shape[1] // 2
        flat, adam = step.flat, step.adam
        flat.share_memory()
        adam.m.share_memory_()
        adam.v.share_memory_()
        rows.share_memory_()
        n_workers = processes - 1
        self.control = torch.zeros(n_workers, 8, dtype=torch.int64).share_memory_()
        self.control[:, DONE] = EXIT  # not ready yet
        self.ctrl = self.control.numpy()
        self.grads = [flat.param.grad] + [torch.zeros_like(flat.param.grad).share_memory_()
                                          for _ in range(n_workers)]
        self.losses = [torch.zeros(()).share_memory_() for _ in range(n_workers)]
        self.part = parameter_parts(flat.param.numel(), processes)[0]
        self.theirs = others(self.grads, 0)
        shared = _Shared(flat.param.data, (adam.m, adam.v), self.grads, self.losses, rows, self.control)
        spec = _WorkerSpec(encoder, decoder, step.odd, step.native is not None, adam.lr, self.d)
        ctx = mp.get_context("spawn")  # no fork: the parent may hold threads (OpenMP, DDS)
        self.wake = [ctx.Event() for _ in range(n_workers)]
        self.procs = []
        self.seq = 0
        try:
            for r in range(n_workers):
                proc = ctx.Process(target=_worker_main, name=f"actionmap-train-worker-{r + 1}", daemon=True,
                                   args=(r, spec, shared, self.wake[r]))
                proc.start()
                self.procs.append(proc)
            for r in range(n_workers):
                self._await(r, DONE, 0, START_TIMEOUT_S, "start")
        except BaseException:
            self.close()
            raise

    @torch.no_grad()
    def step_rows(self, start: int, stop: int) -> None:
        """One optimiser step on rows[start:stop] (one mini-batch)."""
        parts = split_rows(start, stop, self.processes)
        self.seq = seq = self.seq + 1
        ctrl = self.ctrl
        for r, (s, e) in enumerate(parts[1:]):
            ctrl[r, START], ctrl[r, STOP], ctrl[r, BATCH] = s, e, stop - start
            ctrl[r, SEQ] = seq
            if ctrl[r, BLOCKED]:
                self.wake[r].set()
        s, e = parts[0]
        u = self.rows[s:e]
        self.step.gradients(u, u[:, : self.d], u[:, self.d :], stop - start)
        ctrl[:, MAIN_DONE] = seq
        for r in range(len(self.procs)):
            self._await(r, DONE, seq, WORKER_TIMEOUT_S, "step")
        self.step.adam.step(self.part, self.theirs)
        for r in range(len(self.procs)):
            self._await(r, UPDATED, seq, WORKER_TIMEOUT_S, "step")

    def take_loss_sum(self) -> float:
        total = self.step.take_loss_sum()
        for loss in self.losses:
            total += float(loss)
            loss.zero_()
        return total

    def _await(self, r: int, column: int, seq: int, timeout: float, what: str) -> None:
        ctrl, proc = self.ctrl[r], self.procs[r]
        deadline = time.monotonic() + timeout
        spins = 0
        while ctrl[column] != seq:
            spins += 1
            if spins & 0x3FF:
                continue
            if ctrl[DONE] == FAILED or not proc.is_alive():
                raise RuntimeError(f"training worker {r + 1} failed during {what} (exit code "
                                   f"{proc.exitcode}; its traceback, if any, is above)")
            if time.monotonic() > deadline:
                raise RuntimeError(f"training worker {r + 1} did not answer within {timeout:.0f} s ({what})")
            if what == "start":
                time.sleep(0.01)

    def close(self) -> None:
        """End the workers (idempotent)."""
        for r in range(len(self.procs)):
            self.ctrl[r, SEQ] = EXIT
            self.wake[r].set()
        for proc in self.procs:
            proc.join(timeout=5.0)
            if proc.is_alive():
                proc.terminate()
                proc.join(timeout=5.0)
        self.procs = []
