"""The robustness report: every attack the test suite makes, what should happen, what did.

    .venv/bin/python bench/robustness_report.py [--out docs/robustness.md] [--only WORD]

Each row of the table is one attack on the package (bad messages, stamps, floods, a frozen
or killed node, concurrent resets, bad model files, bad training data, nonsense parameters
and params files, two commanders, a full disk under the recorder) and is *run by the tests
that assert it*: the script runs their pytest node ids in this process (one pytest
session) and reads back what each test measured (the `observed` property it records with
pytest's `record_property`: stop times, memory, messages) and whether it passed. An attack
"held" when every test of its row passed; a row that did not hold says why (the first line
of the failure). So the report and the suite cannot disagree: the figures are those of the
assertions.

It prints the Markdown table and writes it, with a header naming the machine and the date,
to --out (default docs/robustness.md). About 3 minutes on a 2-core machine.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Attack:
    attack: str
    expected: str
    tests: tuple[str, ...]  # pytest node ids (a file, a test, or a test's parameter prefix)


ATTACKS = [
    Attack("Joy with a NaN/Inf axis", "joy_input publishes a zero action (never NaN), recovers at once; "
           "the mapper halts on a NaN action without publishing NaN",
           ("test/test_joy_input.py::test_non_finite_axis_gives_zero_action",
            "test/test_mapper_halts.py::test_nan_action_halts_without_publishing_nan")),
    Attack("Joy with too few axes", "zero action, still published (the mapper sees fresh zeros)",
           ("test/test_joy_input.py::test_too_few_axes_gives_zero_action",)),
    Attack("Random bad Joy / JointState (property-based: lengths, NaN/Inf/huge values, buttons, "
           "stamps, missing/extra/reordered joints)",
           "no exception escapes a callback, no NaN published, every command zero or within the limits, "
           "stale or broken input halts", ("test/test_fault_bad_input.py",)),
    Attack("Bad joint commands to sim_robot (NaN/Inf, wrong length)",
           "rejected, the arm stays where it is, halts at once (not on the last valid command)",
           ("test/test_sim_invalid_command.py",)),
    Attack("Stamps from another clock, far future, late", "treated as stale (STALE_INPUT, zero command), "
           "and stay stale", ("test/test_safety_clock_jump.py",)),
    Attack("Old commands (a burst queued during a pause, a held command)",
           "never executed: dropped by their source stamp", ("test/test_safety_command_age.py",)),
    Attack("Joy flood (10 000 messages/s for 3 s)", "RSS bounded, the latest input wins, no halt, "
           "control rate holds", ("test/test_fault_flood.py",)),
    Attack("Joy source frozen (SIGSTOP, 1.5 s) mid-motion",
           "arm stops within input_timeout + one period (210 ms, + slack), stays still, "
           "resumes only on fresh input after SIGCONT", ("test/test_fault_freeze_joy.py",)),
    Attack("Joy source killed (SIGKILL) mid-motion", "arm stops within input_timeout + one period; "
           "a restarted source moves it only with fresh input", ("test/test_fault_kill_joy.py",)),
    Attack("Mapper killed (SIGKILL) mid-motion", "sim stops by its command_timeout (200 ms + one period); "
           "a restarted mapper resumes", ("test/test_fault_kill_mapper.py",)),
    Attack("100 resets while commands stream at 250 Hz", "every reset succeeds and leaves the arm at home "
           "with zero velocity", ("test/test_fault_reset_under_load.py",)),
    Attack("Model file with the wrong output shape / not a model",
           "ModelFileError naming the problem; the mapper exits non-zero with the reason, no traceback",
           ("test/test_model_file_validation.py::test_wrong_output_shape",
            "test/test_mapper_bad_model.py::test_malformed_model_exits_nonzero_with_reason")),
    Attack("Model file with an untrusted digest (tampered)", "refused: the mapper does not load it",
           ("test/test_safety_model_check.py::test_tampered_file_is_refused",
            "test/test_safety_model_check.py::test_mapper_refuses_an_untrusted_model_and_loads_a_trusted_one")),
    Attack("Model file swapped (or symlink retargeted) after it was checked",
           "what is loaded is the bytes that were checked",
           ("test/test_model_file_swap.py::test_swap_after_the_read_does_not_change_what_was_loaded",
            "test/test_model_file_swap.py::test_retargeting_a_symlink_after_the_read_does_not_change_what_was_loaded")),
    Attack("Training data with NaN / inconsistent joints", "`train` exit 2 naming the trajectory, nothing "
           "written", ("test/test_train_bad_input.py::test_nan_and_inconsistent_joint_counts",)),
    Attack("Training data that overflow float32 (x 1e200)", "exit 2 with the reason (was: NaN losses, "
           "'interrupted', exit 130)", ("test/test_train_overflow.py",)),
    Attack("Training loss turns NaN (learning rate 1e30)", "exit 2 'training diverged', nothing written "
           "(130 only for Ctrl-C)", ("test/test_train_nan_loss.py",)),
    Attack("Training data without motion (constant, or below 1e-6 rad per stride)",
           "exit 2 'do not move' (was: a map written)", ("test/test_train_zero_motion.py",)),
    Attack("Zip bomb .npz (a few MB inflating past 1 GiB)", "exit 2 from the zip directory before reading, "
           "in seconds, RSS bounded (was: 14 GB RSS, minutes)", ("test/test_train_zip_bomb.py",)),
    Attack("`train` SIGKILLed while exporting", "no half-written file under a final name; the next run "
           "removes the .train-* temporaries; a live run's are kept", ("test/test_train_killed_export.py",)),
    Attack("Nonsense joy_input parameters (scale 1e9, max_action_norm 1e6)",
           "accepted with a WARN naming the parameter and the sane range, at start-up and on live changes",
           ("test/test_joy_input_odd_parameters.py",)),
    Attack("joy_input axis index beyond the joystick's axes (axes [0, 99])",
           "one WARN at the first Joy naming the index and the axis count; zero actions",
           ("test/test_joy_input_axis_beyond.py",)),
    Attack("Two nodes commanding the arm", "sim_robot WARNs naming both publishers' nodes, once per change",
           ("test/test_sim_two_commanders.py",)),
    # Issue 27, the second round.
    Attack("Joint training data in degrees, or joint 4 above its URDF limit",
           "`train` exit 2, one line naming the demo, the joint and the range (suggesting degrees when "
           "they fit); `--allow-out-of-limits` trains with a WARNING (was: exit 0, no word)",
           ("test/test_train_implausible_data.py::test_demos_in_degrees_are_refused_suggesting_radians",
            "test/test_train_implausible_data.py::test_joint_above_its_limit_is_refused_naming_demo_joint_and_range",
            "test/test_train_implausible_data.py::test_allow_out_of_limits_trains_and_warns")),
    Attack("Joint training data at an implausible sample period (ms given as s, 20x too fast, 90x too slow)",
           "`train` exit 2 naming the period, or the joint beyond its velocity limit",
           ("test/test_train_implausible_data.py::test_an_implausible_sample_period_is_refused",)),
    Attack("record_demo on a full disk (1 MB tmpfs) or in a read-only folder",
           "the demo ends with what was committed (it loads), ~/status ERROR with the reason, ~/stop "
           "success false with it, ~/start refused with the reason until there is room, then records; "
           "the writer thread lives (was: it died, later demos lost quietly)",
           ("test/test_record_demo_write_errors.py",)),
    Attack("Two commanders streaming on the command topic (a second commander beside the first, or a "
           "running mapper)", "the first keeps the arm (the second's commands are refused by publisher "
           "GID), CONFLICTING_COMMANDERS (WARN) naming the ignored node, once per change; the second "
           "takes over after arbitration_timeout (was: 97-131 of ~260 ticks jumped > 0.05 rad/s)",
           ("test/test_sim_conflicting_commanders.py",)),
    Attack("Allow-listed map with velocity_scale 9e27, or an SCN map not zero at rest",
           "refused at load (allow-listed or not), the mapper in one FATAL line; the check off loads "
           "with an ERROR line (was: loaded, full joint speed at a 1e-9 stick)",
           ("test/test_model_file_plausibility.py::test_huge_velocity_scale_refused_even_when_allow_listed",
            "test/test_model_file_plausibility.py::test_scn_not_zero_at_rest_refused",
            "test/test_model_file_plausibility.py::test_mapper_refuses_implausible_map_in_one_fatal_line",
            "test/test_model_file_plausibility.py::test_plausibility_off_loads_loudly")),
    Attack("Model file with code in `__setstate__`",
           "torch.jit.load runs only on files whose digest is trusted (an untrusted one is refused unread); "
           "with the check off the log says loading runs the file's code",
           ("test/test_safety_model_check.py::test_tampered_file_is_refused",
            "test/test_safety_model_check.py::test_mapper_refuses_an_untrusted_model_and_loads_a_trusted_one",
            "test/test_model_file_plausibility.py::test_check_off_says_loading_runs_the_files_code")),
    Attack("Garbage, binary or unreadable params file (`--ros-args --params-file F`)",
           "one FATAL line naming the file and the parser's reason, exit 1, no traceback (was: an "
           "RCLError traceback)", ("test/test_params_file_errors.py",)),
    Attack("`-p model:=` a 3 GB file, or a folder",
           "refused from its stat, unread (over model_max_bytes, 64 MB; 'is a directory')",
           ("test/test_model_file_plausibility.py::test_oversized_file_refused_unread",
            "test/test_model_file_plausibility.py::test_directory_refused_as_a_directory")),
]


class Collector:
    """pytest plugin: per node id, whether it passed, its `observed` property, its failure line."""

    def __init__(self) -> None:
        self.results: dict[str, dict] = {}

    def pytest_runtest_logreport(self, report) -> None:
        r = self.results.setdefault(report.nodeid,
                                    {"passed": True, "observed": [], "why": "", "seconds": 0.0})
        r["seconds"] += report.duration
        r["observed"] += [v for k, v in report.user_properties if k == "observed" and v not in r["observed"]]
        if report.failed or (report.when == "call" and report.skipped):
            r["passed"] = False
            text = str(report.longrepr) if report.longrepr else report.outcome
            lines = [line.strip() for line in text.splitlines() if line.strip().startswith("E ")]
            r["why"] = r["why"] or (lines[0][1:].strip() if lines else text.splitlines()[-1])[:200]


def matches(nodeid: str, test: str) -> bool:
    return nodeid == test or nodeid.startswith((test + "::", test + "["))


def row(attack: Attack, results: dict[str, dict]) -> tuple[str, str, str, str]:
    mine = {n: r for n, r in results.items() if any(matches(n, t) for t in attack.tests)}
    held = bool(mine) and all(r["passed"] for r in mine.values())
    observed = [o for r in mine.values() for o in r["observed"]]
    seconds = sum(r["seconds"] for r in mine.values())
    passed = sum(r["passed"] for r in mine.values())
    summary = f"{passed}/{len(mine)} tests passed ({seconds:.0f} s)"
    if not mine:
        text = "not run (no such test)"
    elif not held:
        why = next(r["why"] for r in mine.values() if not r["passed"])
        text = f"{summary}; FAILED: {why}"
    else:
        text = "; ".join(observed + [summary])
    return attack.attack, attack.expected, text, "held" if held else "**NOT HELD**"


def cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def table(rows: list[tuple[str, str, str, str]]) -> str:
    lines = ["| attack | expected | observed | held |", "| --- | --- | --- | --- |"]
    lines += ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "robustness.md")
    parser.add_argument("--only", default="", help="run only the attacks whose name contains this")
    args = parser.parse_args(argv)
    attacks = [a for a in ATTACKS if args.only.lower() in a.attack.lower()]
    os.chdir(ROOT)
    collector = Collector()
    t0 = time.monotonic()
    pytest.main(["-q", "-n", "0", "-p", "no:cacheprovider", "-o", "console_output_style=classic",
                 *[t for a in attacks for t in a.tests]], plugins=[collector])
    seconds = time.monotonic() - t0
    rows = [row(a, collector.results) for a in attacks]
    held = sum(r[3] == "held" for r in rows)
    text = table(rows)
    print("\n" + text)
    print(f"{held} of {len(rows)} attacks held ({seconds:.0f} s)")
    if not args.only:
        load = os.getloadavg()[0]
        args.out.write_text(
            "# Robustness report\n\n"
            "What the package does under attack: bad messages and stamps, floods, a frozen or killed\n"
            "node, concurrent resets, bad model files, bad training data, nonsense parameters and\n"
            "params files, two commanders, a full disk under the recorder. Each row is run by the\n"
            "tests that assert it (listed in "
            "`bench/robustness_report.py`, which generated this file: "
            "`.venv/bin/python bench/robustness_report.py`);\n"
            "*observed* holds the figures those tests measured on this run, *held* says every test of\n"
            "the row passed. Times are wall-clock on a shared machine, so they vary from run to run;\n"
            "the bounds the tests enforce are in *expected*. The tests give each graph a DDS domain of\n"
            "its own, but a ROS graph another run starts on the same machine in the same domain joins\n"
            "it (sim_robot then warns of a second commander, the last row's attack) and can fail the\n"
            "motion rows: generate it while no other ROS tests run.\n\n"
            f"Generated {datetime.date.today().isoformat()} on {platform.machine()}, {os.cpu_count()} cores "
            f"(load {load:.1f}), Python {platform.python_version()}, in {seconds:.0f} s: "
            f"**{held} of {len(rows)} attacks held.**\n\n" + text)
        print(f"wrote {args.out}")
    return 0 if held == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
