"""The study folder and the per-trial outcome records.

    study_dir/
      participant_01/
        schedule.json          # order, blind labels -> true interfaces, every trial
        trials/03_B/bag/       # rosbag2 (sqlite3) of the trial: /joy, /joint_states, /task/*...
        trials/03_B/trial.json     # the trial, its outcome as received, timings
        trials/03_B/bag.noinput1/  # set aside: a run without input (also .interrupted<k>, .redone<k>)
        outcomes.csv           # one row per trial
        questionnaire.csv      # one row per interface (questionnaire.py)

The task monitor's outcome message (JSON) may lack keys (an older monitor, a trial it
could not score): missing values are written as empty cells and named in the
`missing_keys` column, never guessed; an absent outcome is outcome = "missing". Trial
folders are named by the blind label (the participant may see them); the key is in
schedule.json only. A run of a trial without input
(the stick never left the dead zone, or the joystick went silent) is a row with outcome
"no_input": not scored (`analyze` skips it), and the trial is run again. `ended_by` says
who ended a trial: time, task (the cup is in the bin), experimenter, or why it had no input.
"""

from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from actionmap_teleop.study.protocol import Trial

OUTCOMES = ("full", "partial", "failure")
MISSING = "missing"  # outcome when the monitor sent none
NO_INPUT = "no_input"  # outcome of a run without joystick input: not scored, run again
SUBTASKS = ("picked", "poured", "in_bin")
OUTCOME_NUMBERS = ("pour_fraction", "resets", "mode_switches", "duration")

OUTCOME_FIELDS = (
    "participant",
    "trial",
    "block",
    "label",
    "interface",
    "phase",
    "index_in_block",
    "planned_s",
    "elapsed_s",
    "ended_by",
    "outcome",
    *SUBTASKS,
    *OUTCOME_NUMBERS,
    "study_resets",
    "missing_keys",
    "bag",
)

_PARTICIPANT_DIR = re.compile(r"^participant_(\d+)$")


@dataclass(frozen=True)
class ParticipantDir:
    root: Path

    @property
    def schedule(self) -> Path:
        return self.root / "schedule.json"

    @property
    def outcomes(self) -> Path:
        return self.root / "outcomes.csv"

    @property
    def questionnaire(self) -> Path:
        return self.root / "questionnaire.csv"

    def clip(self, label: str) -> Path:
        """The clip shown before the interface with this blind label (`study --clips`)."""
        return self.root / "clips" / f"{label}.mp4"

    def trial_dir(self, trial: Trial) -> Path:
        return self.root / "trials" / trial.folder_name

    def bag(self, trial: Trial) -> Path:
        return self.trial_dir(trial) / "bag"


def participant_dir(study_dir: str | Path, participant: int) -> ParticipantDir:
    return ParticipantDir(Path(study_dir) / f"participant_{participant:02d}")


def participants(study_dir: str | Path) -> list[tuple[int, ParticipantDir]]:
    """(id, folder) of every participant_<id> folder, by id."""
    root = Path(study_dir)
    if not root.is_dir():
        raise FileNotFoundError(f"no study folder {root}")
    found = []
    for child in root.iterdir():
        m = _PARTICIPANT_DIR.match(child.name)
        if m and child.is_dir():
            found.append((int(m.group(1)), ParticipantDir(child)))
    return sorted(found, key=lambda item: item[0])


def _flag(value: Any) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    raise TypeError


def _number(value: Any) -> str:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise TypeError
    return f"{value:g}" if isinstance(value, int) else f"{value:.4g}"


def outcome_row(
    participant: int,
    trial: Trial,
    outcome: dict[str, Any] | None,
    *,
    elapsed_s: float,
    ended_by: str,
    study_resets: int,
    bag: str,
) -> dict[str, str]:
    """The outcomes.csv row of a trial; keys the outcome lacks (or has malformed) stay empty."""
    row = {
        "participant": str(participant),
        "trial": str(trial.number),
        "block": str(trial.block),
        "label": trial.label,
        "interface": trial.interface,
        "phase": trial.phase,
        "index_in_block": str(trial.index_in_block),
        "planned_s": f"{trial.duration_s:g}",
        "elapsed_s": f"{elapsed_s:.2f}",
        "ended_by": ended_by,
        "study_resets": str(study_resets),
        "bag": bag,
    }
    missing: list[str] = []
    if outcome is None:
        row["outcome"] = MISSING
        missing = ["outcome", *SUBTASKS, *OUTCOME_NUMBERS]
    else:
        value = outcome.get("outcome")
        row["outcome"] = value if value in OUTCOMES else MISSING
        if value not in OUTCOMES:
            missing.append("outcome")
        subtasks = outcome.get("subtasks") if isinstance(outcome.get("subtasks"), dict) else {}
        for key, source, fmt in [(k, subtasks, _flag) for k in SUBTASKS] + [
            (k, outcome, _number) for k in OUTCOME_NUMBERS
        ]:
            try:
                row[key] = fmt(source[key])
            except (KeyError, TypeError):
                missing.append(key)
    for key in OUTCOME_FIELDS:
        row.setdefault(key, "")
    row["missing_keys"] = " ".join(missing)
    return row


def append_outcome(path: str | Path, row: dict[str, str]) -> None:
    path = Path(path)
    new = not path.exists() or path.stat().st_size == 0
    with path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=OUTCOME_FIELDS)
        if new:
            writer.writeheader()
        writer.writerow({k: row.get(k, "") for k in OUTCOME_FIELDS})


def read_outcomes(path: str | Path) -> list[dict[str, str]]:
    path = Path(path)
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [
            c
            for c in ("participant", "trial", "interface", "phase", "outcome", *SUBTASKS)
            if c not in (reader.fieldnames or [])
        ]
        if missing:
            raise ValueError(f"{path}: missing column(s) {missing}")
        return list(reader)


def write_trial_record(path: str | Path, record: dict[str, Any]) -> None:
    Path(path).write_text(json.dumps(record, indent=2, default=str) + "\n")
