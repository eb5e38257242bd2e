"""What `sim_robot` decides, without ROS: which command the arm executes, when it halts, what it reports.

nodes/sim_robot.py is the ROS shell (parameters, topics, the reset service, timers, logs);
its docstring has the rules. `SimRobotCore` holds the command and judges each one as it comes
in: refused while another commander holds the arm (safety.arbiter) or when sent before the
last reset (by its DDS source timestamp), dropped when older than the command timeout by that
stamp (not in lockstep: there the sim waited for it), rejected when not a valid command
(PandaSim.validate). Each tick steps the sim at the held command while it is fresh (younger
than the timeout by arrival and by source stamp; in lockstep, the one just taken) and at zero
otherwise, keeps dynamic mode's tracking error, and says whether the cup's state is due.
`status` is a tick's status code and reason; `step_warnings` its log lines.

Times are ints in ns, passed in: `now_ns` the node clock, `mono_ns` the monotonic clock,
`wall_ns` the wall clock (the one DDS source timestamps are on). Not thread-safe: the node
calls it under its lock.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from actionmap_teleop.safety.arbiter import CommandArbiter
from actionmap_teleop.safety.limits import scale_text
from actionmap_teleop.sim.panda_sim import PandaSim
from actionmap_teleop.sim.step_result import StepResult
from actionmap_teleop.status_codes import Problem, StatusCode


@dataclass(frozen=True)
class Intake:
    """What became of one command message."""

    admitted: bool  # False: another commander holds the arm, or it was sent before a reset
    late_s: float | None = None  # dropped: this old (s) by its source timestamp
    invalid: Problem | None = None  # rejected: why


@dataclass(frozen=True)
class Tick:
    """One step of the sim and what the node reports of it."""

    result: StepResult
    fresh: bool  # stepped at the held command (else at zero)
    invalid: Problem | None  # why the last command was rejected, until a valid one comes
    timed_out: bool  # the held command went stale at this tick and was dropped
    cup_due: bool  # the cup's state is to be published with this tick's state


@dataclass(frozen=True)
class StatusLine:
    """A status to publish: code, reason, the halted flag (None: the code's) and values."""

    code: StatusCode
    reason: str
    halted: bool | None = None
    values: dict[str, str] = field(default_factory=dict)


class SimRobotCore:
    """The held command, its judging and the stepping of `sim` at dt (module docstring)."""

    def __init__(self, sim: PandaSim, *, dt: float, command_timeout: float, arbitration_timeout: float,
                 lockstep: bool, cup_every: int = 1) -> None:
        self.sim, self.dt, self.lockstep = sim, dt, lockstep
        self.command_timeout = command_timeout  # s, for the status and log lines
        self.timeout_ns = int(command_timeout * 1e9)
        self.arbiter = CommandArbiter(int(arbitration_timeout * 1e9))
        self.cup_every = max(1, cup_every)  # ticks per cup state
        self.ticks = 0
        self.command: np.ndarray | None = None
        self.command_ns = 0  # node-clock time the held command arrived
        self.command_src_ns = 0  # its DDS source timestamp (wall clock of the sender), 0: unknown
        self.reset_wall_ns = 0  # commands sent (DDS source time) before this are discarded
        self.invalid: Problem | None = None  # why the last command was rejected, until a valid one
        self.tracking_error = 0.0  # dynamic mode: of the latest tick (rad/s)
        self.tracking_error_max = 0.0  # the largest since start-up or the last reset

    # --- commands in -----------------------------------------------------------------------------
    def take(self, data: Sequence[float], gid: bytes | None, sent_ns: int, *, now_ns: int, mono_ns: int,
             wall_ns: int) -> Intake:
        """Hold a valid, fresh command (or drop the held one). `gid`: its publisher's (None: unknown);
        `sent_ns`: its DDS source timestamp (0: unknown)."""
        qdot, invalid = self.sim.validate(data)
        if not self.arbiter.admit(gid, mono_ns):
            return Intake(False)
        if sent_ns and sent_ns < self.reset_wall_ns:
            return Intake(False)  # sent before a reset that has already been done
        age = (wall_ns - sent_ns) * 1e-9 if sent_ns else 0.0
        if age > self.timeout_ns * 1e-9 and not self.lockstep:  # lockstep: the sim waited for it
            self.command = None  # a late command is never executed, nor the one before it
            return Intake(True, late_s=age)
        if invalid:
            self.command, self.invalid = None, invalid  # halt now rather than keep the previous one
            return Intake(True, invalid=invalid)
        self.command, self.command_ns, self.command_src_ns = qdot, now_ns, sent_ns
        self.invalid = None
        return Intake(True)

    def set_gripper(self, closed: bool) -> None:
        self.sim.set_gripper(closed)

    def reset(self, wall_ns: int) -> StepResult:
        """Home pose; the held command and any sent before now are discarded."""
        self.command = None
        self.reset_wall_ns = wall_ns
        result = self.sim.reset()
        self.tracking_error = self.tracking_error_max = 0.0
        return result

    # --- stepping --------------------------------------------------------------------------------
    def fresh(self, now_ns: int, wall_ns: int) -> bool:
        """The held command is younger than the timeout by arrival (node clock) and by source stamp
        (in lockstep the command just taken: the step waits for it, however long it took)."""
        if self.lockstep or self.command is None:
            return self.command is not None
        if abs(now_ns - self.command_ns) > self.timeout_ns:
            return False
        return not self.command_src_ns or wall_ns - self.command_src_ns <= self.timeout_ns

    def tick(self, now_ns: int, wall_ns: int) -> Tick:
        """One step of dt: at the held command while it is fresh, else at zero."""
        fresh = self.fresh(now_ns, wall_ns)
        timed_out = self.command is not None and not fresh
        if timed_out:
            self.command = None
        result = self.sim.step(self.command if fresh else np.zeros(self.sim.n), self.dt)
        self.tracking_error = result.tracking_error
        self.tracking_error_max = max(self.tracking_error_max, result.tracking_error)
        self.ticks += 1
        return Tick(result, fresh, self.invalid, timed_out, self.ticks % self.cup_every == 0)

    # --- what is reported ------------------------------------------------------------------------
    def status(self, r: StepResult, fresh: bool, invalid: Problem | None,
               conflict: tuple[str, str] | None) -> StatusLine:
        """The status of a tick; `conflict`: (the commander's node, the ignored ones') while one is
        refused."""
        extra = ({"tracking_error": f"{self.tracking_error:.4f}",
                  "tracking_error_max": f"{self.tracking_error_max:.4f}"} if self.sim.dynamics else {})
        if r.collision_refused:
            return StatusLine(StatusCode.COLLISION_REFUSED, r.contact.describe(), False, extra)
        if r.joint_limit:
            return StatusLine(StatusCode.JOINT_LIMIT, "position limit at " + ", ".join(r.joint_limit), False,
                              extra)
        if conflict:
            owner, ignored = conflict
            return StatusLine(StatusCode.CONFLICTING_COMMANDERS,
                              f"ignoring commands from {ignored}: {owner} came first and keeps the arm",
                              not fresh, {"commander": owner, "ignored": ignored, **extra})
        if invalid:
            return StatusLine(invalid.code, f"rejected command: {invalid.reason}", None, extra)
        if not fresh:
            return StatusLine(StatusCode.COMMAND_TIMEOUT,
                              f"no command younger than {self.command_timeout:g} s: holding", None, extra)
        if r.velocity_scaled:
            return StatusLine(StatusCode.VELOCITY_SCALED, f"command scaled by {scale_text(r.velocity_scale)}",
                              None, {"scale": f"{r.velocity_scale:.4f}", **extra})
        return StatusLine(StatusCode.OK, "executing the command", None, extra)


def step_warnings(r: StepResult) -> list[tuple[str, str, str]]:
    """A step's log lines, each (level "warn" or "info", throttle key, text)."""
    lines = []
    if r.collision_refused:
        lines.append(("warn", "collision", f"collision: {r.contact.describe()}; holding the safe pose"))
    if r.gripper_contact is not None:
        lines.append(("warn", "fingers-blocked", f"fingers blocked: {r.gripper_contact.describe()}"))
    if r.joint_limit:
        lines.append(("warn", "joint-limit", "position limit reached at " + ", ".join(r.joint_limit)))
    if r.velocity_scaled:
        scale = scale_text(r.velocity_scale)
        lines.append(("info", "velocity-scaled", f"command scaled by {scale} to the limits"))
    return lines
