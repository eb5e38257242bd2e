"""Success rates: one rate per participant and interface, then the mean and a t-interval over participants."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest
from scipy import stats as sps

from actionmap_teleop.study.report import analyze
from actionmap_teleop.study.synthetic import generate_study


def test_per_participant_rates_by_hand(tmp_path: Path) -> None:
    study = generate_study(tmp_path / "s", 3, seed=7)
    result = analyze(study, tmp_path / "r")
    # By hand from outcomes.csv: each participant's testing trials of SCN, full success and "poured".
    full: dict[int, list[int]] = {}
    poured: dict[int, list[int]] = {}
    for folder in sorted(study.glob("participant_*")):
        with (folder / "outcomes.csv").open() as f:
            for row in csv.DictReader(f):
                if row["interface"] == "scn" and row["phase"] == "testing":
                    pid = int(row["participant"])
                    full.setdefault(pid, []).append(int(row["outcome"] == "full"))
                    poured.setdefault(pid, []).append(int(row["poured"]))
    assert all(len(v) == 2 for v in full.values())  # two testing trials each
    for key, by_hand in (("full", full), ("poured", poured)):
        rates = {pid: sum(v) / len(v) for pid, v in by_hand.items()}
        summary = result.success_rates["scn"][key]
        assert summary.rates == pytest.approx(rates)
        values = list(rates.values())
        mean = sum(values) / 3
        sd = math.sqrt(sum((x - mean) ** 2 for x in values) / 2)
        half = sps.t.ppf(0.975, 2) * sd / math.sqrt(3)
        assert summary.mean == pytest.approx(mean)
        assert summary.lo == pytest.approx(max(0.0, mean - half))
        assert summary.hi == pytest.approx(min(1.0, mean + half))
    text = result.report.read_text()
    s = result.success_rates["scn"]["full"]
    assert f"| SCN | {s.mean:.0%} ({s.lo:.0%}–{s.hi:.0%}), n = 3 |" in text
    assert "95 % t-interval over participants" in text
    # The pooled Wilson table is still there, and says it is pooled.
    pooled = text.split("### Pooled trials (Wilson intervals)", 1)[1].split("\n## ", 1)[0]
    k = sum(sum(v) for v in full.values())
    assert f"| SCN | 6 | 0 | {k}/6 (" in pooled and "too narrow" in pooled
    assert "full success (pooled)" in pooled


def test_unequal_trial_counts_weigh_participants_equally(tmp_path: Path) -> None:
    """A participant with more scored trials must not count more (pooling would weigh by trials)."""
    study = generate_study(tmp_path / "s", 2, seed=0)
    for pid in (1, 2):
        path = study / f"participant_{pid:02d}" / "outcomes.csv"
        with path.open() as f:
            reader = csv.DictReader(f)
            fields = reader.fieldnames
            table = list(reader)
        for row in table:
            if row["interface"] == "scn" and row["phase"] == "testing":
                row["outcome"] = "full" if pid == 1 else "failure"
        if pid == 2:  # participant 2's first SCN testing trial is unscored: one trial left
            first = next(r for r in table if r["interface"] == "scn" and r["phase"] == "testing")
            first["outcome"] = "missing"
        with path.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields)
            writer.writeheader()
            writer.writerows(table)
    result = analyze(study, tmp_path / "r")
    s = result.success_rates["scn"]["full"]
    assert s.rates == {1: 1.0, 2: 0.0} and s.mean == pytest.approx(0.5)  # pooled would say 2/3
    assert result.success["scn"]["full"] == (2, 3)
