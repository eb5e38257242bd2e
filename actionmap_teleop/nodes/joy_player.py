"""`joy_player`: replays sensor_msgs/Joy from a rosbag2 bag with the recorded timing.

    joy_player [--ros-args -p bag_path:=DIR -p rate:=2.0 -p loop:=true]

Publishes   `topic` (sensor_msgs/Joy), the bag's messages on that topic.

Message i goes out at start + (t_i - t_0) / rate, t being the bag's log times, on the
node clock; late messages are sent at once rather than dropped (a button press must not
be lost). Header stamps are replaced by the node clock's time at publishing: the recorded
stamps are old, and the mapper rejects input older than its timeout.

With `loop`, playback restarts one typical message interval after the last message.
Otherwise, after the last message the player publishes one all-zero Joy (so nothing keeps
moving), logs "finished", sets `finished` and completes the `done` future; the executable
then exits, while an embedding process (teleop) watches `finished` itself.
Playback waits until `wait_for_subscribers` subscriptions have matched, so the first
messages are not lost to DDS discovery.

Paced playback (`pace_topic`, e.g. the sim's joint_states): the player's clock is not the
node clock but advances `pace_period` s per message on that topic (one sim tick: the sim
integrates a fixed 1 / rate_hz per tick), and the messages due are published right after
each one. A recording of a run through the sim, timed in the sim's ticks, then replays
open loop with the same input at the same simulated time however late the sim's ticks
come on a loaded machine (in real time a late tick is a lost one: a slower sim would
move the arm less than it did while recording, a faster one more).

Lockstep playback (`lockstep`, with `pace_topic`; actionmap_teleop.ros.lockstep): message 0
goes out at the start and message k in answer to the k-th message on `pace_topic` stamped
after it, whatever the timestamps: one Joy per sim tick. With the sim and the mapper in
lockstep, a recording made that way (scripts/record_demo_joy_bag.py) replays to the very run
it was recorded from.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from sensor_msgs.msg import JointState, Joy

from actionmap_teleop.joy.msgs import JOY_QOS, make_joy
from actionmap_teleop.resources import package_dir
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.bag import read_joy_bag
from actionmap_teleop.ros.finite_joy_source import FiniteJoySource
from actionmap_teleop.ros.lockstep import TICK_QOS, LockstepTicks
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.runner import run_node

NODE_NAME = "joy_player"
DEFAULT_BAG = "demo_joy"  # bags/demo_joy, written by scripts/record_demo_joy_bag.py

PARAMS = [
    Param("bag_path", str, "rosbag2 bag directory; empty = the bundled bags/demo_joy", read_only=True),
    Param("topic", str, "Joy topic read from the bag and published", read_only=True),
    Param("loop", bool, "restart at the end instead of finishing", read_only=True),
    Param("rate", float, "playback speed factor (2 = twice as fast)", (0.01, 100.0), read_only=True),
    Param(
        "wait_for_subscribers",
        int,
        "start once this many subscriptions matched; 0: at once",
        (0, 100),
        read_only=True,
    ),
    Param("frame_id", str, "header frame_id of the published messages", read_only=True),
    Param("pace_topic", str, "sensor_msgs/JointState ticks that advance playback; empty: the node clock",
          read_only=True),
    Param("lockstep", bool, "with pace_topic: message k answers the k-th pace message (one per tick)",
          read_only=True),
    Param("pace_period", float, "s of playback per message on pace_topic (the sim's 1 / rate_hz)",
          (1e-4, 10.0), read_only=True),
]

_POLL_S = 0.01  # while waiting for subscribers


class JoyPlayerNode(FiniteJoySource):
    def __init__(
        self, *, context=None, overrides: dict | None = None, shutdown_when_finished: bool = False
    ) -> None:
        super().__init__(NODE_NAME, context=context, shutdown_when_finished=shutdown_when_finished)
        p = declare_parameters(self, PARAMS, f"{NODE_NAME}.yaml", overrides)
        self.bag_path = Path(p["bag_path"]) if p["bag_path"] else package_dir("bags", DEFAULT_BAG)
        bag_topic = topics.root_name(p["topic"])  # a bag holds root names (`joy` is /joy there)
        self.samples = read_joy_bag(self.bag_path, bag_topic)
        if not self.samples:
            raise ValueError(f"bag {self.bag_path} has no messages on {bag_topic}")
        t0 = self.samples[0].t_ns
        # Due times relative to the start of a pass, already divided by the rate.
        self._offsets = [int((s.t_ns - t0) / p["rate"]) for s in self.samples]
        gaps = np.diff(self._offsets)
        self._loop_gap = int(np.median(gaps)) if len(gaps) else int(0.02e9)
        self.loop, self.frame_id = p["loop"], p["frame_id"]
        self.wait_for = p["wait_for_subscribers"]
        self.passes = 0  # completed passes
        self._start_ns: int | None = None
        self._i = 0
        self._waiting_logged = False
        self.pub = self.create_publisher(Joy, p["topic"], JOY_QOS)
        self.paced = bool(p["pace_topic"])
        self._pace_ns = int(round(p["pace_period"] * 1e9))
        self._paced_ns = 0  # the paced clock: pace messages since start x pace_period
        self._pace_from_ns = 0  # pace messages stamped before this (the start) are not counted
        self.lockstep: LockstepTicks | None = None
        if p["lockstep"]:
            if not self.paced:
                raise ValueError("lockstep needs pace_topic (the sim's joint states)")
            self.lockstep = LockstepTicks(self, p["pace_topic"], self._play_tick, self._resend)
        elif self.paced:
            self.create_subscription(JointState, p["pace_topic"], self._on_pace, TICK_QOS)
        self._timer = self.create_timer(_POLL_S, self._tick)
        duration = (self.samples[-1].t_ns - t0) * 1e-9
        self.get_logger().info(
            f"playing {len(self.samples)} Joy messages ({duration:.1f} s) from {self.bag_path} on "
            f"{p['topic']} at rate {p['rate']:g}{', looping' if self.loop else ''}"
            + (f", one per message on {p['pace_topic']} (lockstep)" if self.lockstep
               else f", paced by {p['pace_topic']} ({p['pace_period']:g} s a message)" if self.paced else "")
        )

    def _tick(self) -> None:
        if self.finished:
            return
        now = self.get_clock().now().nanoseconds
        if self._start_ns is None:
            if self.pub.get_subscription_count() < self.wait_for:
                if not self._waiting_logged:
                    self.get_logger().info(
                        f"waiting for {self.wait_for} subscriber(s) on {self.pub.topic_name}"
                    )
                    self._waiting_logged = True
                return
            if self.lockstep is not None:  # message 0 now, then one per tick
                self._start_ns = 0
                self._timer.cancel()
                self.lockstep.start()
                self._play_tick(0)
                return
            if self.paced:  # from now on the pace messages drive playback
                self._start_ns = self._paced_ns = 0
                self._pace_from_ns = now  # ticks queued while the player waited do not count
                self._timer.cancel()
                return
            self._start_ns = now
        if self._play(now):
            return
        # Sleep until the next message is due: one timer, re-armed for each message.
        delay = max(self._start_ns + self._offsets[self._i] - self.get_clock().now().nanoseconds, 100_000)
        self._timer.timer_period_ns = delay
        self._timer.reset()

    def _on_pace(self, msg: JointState) -> None:
        if self._start_ns is None or self.finished:
            return
        if msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec < self._pace_from_ns:
            return
        self._paced_ns += self._pace_ns
        self._play(self._paced_ns)

    def _play_tick(self, k: int) -> None:
        """Lockstep: message k (k = 0 at the start), then the end after the last."""
        if self.finished:
            return
        if k >= len(self.samples):
            self.lockstep.stop()
            self._finish()
            return
        self._i = k
        self._publish_sample(k)

    def _resend(self) -> None:
        self._publish_sample(self._i)

    def _publish_sample(self, i: int) -> None:
        s = self.samples[i]
        self.pub.publish(make_joy(self.get_clock().now().to_msg(), s.axes, s.buttons, self.frame_id))
        self.published += 1

    def _play(self, now: int) -> bool:
        """Publish what is due by `now` (the player's clock); True when playback has finished."""
        while self._i < len(self.samples) and self._start_ns + self._offsets[self._i] <= now:
            self._publish_sample(self._i)
            self._i += 1
        if self._i == len(self.samples):
            self.passes += 1
            if not self.loop:
                self._finish()
                return True
            self._start_ns += self._offsets[-1] + self._loop_gap
            self._i = 0
        return False

    def _finish(self) -> None:
        last = self.samples[-1]
        summary = f"played {self.published} messages from {self.bag_path}"
        self.finish(len(last.axes), len(last.buttons), summary)


def main(args: list[str] | None = None) -> int:
    return run_node(lambda: JoyPlayerNode(shutdown_when_finished=True), args)


if __name__ == "__main__":
    raise SystemExit(main())
