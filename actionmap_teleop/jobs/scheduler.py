"""Many training runs at once: one scheduler, three places to run them.

A `Job` is a picklable call `fn(*args)` that wants `threads` CPU threads (torch's). `run_jobs`
submits every job to a backend, takes the results as they finish and hands each to
`on_done` at once (the caller writes it to its cache there, so a run killed half-way keeps
every map that finished), retries a job that raised once and then reports it as a
`Failure` with its error while the others go on, and counts finished jobs on a progress
bar with an ETA. The backends differ only in where the calls run:

  InProcess       here, one after another (`evaluate`'s default)
  LocalProcesses  N spawned worker processes on this machine (`evaluate --jobs N`)
  RayBackend      Ray tasks with num_cpus = threads (`evaluate --ray [ADDRESS]`): on a local
                  Ray started for the run, or on a cluster (`auto`, `ray://host:10001`)

Ray is optional (`pip install .[ray]`) and imported only by RayBackend. A job's result
comes back to this process (through Ray's object store from a cluster), so workers need
neither this machine's files nor a shared disk. Every backend sets torch's thread count
to the job's before calling it: training is deterministic for a seed and a thread count,
so the same jobs give bit-identical results on every backend.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import socket
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import torch

RETRIES = 1  # a job that raised is run once more before it counts as failed
RAY_MISSING = "Ray is not installed: pip install '.[ray]' (or pip install -r requirements-ray.txt)"
# "0": Ray's nodes use 127.0.0.1, as on macOS/Windows (ray_constants.ENABLE_RAY_CLUSTER)
RAY_LOOPBACK = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
Status = Callable[[str], None]  # shows a line of progress (the bar's postfix)


class BackendError(RuntimeError):
    """A backend could not start (Ray not reachable at its address, ...): nothing was submitted."""


@dataclass(frozen=True)
class Job:
    key: str  # unique among the jobs of one run_jobs call; names it in logs and failures
    fn: Callable[..., Any]  # module-level (picklable by reference)
    args: tuple = ()
    threads: int = 1
    progress: bool = False  # fn takes progress=<Status>; only the in-process backend passes one


@dataclass(frozen=True)
class Failure:
    key: str
    error: str  # the last attempt's, one line
    attempts: int


Finished = tuple[Job, Any, BaseException | None]  # (job, value, None) or (job, None, error)


class Backend(Protocol):
    name: str
    workers: int  # jobs that run at once

    def submit(self, job: Job) -> None: ...

    def next_done(self, status: Status) -> Finished:
        """Block until a submitted job finishes."""
        ...

    def close(self, cancel: bool = False) -> None: ...

    def describe(self) -> dict: ...


def call_with_threads(fn: Callable[..., Any], args: tuple, threads: int, **kwargs: Any) -> Any:
    """fn(*args) with torch's thread count set to `threads` (restored after)."""
    before = torch.get_num_threads()
    torch.set_num_threads(max(1, threads))
    try:
        return fn(*args, **kwargs)
    finally:
        torch.set_num_threads(before)


def describe_error(err: BaseException) -> str:
    """One line: the exception's type and message (a Ray task error: the error inside it)."""
    err = getattr(err, "cause", None) or err  # ray.exceptions.RayTaskError wraps the task's own
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0] if text else ''}".rstrip(": ")


# ----------------------------------------------------------------------------- backends


class InProcess:
    """The jobs one after another in this process (Ctrl-C stops the one running)."""

    name = "serial"
    workers = 1

    def __init__(self) -> None:
        self._queue: deque[Job] = deque()

    def submit(self, job: Job) -> None:
        self._queue.append(job)

    def next_done(self, status: Status) -> Finished:
        job = self._queue.popleft()
        status(job.key)
        kwargs = {"progress": _throttled(lambda text: status(f"{job.key}: {text}"))} if job.progress else {}
        try:
            return job, call_with_threads(job.fn, job.args, job.threads, **kwargs), None
        except Exception as err:  # noqa: BLE001 - a failed job is reported, the others go on
            return job, None, err

    def close(self, cancel: bool = False) -> None:
        self._queue.clear()

    def describe(self) -> dict:
        return {"backend": self.name, "workers": 1}


def _throttled(status: Status, interval: float = 0.5) -> Status:
    """`status` at most every `interval` seconds (a job reports every epoch; a bar need not redraw)."""
    last = [-math.inf]

    def show(text: str) -> None:
        if time.monotonic() - last[0] >= interval:
            last[0] = time.monotonic()
            status(text)

    return show


def _exit_with_parent(parent: int) -> None:
    """A worker's watchdog: a driver killed with SIGKILL cannot stop its workers, so they stop
    themselves (else they would train on, then wait on the dead driver's queue forever)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="exit-with-parent").start()


class LocalProcesses:
    """The jobs in `workers` spawned processes on this machine (no Ray needed)."""

    name = "processes"

    def __init__(self, workers: int) -> None:
        self.workers = max(1, workers)
        self._pool = None
        self._running: dict[Any, Job] = {}

    def _executor(self):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        if self._pool is None:  # spawn: no fork of a process with torch threads running
            self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=_exit_with_parent, initargs=(os.getpid(),))
        return self._pool

    def submit(self, job: Job) -> None:
        from concurrent.futures.process import BrokenProcessPool

        try:
            future = self._executor().submit(call_with_threads, job.fn, job.args, job.threads)
        except BrokenProcessPool:  # a worker died (killed, out of memory): start a fresh pool
            self._pool = None
            future = self._executor().submit(call_with_threads, job.fn, job.args, job.threads)
        self._running[future] = job

    def next_done(self, status: Status) -> Finished:
        from concurrent.futures import FIRST_COMPLETED, wait

        done, _ = wait(list(self._running), return_when=FIRST_COMPLETED)
        future = next(iter(done))
        job = self._running.pop(future)
        err = future.exception()
        return (job, None, err) if err is not None else (job, future.result(), None)

    def close(self, cancel: bool = False) -> None:
        if self._pool is None:
            return
        if cancel:  # Ctrl-C: stop the running jobs too, not only the queued ones
            # A job waiting for a busy worker sits half-written in the pipe to the workers; once
            # they are killed nobody reads it, and the pool's clean-up at exit joins the thread
            # that writes it: the process then never exits (seen on Python 3.11.2: `kill` hung
            # evaluate in CI). Let that thread go (test_eval_cancel_exits).
            queue = getattr(self._pool, "_call_queue", None)
            if queue is not None:
                queue.cancel_join_thread()
            for process in list((getattr(self._pool, "_processes", None) or {}).values()):
                process.terminate()
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)
        self._pool, self._running = None, {}

    def describe(self) -> dict:
        return {"backend": self.name, "workers": self.workers}


class RayBackend:
    """Ray tasks, num_cpus = the job's threads: a local Ray of `workers` × `threads` CPUs started
    for the run (address None), or the cluster at `address` ("auto", "ray://host:10001")."""

    name = "ray"

    def __init__(self, address: str | None, workers: int, threads: int) -> None:
        if address is None:  # a one-machine Ray on the loopback address, not the network's (read at import)
            os.environ.setdefault(RAY_LOOPBACK, "0")
        try:
            import ray
        except ImportError as err:
            raise RuntimeError(RAY_MISSING) from err
        self.ray, self.address = ray, address
        self._started = not ray.is_initialized()
        if self._started:
            _check_reachable(address)
            try:
                ray.init(**self._init_args(address, workers * threads))
            except Exception as err:  # noqa: BLE001 - whatever Ray raises, say where and why in one line
                where = "start a local Ray" if address is None else f"connect to Ray at {address}"
                raise BackendError(f"cannot {where}: {describe_error(err)}") from err
        cpus = float(ray.cluster_resources().get("CPU", 0))
        self.workers = max(1, int(cpus // max(1, threads)))
        self._remote: dict[int, Any] = {}
        self._refs: dict[int, tuple[Any, Any]] = {}  # id(arg) -> (arg, its object ref)
        self._running: dict[Any, Job] = {}

    @staticmethod
    def _init_args(address: str | None, cpus: int) -> dict:
        if address is None:
            return {"num_cpus": max(1, cpus), "include_dashboard": False, "logging_level": logging.WARNING}
        # A cluster's nodes run this checkout's code (shipped with the job), not what they have
        # installed: the same code as a serial run. They need the package's dependencies.
        package = Path(__file__).resolve().parents[1]
        args = {"address": address, "runtime_env": {"py_modules": [str(package)]}}
        # A Ray client (ray://) passes its other arguments on to the cluster's ray.init, which
        # then fails to start the client's server: give it none.
        return args if address.startswith("ray://") else {**args, "logging_level": logging.WARNING}

    def _task(self, threads: int):
        if threads not in self._remote:  # max_retries=0: run_jobs retries, the same way everywhere
            self._remote[threads] = self.ray.remote(num_cpus=threads, max_retries=0)(_call_ray)
        return self._remote[threads]

    def _ref(self, arg: Any) -> Any:
        """Large arguments (a data set) go to the object store once, however many jobs use them."""
        if isinstance(arg, str | int | float | bool | type(None)):
            return arg
        if id(arg) not in self._refs:
            self._refs[id(arg)] = (arg, self.ray.put(arg))
        return self._refs[id(arg)][1]

    def submit(self, job: Job) -> None:
        # Each argument on its own: Ray resolves object refs passed as arguments, not inside a tuple.
        ref = self._task(job.threads).remote(job.fn, job.threads, *(self._ref(a) for a in job.args))
        self._running[ref] = job

    def next_done(self, status: Status) -> Finished:
        while True:
            ready, _ = self.ray.wait(list(self._running), num_returns=1, timeout=1.0)
            if ready:
                break
        job = self._running.pop(ready[0])
        try:
            return job, self.ray.get(ready[0]), None
        except Exception as err:  # noqa: BLE001 - the task's error, or its worker's death
            return job, None, err

    def close(self, cancel: bool = False) -> None:
        if cancel:
            for ref in list(self._running):
                with contextlib.suppress(Exception):
                    self.ray.cancel(ref, force=True)
        self._running, self._refs = {}, {}
        if self._started and self.ray.is_initialized():
            self.ray.shutdown()

    def describe(self) -> dict:
        cpus = self.ray.cluster_resources().get("CPU", 0) if self.ray.is_initialized() else 0
        nodes = len(self.ray.nodes()) if self.ray.is_initialized() else 0
        return {"backend": self.name, "address": self.address or "local", "workers": self.workers,
                "cluster_cpus": cpus, "nodes": nodes, "ray": self.ray.__version__}


def _check_reachable(address: str | None, timeout: float = 5.0) -> None:
    """BackendError unless a host:port address (ray://host:port too) accepts a connection: Ray's
    own connect waits for minutes on an address where nothing listens."""
    if address is None or address == "auto":
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except (OSError, ValueError) as err:
        raise BackendError(f"cannot connect to Ray at {address}: {err} (expected auto, host:port of the "
                           "head's GCS, or ray://host:10001; start one with `ray start --head`)") from err


def _call_ray(fn: Callable[..., Any], threads: int, *args: Any) -> Any:
    """What a Ray task runs: fn(*args), its object refs resolved by Ray, on the job's threads."""
    return call_with_threads(fn, args, threads)


def ray_missing() -> str | None:
    """None when Ray can be imported, else what to install (checked before a run starts)."""
    import importlib.util

    return RAY_MISSING if importlib.util.find_spec("ray") is None else None


def make_backend(jobs: int = 1, threads: int = 1, ray: str | None = None) -> Backend:
    """The backend for evaluate's flags: --ray [ADDRESS] ("local": a Ray started here with `jobs`
    workers), else --jobs N > 1 processes, else this process."""
    if ray is not None:
        return RayBackend(None if ray == "local" else ray, max(1, jobs), threads)
    return LocalProcesses(jobs) if jobs > 1 else InProcess()


# ----------------------------------------------------------------------------- the scheduler


def run_jobs(jobs: Iterable[Job], backend: Backend, on_done: Callable[[Job, Any], None], *,
             retries: int = RETRIES, total: int | None = None, initial: int = 0, progress: bool = True,
             desc: str = "training", unit: str = "map") -> list[Failure]:
    """Run every job on `backend`, `on_done(job, value)` as each finishes; the failures.

    A job that raises is submitted again, up to `retries` times; then it is a Failure
    (its error printed to stderr) and the others go on. The bar counts `initial` (done
    before, e.g. found in a cache) plus the jobs finished, of `total`. Ctrl-C (or an error in
    on_done) cancels what is still running and is raised; what on_done took is kept.
    """
    from tqdm import tqdm

    jobs = list(jobs)
    attempts = dict.fromkeys((j.key for j in jobs), 1)
    bar = tqdm(total=initial + len(jobs) if total is None else total, initial=initial, desc=desc, unit=unit,
               disable=not progress, dynamic_ncols=True, smoothing=0.1)
    failures: list[Failure] = []
    try:
        for job in jobs:
            backend.submit(job)
        remaining = len(jobs)
        while remaining:
            job, value, err = backend.next_done(bar.set_postfix_str)
            if err is not None and not isinstance(err, Exception):
                raise err  # a worker's KeyboardInterrupt (Ctrl-C reached it too): stop, never retry
            if err is not None and attempts[job.key] <= retries:
                bar.write(f"{desc}: {job.key} failed ({describe_error(err)}); trying it again", sys.stderr)
                attempts[job.key] += 1
                backend.submit(job)
                continue
            remaining -= 1
            if err is None:
                on_done(job, value)
            else:
                failures.append(Failure(job.key, describe_error(err), attempts[job.key]))
                bar.write(f"{desc}: {job.key} failed {attempts[job.key]} times: {failures[-1].error}",
                          sys.stderr)
            bar.set_postfix_str(f"{job.key} done" + (f", {len(failures)} failed" if failures else ""))
            bar.update(1)
    except BaseException:
        backend.close(cancel=True)
        raise
    finally:
        bar.close()
    return failures


__all__ = ["Backend", "BackendError", "Failure", "InProcess", "Job", "LocalProcesses", "RayBackend",
           "describe_error", "make_backend", "ray_missing", "run_jobs"]
