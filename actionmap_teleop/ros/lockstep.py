"""The source end of a lockstep loop: one Joy per sim tick.

In lockstep (sim_robot and mapper `lockstep: true`) the sim steps once per command and the
mapper commands once per action, so the loop is one causal chain: joint state k -> Joy k
(the source) -> action k -> command k -> step -> joint state k + 1. The source publishes its
first Joy at the start and then one in answer to each joint state stamped after the start;
the run is then the same however slow the machine, and a recording of the source replays to
the same run (joy_player `lockstep`).
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

STALL_S = 1.0  # no tick this long after a Joy: the chain lost a message, send that Joy again
# Every tick counts: a deep queue, so ticks that come while the executor is busy are not lost.
TICK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


class LockstepTicks:
    """Counts the sim's ticks (joint states stamped after `start`) and calls `on_tick(k)` for
    each; `resend()` when none came for STALL_S after the last Joy (it was lost: the first Joy
    of a run, when a node further down the chain had not matched its publisher yet)."""

    def __init__(self, node: Node, topic: str, on_tick: Callable[[int], None], resend: Callable[[], None]):
        self.node, self.on_tick, self.resend = node, on_tick, resend
        self.ticks = 0
        self.stalls = 0
        self._start_ns: int | None = None
        self._last_ns = 0
        self._stopped = False
        node.create_subscription(JointState, topic, self._on_state, TICK_QOS)
        node.create_timer(STALL_S / 4, self._check)

    def _now(self) -> int:
        return self.node.get_clock().now().nanoseconds

    def start(self) -> None:
        """From now on ticks count (the first Joy goes out now, from the caller)."""
        self._start_ns = self._last_ns = self._now()

    def stop(self) -> None:
        self._stopped = True

    def _on_state(self, msg: JointState) -> None:
        if self._start_ns is None or self._stopped:
            return
        if msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec < self._start_ns:
            return  # a state from before the start (a reset, the start-up state)
        self.ticks += 1
        self._last_ns = self._now()
        self.on_tick(self.ticks)

    def _check(self) -> None:
        if self._start_ns is None or self._stopped or self._now() - self._last_ns < STALL_S * 1e9:
            return
        self.stalls += 1
        self.node.get_logger().warn(
            f"lockstep: no joint state for {STALL_S:g} s after tick {self.ticks}: sending that Joy again "
            "(is the sim in lockstep, and the mapper?)")
        self._last_ns = self._now()
        self.resend()
