"""A single-threaded executor that keeps its wait set between waits.

rclpy's SingleThreadedExecutor rebuilds everything for every wait, in Python: it lists each
node's entities, enters every handle's context, allocates a new rcl wait set, and wraps each
ready callback in a Task (a coroutine and a future). For a node with the mapper's entities at
500 Hz (the mapper's timer, its joint states, its actions) that was most of a core and the
cause of late control cycles (README, Benchmarks). `LeanExecutor` does the same work with
what does not change kept:

- the entities, their entered handles and the wait set are built once and rebuilt only
  when the set of entities changes. A node wakes its executor (`wake()`) whenever it
  creates or destroys an entity, and that wake marks the entities for a check (compared by
  identity, then); otherwise a wait only compares the node list, far cheaper than listing
  every entity of the mapper at each of ~1000 waits a second at 500 Hz;
- waitables (QoS event handlers) are waited on and checked every WAITABLES_EVERY waits;
- ready timers, subscriptions, services, clients and guard conditions are taken and their
  callbacks called directly, in the order SingleThreadedExecutor uses (timers,
  subscriptions, guard conditions, clients, services, node by node), every ready one per
  wait;
- between callbacks it checks the context, so one that a signal shut down mid-dispatch ends
  the spin (ExternalShutdownException) instead of running callbacks on a dead context, and a
  callback that raised because the context died under it ends the spin the same way;
- anything else takes rclpy's own path: pending tasks (done callbacks of futures, coroutine
  callbacks), waitables (QoS event handlers) that are ready, and spin_until_future_complete's
  timeout objects, so behaviour is rclpy's wherever this file does not apply.

Callbacks run as they would there: a callback's exception propagates out of spin_once, and a
coroutine callback becomes a task that rclpy's path then runs.

`make_executor` is how the package gets one (node processes: ros.runner; in-process graphs:
graph.LiveGraph). ACTIONMAP_TELEOP_EXECUTOR=rclpy gives rclpy's SingleThreadedExecutor
instead: the fallback if this one ever misbehaves, and bench/bench_live_loop.py's baseline.
This file reads rclpy's private attributes, so it runs only on the rclpy releases in
TESTED_RCLPY and only where those attributes are there; elsewhere make_executor logs one
WARN and gives rclpy's SingleThreadedExecutor.
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Callable
from contextlib import ExitStack, suppress
from importlib.metadata import PackageNotFoundError, version

import rclpy.logging
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.subscription import Subscription
from rclpy.task import Future
from rclpy.utilities import timeout_sec_to_nsec
from rclpy.waitable import NumberOfEntities

try:  # not rclpy's public API: a release without them gets rclpy's executor (make_executor)
    from rclpy.executors import TimeoutObject
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    _MISSING_IMPORT: str | None = None
except ImportError as err:
    _MISSING_IMPORT = str(err)

EXECUTOR_ENV = "ACTIONMAP_TELEOP_EXECUTOR"  # lean (default) | rclpy
# The rclpy releases this file was run against (test/test_lean_executor*.py): any other one
# gets rclpy's executor, since a private attribute can change meaning without changing name.
TESTED_RCLPY = ("7.1.6",)
# Where the installed release is read: the ros-jazzy-rclpy wheel, its ros-rclpy core, a colcon
# or apt build of rclpy.
RCLPY_DISTRIBUTIONS = ("ros-jazzy-rclpy", "ros-rclpy", "rclpy")
# rclpy's private attributes read here, on the executor and on classes. Subscriptions'
# `_callback_type` and waitables' `_futures` exist only per entity: TESTED_RCLPY covers them.
EXECUTOR_PRIVATES = ("_guard", "_sigint_gc", "_tasks", "_cb_iter", "_is_shutdown", "_context",
                     "_work_tracker")
CLASS_PRIVATES = ((Future, "_set_executor"), (SingleThreadedExecutor, "_spin_once_impl"))
FALLBACK_COST = ("it rebuilds its wait set in Python at every wait: more CPU per callback and more late "
                 "control cycles at 500 Hz, README Benchmarks")
_fallback_warned = False  # one WARN per process, however many executors it makes
# Waitables (rclpy's QoS event handlers: about two per publisher and subscription, 14 in the
# mapper) join every this many waits only: an incompatible-QoS event keeps until it is taken,
# and checking them at every wait was a fifth of the executor's own time.
WAITABLES_EVERY = 16


def make_executor(context=None) -> SingleThreadedExecutor:
    """The package's single-threaded executor: LeanExecutor unless the environment says rclpy
    or this rclpy is not one LeanExecutor runs on (one WARN, then rclpy's)."""
    global _fallback_warned
    kind = os.environ.get(EXECUTOR_ENV, "lean")
    if kind == "rclpy":
        return SingleThreadedExecutor(context=context)
    if kind != "lean":
        raise ValueError(f"{EXECUTOR_ENV} must be lean or rclpy, not {kind!r}")
    problem = _MISSING_IMPORT or untested_rclpy()
    executor = None
    if problem is None:
        executor = LeanExecutor(context=context)
        problem = missing_private(executor)
    if problem is None:
        return executor
    if executor is not None:
        executor.shutdown()
    if not _fallback_warned:
        _fallback_warned = True
        rclpy.logging.get_logger("lean_executor").warning(
            f"LeanExecutor off: {problem}; using rclpy's SingleThreadedExecutor instead ({FALLBACK_COST}). "
            f"{EXECUTOR_ENV}=rclpy chooses it without this warning.")
    return SingleThreadedExecutor(context=context)


def rclpy_version() -> str | None:
    """The installed rclpy release, from the first of RCLPY_DISTRIBUTIONS that is installed."""
    for name in RCLPY_DISTRIBUTIONS:
        with suppress(PackageNotFoundError):
            return version(name)
    return None


def untested_rclpy() -> str | None:
    """Why this rclpy is not one LeanExecutor was tested on, or None."""
    found = rclpy_version()
    if found in TESTED_RCLPY:
        return None
    tested = ", ".join(TESTED_RCLPY)
    if found is None:
        names = ", ".join(RCLPY_DISTRIBUTIONS)
        return f"rclpy's version is unknown (none of {names} is installed; tested: {tested})"
    return f"rclpy {found} is untested (tested: {tested})"


def missing_private(executor: SingleThreadedExecutor) -> str | None:
    """The first private rclpy attribute LeanExecutor reads that this rclpy lacks, or None."""
    for owner, name in CLASS_PRIVATES:
        if not hasattr(owner, name):
            return f"rclpy has no {owner.__name__}.{name}"
    for name in EXECUTOR_PRIVATES:
        if not hasattr(executor, name):
            return f"rclpy has no Executor.{name}"
    if not hasattr(executor._guard, "_executor_triggered"):
        return "rclpy has no GuardCondition._executor_triggered"
    return None


class _Entities:
    """One node set's entities with their handles entered and a wait set sized for them."""

    def __init__(self, executor: LeanExecutor, nodes: list) -> None:
        self.nodes = nodes
        self.key = _key(nodes)
        # (handle pointer, entity) per node and kind (timers, subscriptions, guard conditions,
        # clients, services), read once: `pointer` is a C call every time.
        self.ready_lists = [tuple([(e.handle.pointer, e) for e in kind]
                                  for kind in (n.timers, n.subscriptions, n.guards, n.clients, n.services))
                            for n in nodes]
        self.timers, self.subscriptions, guards, self.clients, self.services = (
            [e for per in self.ready_lists for _, e in per[k]] for k in range(5))
        self.guards = guards + [executor._guard, executor._sigint_gc]
        self.guard_pointers = [(g.handle.pointer, g) for g in self.guards]
        self.waitables = [w for n in nodes for w in n.waitables]
        self.stack = ExitStack()
        self.stack.enter_context(executor.context.handle)  # first in, last out: outlives the handles
        for entity in (*self.timers, *self.subscriptions, *self.guards, *self.clients, *self.services):
            self.stack.enter_context(entity.handle)  # kept entered: not destroyed while waited on
        count = NumberOfEntities(len(self.subscriptions), len(self.guards), len(self.timers),
                                 len(self.clients), len(self.services))
        for waitable in self.waitables:
            self.stack.enter_context(waitable)
            count += waitable.get_num_entities()
        self.wait_set = _rclpy.WaitSet(count.num_subscriptions, count.num_guard_conditions, count.num_timers,
                                       count.num_clients, count.num_services, count.num_events,
                                       executor.context.handle)

    def fill(self, with_waitables: bool) -> None:
        ws = self.wait_set
        ws.clear_entities()
        for s in self.subscriptions:
            ws.add_subscription(s.handle)
        for c in self.clients:
            ws.add_client(c.handle)
        for s in self.services:
            ws.add_service(s.handle)
        for t in self.timers:
            ws.add_timer(t.handle)
        for g in self.guards:
            ws.add_guard_condition(g.handle)
        if with_waitables:
            for w in self.waitables:
                w.add_to_wait_set(ws)

    def close(self) -> None:
        # The wait set goes first, while the context handle is still held: left to the garbage
        # collector it could be finalised after the context (a node process at Ctrl-C).
        self.wait_set.destroy_when_not_in_use()
        self.stack.close()


def raise_as_shutdown_if_dead(context, err: Exception) -> None:
    """A callback that failed because a signal shut the context down under it is a shutdown.

    rclpy's signal handler shuts the context down from its own thread, so a SIGTERM can land
    between the liveness check and a callback's publish(): the publish raises RCLError
    ("publisher's context is invalid"), seen once as a traceback and exit 1 of sim_robot in CI.
    """
    if not context.ok():
        raise ExternalShutdownException() from err


def _key(nodes: list) -> tuple:
    """The identity of every entity the nodes have now: a change means a rebuild."""
    return tuple((id(n), *map(id, n.timers), 0, *map(id, n.subscriptions), 0, *map(id, n.guards), 0,
                  *map(id, n.clients), 0, *map(id, n.services), 0, *map(id, n.waitables)) for n in nodes)


class LeanExecutor(SingleThreadedExecutor):
    """SingleThreadedExecutor's behaviour at a fraction of its cost per callback (module doc)."""

    def __init__(self, *, context=None) -> None:
        self._entities_changed = True  # set by wake(): a node created or destroyed an entity
        super().__init__(context=context)
        self._entities: _Entities | None = None
        self._waits = 0

    def wake(self) -> None:
        """What a node calls after it creates or destroys an entity (and rclpy on shutdown)."""
        self._entities_changed = True
        super().wake()

    def _spin_once_impl(self, timeout_sec=None, wait_condition: Callable[[], bool] = lambda: False) -> None:
        if self._tasks or self._cb_iter is not None or isinstance(timeout_sec, TimeoutObject):
            return super()._spin_once_impl(timeout_sec, wait_condition)
        if self._is_shutdown or wait_condition():
            return None
        entities = self._current_entities()
        self._waits += 1
        with_waitables = self._waits % WAITABLES_EVERY == 0
        entities.fill(with_waitables)
        entities.wait_set.wait(timeout_sec_to_nsec(timeout_sec))
        if self._is_shutdown:
            return None
        if not self._context.ok():
            raise ExternalShutdownException()
        with self._work_tracker:
            try:
                self._dispatch(entities, with_waitables)
            except Exception as err:
                raise_as_shutdown_if_dead(self._context, err)
                raise
        return None

    def _current_entities(self) -> _Entities:
        nodes = list(self.get_nodes())
        e = self._entities
        if e is not None and not self._entities_changed and e.nodes == nodes:
            return e
        self._entities_changed = False  # before the look: a change from now on marks it again
        if e is None or e.key != _key(nodes):
            if e is not None:
                e.close()
            self._entities = _Entities(self, nodes)
        return self._entities

    def _dispatch(self, e: _Entities, with_waitables: bool) -> None:
        ws = e.wait_set
        subs = set(ws.get_ready_entities("subscription"))
        guards = set(ws.get_ready_entities("guard_condition"))
        timers = set(ws.get_ready_entities("timer"))
        clients = set(ws.get_ready_entities("client"))
        services = set(ws.get_ready_entities("service"))
        for pointer, gc in e.guard_pointers:
            if pointer in guards:
                gc._executor_triggered = True
        if with_waitables:  # QoS events and the like: rclpy's own handling, as a task
            for waitable in e.waitables:
                if waitable.is_ready(ws):
                    for future in waitable._futures:
                        future._set_executor(self)
                    self.create_task(waitable.execute, waitable.take_data())
        for node_timers, node_subs, node_guards, node_clients, node_services in e.ready_lists:
            for pointer, tmr in node_timers:
                if pointer in timers and tmr.handle.is_timer_ready():
                    tmr.handle.call_timer()
                    self._call(tmr.callback)
            for pointer, sub in node_subs:
                if pointer in subs:
                    self._take_message(sub)
            for _, gc in node_guards:
                if gc._executor_triggered:
                    gc._executor_triggered = False
                    if gc.callback is not None:
                        self._call(gc.callback)
            for pointer, client in node_clients:
                if pointer in clients:
                    self._take_response(client)
            for pointer, srv in node_services:
                if pointer in services:
                    self._serve(srv)

    def _ensure_live(self) -> None:
        """Between callbacks: one that shut the context down (Ctrl-C, SIGTERM) ends the spin."""
        if not self._context.ok():
            raise ExternalShutdownException()

    def _call(self, callback: Callable, *args) -> None:
        self._ensure_live()
        result = callback(*args)
        if inspect.iscoroutine(result):
            self.create_task(result)  # rclpy's path runs it on the next spin

    def _take_message(self, sub) -> None:
        self._ensure_live()
        try:
            msg_info = sub.handle.take_message(sub.msg_type, sub.raw)
        except InvalidHandle:
            return
        if msg_info is None:
            return
        if sub._callback_type is Subscription.CallbackType.MessageOnly:
            self._call(sub.callback, msg_info[0])
        else:
            self._call(sub.callback, *msg_info)

    def _take_response(self, client) -> None:
        self._ensure_live()
        try:
            header, response = client.handle.take_response(client.srv_type.Response)
        except InvalidHandle:
            return
        if header is None:
            return
        try:
            future = client.get_pending_request(header.request_id.sequence_number)
        except KeyError:
            return  # the request was cancelled
        future._set_executor(self)
        future.set_result(response)

    def _serve(self, srv) -> None:
        self._ensure_live()
        try:
            request, header = srv.handle.service_take_request(srv.srv_type.Request)
        except InvalidHandle:
            return
        if header is None:
            return
        response = srv.callback(request, srv.srv_type.Response())
        if inspect.iscoroutine(response):
            raise TypeError(f"service {srv.srv_name}: coroutine callbacks are not supported here")
        srv.send_response(response, header)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        done = super().shutdown(timeout_sec)
        if self._entities is not None:
            self._entities.close()
            self._entities = None
        return done

    def remove_node(self, node) -> None:
        super().remove_node(node)
        if self._entities is not None:  # let its handles go now, not at the next wait
            self._entities.close()
            self._entities = None
