"""What `cmd_guard` decides, without ROS: forward, refuse or stop the arm (nodes/cmd_guard.py has the rules).

`CommandGuard` judges each command of the stream (`on_command`: forward it unchanged, or
refuse it and send a zero) and the stream's end (`check`, once per check period: a zero at
the stop, then `zero_repeats` - 1 more, one per check, then silence), and gives the status
(`status`). The node publishes what it says and logs its notes: each (level "info", "warn",
key, text), the key a throttle key or None for a line logged each time.

Times are ints in ns, passed in: `wall_ns` the wall clock (DDS source timestamps are on it),
`mono_ns` the monotonic clock. `timeout_ns` and `zero_repeats` are live parameters, set on
the guard as they change.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from actionmap_teleop.status_codes import Problem, StatusCode

Note = tuple[str, str | None, str]  # (level, throttle key or None, text)


@dataclass(frozen=True)
class Verdict:
    """What to do with one command: forward it unchanged, or send a zero (refused); and the notes."""

    forward: bool
    zero: bool = False
    notes: list[Note] = field(default_factory=list)


class CommandGuard:
    """The guard's state between the commander (`input_name`) and the controller (`output_name`)."""

    def __init__(self, *, joint_count: int, timeout: float, zero_repeats: int, input_name: str = "input",
                 output_name: str = "output") -> None:
        self.joint_count = joint_count
        self.timeout_ns = int(timeout * 1e9)
        self.zero_repeats = zero_repeats
        self.input_name, self.output_name = input_name, output_name
        self.stops = 0  # times the guard stopped a moving arm
        self.refused = 0  # messages not forwarded (wrong length, NaN/Inf, too old)
        self.forwarding = False  # the last valid command is younger than the timeout
        self.moving = False  # the last forwarded command was non-zero
        self.last_src_ns = 0  # DDS source timestamp (wall clock) of the last forwarded command; 0: none yet
        self.last_arrival_ns = 0  # its arrival on the monotonic clock
        self.stopped_ns = 0  # monotonic time of the last stop (timeout or refusal)
        self.stopped_by_refusal = False
        self.refusal: tuple[Problem, int] | None = None  # the last refusal and its monotonic time
        self.zeros_left = 0  # zeros still to send, one per check

    # --- commands in -----------------------------------------------------------------------------
    def on_command(self, data: Sequence[float], sent_ns: int, wall_ns: int, mono_ns: int) -> Verdict:
        """One command, `sent_ns` its DDS source timestamp (0: unknown)."""
        problem = self.problem(data, sent_ns, wall_ns)
        if problem is not None:
            return self._refuse(problem, mono_ns)
        self.last_src_ns, self.last_arrival_ns = sent_ns, mono_ns
        self.moving = any(v != 0.0 for v in data)
        self.zeros_left = 0  # a fresh command supersedes the zeros still due
        if self.forwarding:
            return Verdict(True)
        self.forwarding = True
        return Verdict(True, notes=[self._resumed(mono_ns)])

    def problem(self, data: Sequence[float], sent_ns: int, wall_ns: int) -> Problem | None:
        """Why the command cannot be forwarded, if it cannot."""
        if len(data) != self.joint_count:
            return Problem(StatusCode.INVALID_INPUT,
                           f"command has {len(data)} values, expected {self.joint_count}")
        if not all(map(math.isfinite, data)):
            return Problem(StatusCode.NONFINITE_INPUT, "non-finite command ["
                           + ", ".join(f"{v:.4g}" for v in data) + "]")
        if sent_ns:
            age_ns = wall_ns - sent_ns
            timeout = self.timeout_ns * 1e-9
            if age_ns > self.timeout_ns:
                return Problem(StatusCode.STALE_INPUT, f"command is {age_ns * 1e-9:.3f} s old by its DDS "
                               f"source timestamp (timeout {timeout:g} s)")
            if age_ns < -self.timeout_ns:
                return Problem(StatusCode.STALE_INPUT, f"command's DDS source timestamp is "
                               f"{-age_ns * 1e-9:.3f} s in the future (limit {timeout:g} s): is the "
                               "sender's clock synchronised?")
        return None

    def _refuse(self, problem: Problem, mono_ns: int) -> Verdict:
        """Not forwarded: counted, warned (throttled), and a zero at once; a stop if the arm was moving."""
        self.refused += 1
        self.refusal = (problem, mono_ns)
        moving = self.forwarding and self.moving
        if self.forwarding:
            self._halt(mono_ns, by_refusal=True)
        what = "arm stopped" if moving else "sent zero instead"
        return Verdict(False, zero=True, notes=[
            ("warn", f"refused-{problem.code.name}",
             f"refused a command ({problem.reason}): {what} ({self.refused} refused)")])

    def _resumed(self, mono_ns: int) -> Note:
        if not self.stopped_ns:
            return ("info", None, f"commands arriving on {self.input_name}: forwarding to {self.output_name}")
        if self.stopped_by_refusal:  # refused and valid messages may alternate: not a line each
            return ("info", "resumed-after-refusal", "valid commands again after a refused one: forwarding")
        gap = (mono_ns - self.stopped_ns) * 1e-9
        return ("info", None, f"commands resumed {gap:.3f} s after the stop: forwarding")

    # --- the watchdog ----------------------------------------------------------------------------
    def age_ns(self, wall_ns: int, mono_ns: int) -> int:
        """Age of the last forwarded command: by its source timestamp and by its arrival, the older."""
        arrival = mono_ns - self.last_arrival_ns
        return max(wall_ns - self.last_src_ns, arrival) if self.last_src_ns else arrival

    def check(self, wall_ns: int, mono_ns: int) -> Verdict:
        """The watchdog's check: a zero when the stream stopped, or one still due."""
        if self.forwarding:
            age = self.age_ns(wall_ns, mono_ns)
            if age <= self.timeout_ns:
                return Verdict(False)
            moving = self.moving
            self._halt(mono_ns, by_refusal=False)
            if moving:
                return Verdict(False, zero=True, notes=[
                    ("warn", None, f"commands stopped for {age * 1e-9:.3f} s: arm stopped")])
            return Verdict(False, zero=True, notes=[
                ("info", None, f"commands stopped for {age * 1e-9:.3f} s after a zero command")])
        if self.zeros_left > 0:
            self.zeros_left -= 1
            return Verdict(False, zero=True)
        return Verdict(False)

    def _halt(self, mono_ns: int, *, by_refusal: bool) -> None:
        """Zero now (the caller sends it) and `zero_repeats` - 1 more, one per check; a stop if the
        arm was moving."""
        if self.moving:
            self.stops += 1
        self.forwarding = self.moving = False
        self.stopped_ns, self.stopped_by_refusal = mono_ns, by_refusal
        self.zeros_left = self.zero_repeats - 1

    def status(self, wall_ns: int, mono_ns: int) -> tuple[StatusCode, str, dict[str, object]]:
        """(code, reason, values) of ~/status now."""
        age = self.age_ns(wall_ns, mono_ns) * 1e-9 if self.last_arrival_ns else None
        values: dict[str, object] = {"command_age": "none" if age is None else f"{age:.3f}",
                                     "stops": self.stops, "refused": self.refused}
        refusal = self.refusal
        if self.forwarding:
            return StatusCode.OK, f"forwarding {self.input_name} -> {self.output_name}", values
        if refusal is not None and mono_ns - refusal[1] <= self.timeout_ns:
            return refusal[0].code, f"refused: {refusal[0].reason}", values
        if age is None:
            return StatusCode.COMMAND_TIMEOUT, f"waiting for commands on {self.input_name}", values
        why = f"no valid command for {age:.3f} s (timeout {self.timeout_ns * 1e-9:g} s): arm stopped"
        return StatusCode.COMMAND_TIMEOUT, why, values

    # --- exit ------------------------------------------------------------------------------------
    def exit(self) -> bool:
        """The guard's way out: no more forwarding; whether the arm was moving (to stop with zeros)."""
        moving = self.forwarding and self.moving
        self.forwarding = self.moving = False
        return moving
