"""The shared end of a finite Joy source (bag player, scripted stick)."""

from __future__ import annotations

from rclpy.task import Future

from actionmap_teleop.joy.msgs import zero_joy
from actionmap_teleop.ros.node import PackageNode


class FiniteJoySource(PackageNode):
    """A node that publishes a finite Joy sequence on `self.pub` from `self._timer`.

    When it ends, `finish` publishes one all-zero message (so nothing keeps moving), stops
    the timer, sets `finished` and `done`, and, for an executable, shuts the process down.
    """

    def __init__(self, name: str, *, context=None, shutdown_when_finished: bool = False) -> None:
        super().__init__(name, context=context)
        self._shutdown_when_finished = shutdown_when_finished
        self.finished = False
        self.done = Future()
        self.published = 0  # messages published so far (without the final zero)
        self.frame_id = "joy"

    def finish(self, n_axes: int, n_buttons: int, summary: str) -> None:
        self.pub.publish(zero_joy(self.get_clock().now().to_msg(), n_axes, n_buttons, self.frame_id))
        self._timer.cancel()
        self.finished = True
        self.get_logger().info(f"finished: {summary}")
        self.done.set_result(True)
        if self._shutdown_when_finished:
            # Give the last messages a moment to leave before the process goes away.
            self.create_timer(0.3, lambda: self.context.try_shutdown())
