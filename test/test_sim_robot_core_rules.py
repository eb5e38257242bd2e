"""sim_robot's rules without ROS (sim/robot_core.py): what is held, what is refused, when the arm halts,
what the status says. Times are given in ns, as the node passes them."""

from __future__ import annotations

import numpy as np
import pytest

from actionmap_teleop.sim.panda_sim import PandaSim
from actionmap_teleop.sim.robot_core import SimRobotCore, step_warnings
from actionmap_teleop.status_codes import StatusCode

MS = 1_000_000
T0 = 1_800_000_000 * 10**9  # a wall clock time (ns)
GO = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def sim() -> PandaSim:
    return PandaSim()


def core(sim: PandaSim, **kw) -> SimRobotCore:
    sim.reset()
    args = dict(dt=0.01, command_timeout=0.2, arbitration_timeout=0.5, lockstep=False)
    return SimRobotCore(sim, **{**args, **kw})


def test_a_fresh_command_moves_the_arm_and_a_silent_one_halts_it(sim) -> None:
    c = core(sim)
    q0 = sim.q
    assert c.take(GO, b"a", T0, now_ns=0, mono_ns=0, wall_ns=T0 + 1 * MS).admitted
    tick = c.tick(5 * MS, T0 + 5 * MS)
    assert tick.fresh and not tick.timed_out
    np.testing.assert_allclose(sim.q[0] - q0[0], 0.1 * 0.01)
    assert c.status(tick.result, tick.fresh, tick.invalid, None).code == StatusCode.OK
    late = c.tick(300 * MS, T0 + 300 * MS)  # 0.3 s after it arrived: past the 0.2 s timeout
    assert late.timed_out and not late.fresh and c.command is None
    assert not c.tick(310 * MS, T0 + 310 * MS).timed_out  # dropped once, said once
    line = c.status(late.result, late.fresh, late.invalid, None)
    assert line.code == StatusCode.COMMAND_TIMEOUT and "0.2 s" in line.reason
    np.testing.assert_array_equal(late.result.qdot, np.zeros(7))


def test_a_command_old_by_its_source_stamp_is_dropped_but_not_in_lockstep(sim) -> None:
    c = core(sim)
    c.take(GO, b"a", T0, now_ns=0, mono_ns=0, wall_ns=T0)
    intake = c.take(GO, b"a", T0, now_ns=0, mono_ns=MS, wall_ns=T0 + 250 * MS)
    assert intake.admitted and intake.late_s == pytest.approx(0.25) and c.command is None
    step = core(sim, lockstep=True)
    assert step.take(GO, b"a", T0, now_ns=0, mono_ns=0, wall_ns=T0 + 10**9).late_s is None
    assert step.tick(10**12, T0 + 10**12).fresh  # lockstep: the command just taken, however old


def test_an_invalid_command_halts_at_once_and_says_why(sim) -> None:
    c = core(sim)
    c.take(GO, b"a", T0, now_ns=0, mono_ns=0, wall_ns=T0)
    intake = c.take([float("nan")] * 7, b"a", T0, now_ns=MS, mono_ns=MS, wall_ns=T0 + MS)
    assert intake.invalid is not None and intake.invalid.code == StatusCode.NONFINITE_INPUT
    tick = c.tick(2 * MS, T0 + 2 * MS)
    assert not tick.fresh and tick.invalid == intake.invalid
    line = c.status(tick.result, tick.fresh, tick.invalid, None)
    assert line.code == StatusCode.NONFINITE_INPUT and line.reason.startswith("rejected command: ")
    short = c.take([0.0] * 3, b"a", T0, now_ns=MS, mono_ns=MS, wall_ns=T0)
    assert short.invalid is not None and short.invalid.code == StatusCode.INVALID_INPUT


def test_nothing_sent_before_a_reset_moves_the_arm_after_it(sim) -> None:
    c = core(sim)
    c.take(GO, b"a", T0, now_ns=0, mono_ns=0, wall_ns=T0)
    c.reset(T0 + 10 * MS)
    assert c.command is None
    assert not c.take(GO, b"a", T0 + 5 * MS, now_ns=MS, mono_ns=MS, wall_ns=T0 + 11 * MS).admitted
    assert c.take(GO, b"a", T0 + 12 * MS, now_ns=MS, mono_ns=MS, wall_ns=T0 + 13 * MS).admitted


def test_a_second_commander_is_refused_while_the_first_speaks(sim) -> None:
    c = core(sim)
    assert c.take(GO, b"first", T0, now_ns=0, mono_ns=0, wall_ns=T0).admitted
    assert not c.take(GO, b"second", T0, now_ns=0, mono_ns=100 * MS, wall_ns=T0).admitted
    assert c.arbiter.ignored(200 * MS) == (b"second",)
    tick = c.tick(MS, T0 + MS)
    line = c.status(tick.result, tick.fresh, tick.invalid, ("/first", "/second"))
    assert line.code == StatusCode.CONFLICTING_COMMANDERS and line.halted is False
    assert line.values == {"commander": "/first", "ignored": "/second"}
    assert c.take(GO, b"second", T0, now_ns=0, mono_ns=700 * MS, wall_ns=T0).admitted  # first silent 0.7 s


def test_the_cup_state_is_due_every_kth_tick(sim) -> None:
    c = core(sim, cup_every=5)
    assert [c.tick(k * MS, T0).cup_due for k in range(10)] == [False] * 4 + [True] + [False] * 4 + [True]


def test_limits_and_scaling_are_reported_with_their_codes(sim) -> None:
    c = core(sim)
    c.take([100.0] + [0.0] * 6, b"a", T0, now_ns=0, mono_ns=0, wall_ns=T0)  # far over joint 1's limit
    tick = c.tick(MS, T0 + MS)
    line = c.status(tick.result, tick.fresh, tick.invalid, None)
    assert line.code == StatusCode.VELOCITY_SCALED and float(line.values["scale"]) < 1.0
    assert [key for _, key, _ in step_warnings(tick.result)] == ["velocity-scaled"]


def test_dynamic_mode_reports_the_tracking_error(sim) -> None:
    c = core(PandaSim(dynamics=True))
    c.take(GO, b"a", T0, now_ns=0, mono_ns=0, wall_ns=T0)
    tick = c.tick(MS, T0 + MS)
    line = c.status(tick.result, tick.fresh, tick.invalid, None)
    assert c.tracking_error_max >= c.tracking_error > 0.0
    assert set(line.values) == {"tracking_error", "tracking_error_max"}
    c.reset(T0 + 2 * MS)
    assert c.tracking_error == c.tracking_error_max == 0.0
