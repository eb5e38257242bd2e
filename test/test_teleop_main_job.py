"""The one-process `teleop` graph (the README's main job): the bundled recording does the cup task.

`make demo` is `teleop --map scn --plot ...`: the bundled recording (a lockstep run of the
simulated user, scripts/record_demo_joy_bag.py) replayed open loop in lockstep through the
graph with the gripper button and the task monitor. It picks, pours and drops the cup in the
bin, without a joint-limit stall or a table contact on the way (the motion nodes' status
codes on /diagnostics, and their logs), on this machine however loaded.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from actionmap_teleop.cli.teleop import format_summary, main, parse_args, run


def test_the_main_job_does_the_task(tmp_path: Path, capfd) -> None:
    plot = tmp_path / "path.png"
    summary = run(parse_args(["--map", "scn", "--plot", str(plot)]))
    logs = capfd.readouterr().err
    outcome = summary["outcome"]
    assert outcome is not None, "no outcome from the task monitor"
    assert outcome["outcome"] == "full", outcome
    assert all(outcome["subtasks"].values()) and outcome["reason"] == "cup_in_bin", outcome
    assert outcome["times"]["picked"] < outcome["times"]["poured"] < outcome["times"]["in_bin"]
    # No joint-limit stall, no refused (table) contact: neither the mapper nor the sim held those codes.
    assert summary["safety"]["JOINT_LIMIT"][1] == 0, summary["status"]
    assert summary["safety"]["COLLISION_REFUSED"][1] == 0, summary["status"]
    for bad in ("collision", "scaled by 0.000", "position limit"):
        assert bad not in logs, logs[-3000:]
    assert summary["distance_m"] > 0.5
    assert plot.stat().st_size > 10_000
    text = format_summary(summary)
    assert "task: full success (" in text and "s of sim time" in text
    assert "picked: yes at" in text and "in bin: yes at" in text
    assert 5.0 < summary["sim_times"]["picked"] < summary["sim_times"]["in_bin"] <= summary["sim_s"] < 60.0
    assert "joint limit: 0.0 s (0x); collisions refused: 0.0 s (0x)" in text
    assert "hand travelled" in text and "final hand position" in text


def test_mode_switching_drives_from_the_recording_too(tmp_path: Path) -> None:
    summary = run(parse_args(["--map", "mode_switching", "--duration", "6"]))
    assert summary["samples"] > 100
    assert summary["distance_m"] > 0.02, "the bundled recording did not move the hand"
    assert summary["modes"][:1] == ["xy"]
    assert summary["outcome"] is not None  # the trial was ended and scored at the time limit


@pytest.mark.parametrize("interface", ["mode_switching", "scn"])
def test_the_simulated_user_drives_live(capsys, interface: str) -> None:
    assert main(["--map", interface, "--user", "sim", "--seed", "3", "--duration", "6"]) == 0
    out = capsys.readouterr().out
    assert f"interface: {interface}, driven by the simulated user (seed 3)" in out
    assert "task: " in out and "picked: " in out and "in bin: " in out
    assert "joint limit: " in out
    hand = float(out.split("hand travelled: ")[1].split(" m")[0])
    assert hand > 0.02, out


def test_unknown_model_is_a_clear_error(tmp_path: Path) -> None:
    assert main(["--model", str(tmp_path / "nope.pt"), "--duration", "1"]) == 1


def test_sim_user_takes_no_bag() -> None:
    with pytest.raises(SystemExit):
        parse_args(["--user", "sim", "--bag", "x"])
