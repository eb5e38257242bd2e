"""A generated study folder (no people, no robot) for tests and for trying `analyze`.

Each interface gets a made-up "quality" in [0, 1]; trial outcomes, NASA-TLX and Likert
answers are drawn around it with participant-level noise, and testing trials do better
than training ones (learning). The folder has exactly the layout and files the `study`
command writes, minus the bags; it is data for exercising the analysis, not a result.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from actionmap_teleop.study.layout import append_outcome, outcome_row, participant_dir
from actionmap_teleop.study.protocol import TESTING, ProtocolConfig, Trial, make_schedule, save_schedule
from actionmap_teleop.study.questionnaire import LIKERT_KEYS, TLX_KEYS, append_response, make_response

DEFAULT_QUALITY = {"mode_switching": 0.45, "scn": 0.8, "scl": 0.65, "ae": 0.35}


def generate_study(
    study_dir: str | Path,
    n_participants: int = 12,
    *,
    config: ProtocolConfig | None = None,
    quality: dict[str, float] | None = None,
    seed: int = 0,
    missing_rate: float = 0.0,
) -> Path:
    """Write participant_01..n with schedule.json, outcomes.csv and questionnaire.csv.

    `missing_rate` of the trials get an outcome without `subtasks` (as from a monitor that
    could not score them), to exercise the missing-data path.
    """
    cfg = config or ProtocolConfig(seed=seed)
    q = {**DEFAULT_QUALITY, **(quality or {})}
    rng = np.random.default_rng(seed)
    root = Path(study_dir)
    root.mkdir(parents=True, exist_ok=True)
    for pid in range(1, n_participants + 1):
        folder = participant_dir(root, pid)
        if folder.root.exists():
            raise FileExistsError(f"{folder.root} exists; generate into an empty folder")
        folder.root.mkdir(parents=True)
        schedule = make_schedule(pid, cfg)
        save_schedule(schedule, folder.schedule)
        skill = rng.normal(0.0, 0.1)  # some participants are better at everything
        for trial in schedule.trials:
            append_outcome(folder.outcomes, _outcome(pid, trial, q, skill, rng, missing_rate))
        for block in schedule.blocks():
            append_response(folder.questionnaire, _response(pid, block[0], q, skill, rng))
    return root


def _outcome(pid: int, trial: Trial, q: dict[str, float], skill: float, rng: np.random.Generator,
             missing_rate: float) -> dict[str, str]:
    """A trial's outcomes.csv row, drawn around its interface's quality (testing does better)."""
    p = float(
        np.clip(
            q.get(trial.interface, 0.5) + skill + (0.1 if trial.phase == TESTING else -0.1),
            0.02,
            0.98,
        )
    )
    picked = bool(rng.random() < p)
    poured = picked and bool(rng.random() < p)
    in_bin = picked and bool(rng.random() < p)
    outcome = "full" if picked and poured and in_bin else "partial" if picked else "failure"
    doc: dict = {
        "outcome": outcome,
        "pour_fraction": round(float(poured) * rng.uniform(0.6, 1.0), 3),
        "resets": int(rng.poisson(1.5 * (1 - p))),
        "duration": trial.duration_s,
        "mode_switches": int(rng.poisson(12)) if trial.interface == "mode_switching" else 0,
    }
    if rng.random() >= missing_rate:
        doc["subtasks"] = {"picked": picked, "poured": poured, "in_bin": in_bin}
    return outcome_row(
        pid,
        trial,
        doc,
        elapsed_s=trial.duration_s,
        ended_by="time",
        study_resets=doc["resets"],
        bag="",
    )


def _response(pid: int, t: Trial, q: dict[str, float], skill: float, rng: np.random.Generator):
    """The questionnaire after the block that `t` opens: NASA-TLX and Likert around its quality."""
    quality_i = float(np.clip(q.get(t.interface, 0.5) + skill, 0.0, 1.0))
    tlx = {
        k: int(np.clip(round((75 - 50 * quality_i + rng.normal(0, 12)) / 5) * 5, 0, 100))
        for k in TLX_KEYS
    }
    likert = {
        k: int(np.clip(round(1.5 + 5 * quality_i + rng.normal(0, 0.9)), 1, 7)) for k in LIKERT_KEYS
    }
    return make_response(pid, t.block, t.label, t.interface, {"tlx": tlx, "likert": likert})
