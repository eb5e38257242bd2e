"""One scripted participant through `study` on the live graph: bags, outcomes, questionnaires, blinding."""

from __future__ import annotations

import csv
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from ros_graph import next_domain_id

from actionmap_teleop.cli.study import main
from actionmap_teleop.resources import model_file
from actionmap_teleop.ros.bag import bag_topics, iter_messages

torch.set_num_threads(1)

ANSWERS = """
questionnaires:
  mode switching:
    tlx: {mental: 40, physical: 30, temporal: 25, performance: 20, effort: 35, frustration: 15}
    likert: {intuitive: 5, precise: 4, smooth: 6, undo: 5, control: 5}
  A:
    tlx: {mental: 60, physical: 50, temporal: 45, performance: 40, effort: 55, frustration: 35}
    likert: {intuitive: 3, precise: 2, smooth: 4, undo: 3, control: 7}
resets: {2: [0.3]}   # right at the start: the study and the monitor both count it
"""


def _allow_list(tmp_path: Path) -> Path:
    """Digests of the bundled maps (harmless where models/MANIFEST.json already trusts them)."""
    path = tmp_path / "allow.txt"
    lines = [f"{hashlib.sha256(model_file(f'{m}.pt').read_bytes()).hexdigest()}  {m}.pt" for m in ("scn",)]
    path.write_text("\n".join(lines) + "\n")
    return path


def _hand_travel(bag: Path) -> float:
    p = np.array(
        [
            [m.msg.pose.position.x, m.msg.pose.position.y, m.msg.pose.position.z]
            for m in iter_messages(bag, ["/hand_pose"])
        ]
    )
    return float(np.linalg.norm(p[-1] - p[0])) if len(p) > 1 else 0.0


def test_one_participant_end_to_end(tmp_path: Path, capfd) -> None:
    answers = tmp_path / "answers.yaml"
    answers.write_text(ANSWERS)
    study = tmp_path / "study"
    argv = [
        "--participant",
        "3",
        "--study-dir",
        str(study),
        "--maps",
        "scn",
        "--training-trials",
        "1",
        "--testing-trials",
        "1",
        "--trial-seconds",
        "1.5",
        "--joy",
        "script",
        "--participant-input",
        str(answers),
        "--domain-id",
        str(next_domain_id()),
        "--allow-list",
        str(_allow_list(tmp_path)),
    ]
    assert main(argv) == 0
    out, err = capfd.readouterr()
    folder = study / "participant_03"

    schedule = json.loads((folder / "schedule.json").read_text())
    assert schedule["order"] == ["mode_switching", "scn"] and schedule["blind"] == {"A": "scn"}
    # Single-blind: the participant's terminal names the label only, even in the nodes' logs.
    assert "interface A, trial 2/2 (testing)" in out and "mode switching" in out
    assert "scn" not in (out + err).lower().replace(str(tmp_path).lower(), "")
    # The screen names the grasp button (config/gripper_button.yaml) and the README's words.
    assert "joystick button 0 (the trigger) closes the gripper" in out and "green bin" in out
    assert "green box" not in out
    assert "mode switching | trial 1/2 (training) | 00:00 left | mode: XY translation" in out
    assert ("To switch modes: joystick button 1 (the thumb button) goes to the next mode, button 2 "
            "(the top button labelled 3) to the previous one") in out  # config/mode_switch.yaml's
    assert "interface A | trial 1/2 (training) | 00:00 left | resets 0" in out  # no mode for a map
    assert out.count("time's up") == 4 and out.count("outcome: ") == 4
    assert out.count("control loop: ") == 4  # the sim's late cycles, after each trial
    assert "--no-view or a smaller --view-size" not in out  # a remedy for a view this session has not
    assert "[WARN]" not in out + err and "[ERROR]" not in out + err  # ROS logs go to ros.log
    assert (folder / "ros.log").exists()

    with (folder / "outcomes.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [(r["trial"], r["interface"], r["label"], r["phase"]) for r in rows] == [
        ("1", "mode_switching", "mode switching", "training"),
        ("2", "mode_switching", "mode switching", "testing"),
        ("3", "scn", "A", "training"),
        ("4", "scn", "A", "testing"),
    ]
    assert [r["study_resets"] for r in rows] == ["0", "1", "0", "0"]
    for r, trial in zip(rows, ("01_mode_switching", "02_mode_switching", "03_A", "04_A"), strict=True):
        bag = folder / "trials" / trial / "bag"
        assert r["bag"] == f"trials/{trial}/bag" and float(r["elapsed_s"]) == pytest.approx(1.5, abs=0.1)
        topics = bag_topics(bag)
        assert {"/joy", "/joint_states", "/hand_pose", "/forward_velocity_controller/commands",
                "/cup_state", "/cup_pose", "/run_info"} <= set(topics), topics
        if r["interface"] == "mode_switching":
            assert "/mode_switch/mode" in topics
        else:
            assert "/action" in topics
        assert _hand_travel(bag) > 0.002, f"{trial}: the scripted stick did not move the hand"
        record = json.loads((folder / "trials" / trial / "trial.json").read_text())
        assert {"/task/events", "/task/outcome"} <= set(topics)
        assert r["outcome"] in ("full", "partial", "failure") and r["missing_keys"] == ""
        assert record["outcome"]["outcome"] == r["outcome"]
        assert record["events"][0]["event"] == "trial_started"
        assert {e["trial"] for e in record["events"]} == {int(r["trial"])}  # the study's number
        assert record["outcome"]["trial"] == int(r["trial"])
        assert r["resets"] == r["study_resets"], "the study and the monitor count resets alike"
        loop = record["control_loop"]  # the sim's 100 Hz cycles during the 1.5 s trial, from its status
        assert 50 <= loop["cycles"] <= 200 and 0 <= loop["late_cycles"] <= loop["cycles"], loop
    assert rows[1]["resets"] == "1", "the monitor did not count the participant's reset at 0.3 s"

    with (folder / "questionnaire.csv").open() as f:
        q = list(csv.DictReader(f))
    assert [(r["label"], r["interface"]) for r in q] == [("mode switching", "mode_switching"), ("A", "scn")]
    assert (q[1]["tlx_mental"], q[1]["likert_control"], q[0]["tlx_raw"]) == ("60", "7", "27.50")

    # The same participant again is refused rather than overwritten.
    assert main(argv) == 1
    assert "use --resume" in capfd.readouterr().err
