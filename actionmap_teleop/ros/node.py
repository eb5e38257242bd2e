"""The base of every node in this package: a constructor that fails leaves no node behind."""

from __future__ import annotations

import functools
import time
from collections.abc import Callable

from rclpy.logging import LoggingSeverity
from rclpy.node import Node

from actionmap_teleop.ros.params import hold_wall_clock


class PackageNode(Node):
    """An rclpy Node that destroys itself when its (subclass) constructor raises.

    rcl keeps one /rosout publisher per node name in the process. A node whose __init__
    raised (a bad model file, a bad parameter) is still registered under its name, kept
    alive by the traceback, and when it is collected later it unregisters that name: a
    healthy node of the same name built meanwhile (the study runner's next mapper, the next
    test) then logs to the console only, and /rosout, rqt_console and rosbag lose its lines.
    Measured: a failed `mapper` collected after a new `mapper` started silenced the new
    one on /rosout; destroying the failed one at once does not.

    Every node also refuses sim time (ros.params.hold_wall_clock): `use_sim_time` is read-only.
    """

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        init = cls.__dict__.get("__init__")
        if init is not None:
            cls.__init__ = _destroyed_on_failure(init)

    def debug_every(self, key: str, message: Callable[[], str], period_s: float = 1.0) -> None:
        """A debug line from a per-tick path: at most one per `period_s` per key, and built
        only when `--log-level debug` is on. The throttle comes first: a throttled call is a
        clock read and a dict lookup, cheaper than the logger's own level check."""
        last = self.__dict__.setdefault("_debug_last_ns", {})
        now = time.monotonic_ns()
        if now - last.get(key, -(1 << 62)) < period_s * 1e9:
            return
        last[key] = now
        logger = self.get_logger()
        if logger.is_enabled_for(LoggingSeverity.DEBUG):
            logger.debug(message())

    def on_exit(self) -> None:
        """What the node does on its way out while it can still publish (ros.runner, graph);
        a commander stops the arm here."""

    def destroy_node(self) -> None:
        if not getattr(self, "_destroyed", False):
            self._destroyed = True
            super().destroy_node()


def _destroyed_on_failure(init):
    @functools.wraps(init)
    def guarded(self: PackageNode, *args, **kwargs) -> None:
        try:
            init(self, *args, **kwargs)
            hold_wall_clock(self)  # every node, parameters or not (declare_parameters did it early)
        except BaseException:
            if hasattr(self, "_Node__node"):  # rclpy's Node.__init__ got as far as the rcl node
                self.destroy_node()
            raise

    return guarded
