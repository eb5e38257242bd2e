"""Throttled logging that costs one clock read while it is throttled.

rclpy's `logger.warn(..., throttle_duration_sec=...)` finds its call site with
inspect.getframeinfo on *every* call, before the throttle drops the message: in the mapper
at 500 Hz a warning that fired each cycle made control cycles late (README, Benchmarks).
Here each call site names a key instead, and a throttled call is a dict lookup and a
monotonic-clock read.
"""

from __future__ import annotations

import time

from rclpy.impl.rcutils_logger import RcutilsLogger


class ThrottledLogger:
    """`node.get_logger()` with per-key throttling: at most one message per key and period."""

    def __init__(self, logger: RcutilsLogger, period_s: float = 1.0) -> None:
        self.logger = logger
        self.period_ns = int(period_s * 1e9)
        self._last_ns: dict[str, int] = {}

    def due(self, key: str, period_s: float | None = None) -> bool:
        """True (and the key's clock restarted) when `key` may log now."""
        now = time.monotonic_ns()
        last = self._last_ns.get(key)
        period = self.period_ns if period_s is None else int(period_s * 1e9)
        if last is not None and now - last < period:
            return False
        self._last_ns[key] = now
        return True

    def info(self, key: str, message: str, period_s: float | None = None) -> None:
        if self.due(key, period_s):
            self.logger.info(message)

    def warn(self, key: str, message: str, period_s: float | None = None) -> None:
        if self.due(key, period_s):
            self.logger.warn(message)

    def error(self, key: str, message: str, period_s: float | None = None) -> None:
        if self.due(key, period_s):
            self.logger.error(message)
