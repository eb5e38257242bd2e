"""cmd_guard's rules without ROS (safety/command_guard.py): what is forwarded, what is refused with a
zero, when the stream counts as stopped and how many zeros follow. Times are given in ns."""

from __future__ import annotations

from actionmap_teleop.safety.command_guard import CommandGuard
from actionmap_teleop.status_codes import StatusCode

MS = 1_000_000
T0 = 1_800_000_000 * 10**9  # a wall clock time (ns)
GO = [0.1, 0.0, 0.0]


def guard(**kw) -> CommandGuard:
    return CommandGuard(**{"joint_count": 3, "timeout": 0.1, "zero_repeats": 3, "input_name": "/in",
                           "output_name": "/out", **kw})


def test_valid_commands_are_forwarded_and_the_first_is_announced() -> None:
    g = guard()
    first = g.on_command(GO, T0, T0 + MS, 0)
    assert first.forward and not first.zero
    assert first.notes == [("info", None, "commands arriving on /in: forwarding to /out")]
    assert g.on_command(GO, T0, T0 + MS, MS).notes == []
    assert g.status(T0 + MS, MS)[0] == StatusCode.OK


def test_bad_commands_are_refused_with_a_zero_and_counted() -> None:
    g = guard()
    cases = [([0.0, 0.0], T0, StatusCode.INVALID_INPUT),
             ([float("inf"), 0.0, 0.0], T0, StatusCode.NONFINITE_INPUT),
             (GO, T0 - 200 * MS, StatusCode.STALE_INPUT), (GO, T0 + 200 * MS, StatusCode.STALE_INPUT)]
    for data, sent, code in cases:
        verdict = g.on_command(data, sent, T0, 0)
        assert not verdict.forward and verdict.zero, data
        level, key, text = verdict.notes[0]
        assert level == "warn" and key == f"refused-{code.name}" and "sent zero instead" in text
        assert g.status(T0, 0)[0] == code
    assert g.refused == 4 and g.stops == 0
    assert "in the future" in g.problem(GO, T0 + 200 * MS, T0).reason


def test_a_refusal_while_moving_stops_the_arm() -> None:
    g = guard()
    g.on_command(GO, T0, T0, 0)
    verdict = g.on_command([float("nan")] * 3, T0, T0, MS)
    assert verdict.zero and "arm stopped" in verdict.notes[0][2] and g.stops == 1
    resumed = g.on_command(GO, T0, T0, 2 * MS)
    assert resumed.forward and resumed.notes[0][1] == "resumed-after-refusal"


def test_a_silent_stream_gets_zero_repeats_zeros_then_silence() -> None:
    g = guard()
    g.on_command(GO, T0, T0, 1)  # (monotonic 0 would read as "no command yet")
    assert not g.check(T0 + 50 * MS, 50 * MS).zero  # within the timeout
    stop = g.check(T0 + 150 * MS, 150 * MS)
    assert stop.zero and stop.notes == [("warn", None, "commands stopped for 0.150 s: arm stopped")]
    zeros = [g.check(T0 + k * MS, k * MS).zero for k in range(160, 220, 10)]
    assert zeros == [True, True, False, False, False, False] and g.stops == 1
    code, reason, values = g.status(T0 + 220 * MS, 220 * MS)
    assert code == StatusCode.COMMAND_TIMEOUT and "arm stopped" in reason and values["stops"] == 1
    again = g.on_command(GO, T0 + 300 * MS, T0 + 300 * MS, 300 * MS)
    assert again.notes == [("info", None, "commands resumed 0.150 s after the stop: forwarding")]


def test_a_stream_that_ended_at_zero_is_no_stop() -> None:
    g = guard(zero_repeats=1)
    g.on_command([0.0, 0.0, 0.0], T0, T0, 0)
    verdict = g.check(T0 + 150 * MS, 150 * MS)
    assert verdict.zero and verdict.notes[0][0] == "info" and "after a zero command" in verdict.notes[0][2]
    assert not g.check(T0 + 160 * MS, 160 * MS).zero and g.stops == 0


def test_the_age_is_the_older_of_source_stamp_and_arrival() -> None:
    g = guard()
    g.on_command(GO, T0, T0 + 50 * MS, 0)  # 50 ms old on arrival
    assert g.age_ns(T0 + 60 * MS, 10 * MS) == 60 * MS
    assert guard().status(T0, 0)[1] == "waiting for commands on /in"


def test_exit_says_whether_the_arm_was_moving() -> None:
    g = guard()
    g.on_command(GO, T0, T0, 0)
    assert g.exit() and not g.forwarding and not g.exit()
