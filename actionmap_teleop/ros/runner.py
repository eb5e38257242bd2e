"""Running a node as an executable: argument handling, clean shutdown, exit codes.

SIGINT and SIGTERM are this module's, not rclpy's: rclpy's handler shuts the context down
at once, after which a node can no longer publish, so a commander stopped by a signal left
its last velocity on the command topic (SIGTERM with the stick held: 0.15-0.20 rad/s, which
a forward velocity controller keeps applying). Here a signal only ends the spin; the node's
`on_exit` (a commander: decelerate, then zeros; ros.command_output) runs while the context
is still alive, then the node is destroyed and the context shut down.
"""

from __future__ import annotations

import gc
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from actionmap_teleop.ros.lean_executor import make_executor, raise_as_shutdown_if_dead
from actionmap_teleop.ros.params import ParamsFileError, check_params_file, params_files, rcl_init_reason

SHUTDOWN_POLL_S = 0.1
SIGNAL_SHUTDOWN_WAIT_S = 1.0  # the longest wait for it (a KeyboardInterrupt of no signal: nothing shuts down)
RCLError = _rclpy.RCLError


def freeze_startup_objects() -> None:
    """Exempt everything allocated so far from the cyclic garbage collector.

    A node that has imported torch, numpy and MuJoCo tracks about 185 000 long-lived
    objects; one full (generation 2) collection of them stalls the control loop for dozens
    of cycles at 500 Hz, at a moment nobody chooses (README, Benchmarks). After gc.freeze()
    a collection scans only what the loop allocates since.
    """
    gc.collect()
    gc.freeze()


class StopSignal:
    """SIGINT and SIGTERM end the spin (they set `requested`) instead of the process."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested: int | None = None
        for sig in self.SIGNALS:
            signal.signal(sig, self._handle)

    def _handle(self, signum, _frame) -> None:
        self.requested = signum


def spin(node: Node, stop: StopSignal | None = None) -> None:
    """Spin `node` until shutdown (`stop` requested, or Ctrl-C, SIGTERM, rclpy.shutdown).

    A no-op timer wakes the executor every SHUTDOWN_POLL_S. Without it we saw a process
    that never exited after SIGTERM: the context was shut down, but the executor's wait
    (no timeout) was never woken, its main thread parked in rcl_wait (gdb), about one
    bench_live_loop run in three at 500 Hz. With the timer the executor sees the
    shut-down context within 0.1 s and raises ExternalShutdownException. It also bounds how
    long a `stop` signal waits (a signal handler runs when the wait returns).
    """
    node.create_timer(SHUTDOWN_POLL_S, lambda: None)
    executor = make_executor(node.context)
    executor.add_node(node)
    freeze_startup_objects()
    try:
        if stop is None:
            executor.spin()
        else:
            while stop.requested is None and node.context.ok():
                executor.spin_once()
    except KeyboardInterrupt:
        await_signal_shutdown(node.context)
        raise
    except ExternalShutdownException:
        raise
    except Exception as err:  # rclpy's executor (the fallback) lets a dying context's error through
        raise_as_shutdown_if_dead(node.context, err)
        raise
    finally:
        executor.remove_node(node)


def await_signal_shutdown(context, timeout: float = SIGNAL_SHUTDOWN_WAIT_S) -> None:
    """After Ctrl-C, wait until rclpy's signal thread has shut the context down.

    On a signal, rclpy's own thread triggers every executor's SIGINT guard condition, walking
    a list that unregistering one frees, and then shuts the contexts down. The
    KeyboardInterrupt reaches the main thread while that thread may still be at work. Tearing
    down then (an executor's guard condition destroyed, a node logging to /rosout) raced it:
    record_demo died by SIGSEGV at SIGINT in 3 of 70 runs of its shutdown test, and the
    faulthandler dump showed no Python thread at fault. The context is shut down last, so
    once it is, the signal thread is done.
    """
    deadline = time.monotonic() + timeout
    while context.ok() and time.monotonic() < deadline:
        time.sleep(0.001)


def _node_of(err: BaseException) -> Node | None:
    """The node whose constructor raised `err` (its frames hold it as `self`), if any.

    A node that fails in __init__ is never returned to run_node, but its logger (the
    name after remapping: `mapper2`, `arm.mapper`) is the one the FATAL line belongs to.
    """
    tb = err.__traceback__
    found = None
    while tb is not None:
        candidate = tb.tb_frame.f_locals.get("self")
        if isinstance(candidate, Node) and hasattr(candidate, "_logger"):
            found = candidate
        tb = tb.tb_next
    return found


def run_node(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """Init rclpy, build the node, spin it until Ctrl-C; return the process exit code.

    A node that cannot start (bad model file, bad parameter) logs why in one FATAL line
    of its own logger and exits 1 (a garbage, binary or unreadable --params-file, or other
    arguments rcl refuses, before any node exists: the executable's logger), so nothing is
    left commanding the robot. SIGINT and SIGTERM end the spin; then, and after an error in
    spin, the node's `on_exit` runs while it can still publish (the module docstring), and the exit code is 0.
    """
    stop = StopSignal()
    args = args if args is not None else sys.argv
    try:
        for path in params_files(args):
            check_params_file(path)
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except (ParamsFileError, RCLError) as err:  # before any node: the executable's name is its logger
        reason = err if isinstance(err, ParamsFileError) else rcl_init_reason(err)
        logger = rclpy.logging.get_logger(Path(args[0]).stem if args else "actionmap_teleop")
        logger.fatal(f"cannot start: {reason}")
        return 1
    node = None
    try:
        node = make_node()
        spin(node, stop)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except (ValueError, FileNotFoundError, KeyError, ParameterException) as err:
        node = node or _node_of(err)
        logger = node.get_logger() if node is not None else rclpy.logging.get_logger("actionmap_teleop")
        reason = err.args[0] if isinstance(err, KeyError) and err.args else err
        logger.fatal(f"cannot start: {reason}")
        return 1
    finally:
        if node is not None:
            exit_node(node)
        _ignore_further_signals()
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


def exit_node(node: Node) -> None:
    """Run the node's `on_exit` (a commander's stop) while its context can still publish.

    A second signal meanwhile does not cut it short (StopSignal only records it)."""
    on_exit = getattr(node, "on_exit", None)
    if on_exit is None or not node.context.ok():
        return
    try:
        on_exit()
    except Exception as err:  # noqa: BLE001 - the way out must go on; say what failed
        node.get_logger().error(f"on exit: {err}")


def _ignore_further_signals() -> None:
    """Finish the teardown whatever else arrives: a second Ctrl-C or a SIGTERM during
    destroy_node() used to end the process with a KeyboardInterrupt traceback (or killed by
    the signal) instead of exit 0; the node has already stopped commanding by then."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
