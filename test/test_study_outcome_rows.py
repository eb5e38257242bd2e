"""The task monitor's outcome as an outcomes.csv row: missing or malformed keys stay empty and are named."""

from __future__ import annotations

from pathlib import Path

from actionmap_teleop.study.layout import (
    OUTCOME_FIELDS,
    append_outcome,
    outcome_row,
    participant_dir,
    participants,
    read_outcomes,
)
from actionmap_teleop.study.protocol import TESTING, Trial

TRIAL = Trial(7, "scl", "B", 3, TESTING, 3, 180.0)


def _row(outcome):
    return outcome_row(
        4, TRIAL, outcome, elapsed_s=179.96, ended_by="time", study_resets=1, bag="trials/07_B/bag"
    )


def test_complete_outcome() -> None:
    row = _row(
        {
            "outcome": "full",
            "subtasks": {"picked": True, "poured": True, "in_bin": True},
            "pour_fraction": 0.875,
            "resets": 2,
            "mode_switches": 0,
            "duration": 95.5,
            "extra": "kept out",
        }
    )
    assert row["outcome"] == "full" and (row["picked"], row["poured"], row["in_bin"]) == ("1", "1", "1")
    assert (row["pour_fraction"], row["resets"], row["duration"]) == ("0.875", "2", "95.5")
    assert row["missing_keys"] == "" and row["label"] == "B" and row["interface"] == "scl"
    assert row["elapsed_s"] == "179.96" and row["study_resets"] == "1" and set(row) == set(OUTCOME_FIELDS)


def test_missing_and_malformed_keys_are_named_not_guessed() -> None:
    row = _row(
        {
            "outcome": "partial",
            "subtasks": {"picked": True, "poured": "yes"},
            "pour_fraction": float("nan"),
            "resets": 0,
        }
    )
    assert row["outcome"] == "partial" and row["picked"] == "1"
    assert row["poured"] == row["in_bin"] == row["pour_fraction"] == row["mode_switches"] == ""
    assert row["resets"] == "0"
    assert row["missing_keys"].split() == ["poured", "in_bin", "pour_fraction", "mode_switches", "duration"]
    assert _row({"outcome": "great", "subtasks": []})["outcome"] == "missing"
    none = _row(None)
    assert none["outcome"] == "missing" and "picked" in none["missing_keys"].split()


def test_csv_and_folder_layout(tmp_path: Path) -> None:
    folder = participant_dir(tmp_path, 4)
    assert folder.root.name == "participant_04"
    assert folder.bag(TRIAL) == folder.root / "trials" / "07_B" / "bag"  # named by the blind label
    folder.root.mkdir()
    (folder.root / "schedule.json").write_text("{}")
    (tmp_path / "participant_x").mkdir()
    (tmp_path / "notes.txt").write_text("")
    append_outcome(folder.outcomes, _row(None))
    append_outcome(folder.outcomes, _row({"outcome": "failure", "subtasks": {"picked": False}}))
    rows = read_outcomes(folder.outcomes)
    assert [r["outcome"] for r in rows] == ["missing", "failure"] and rows[1]["picked"] == "0"
    assert [pid for pid, _ in participants(tmp_path)] == [4]
