"""Friedman's test on one score per participant and interface equals scipy's, on complete cases."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from actionmap_teleop.study.report import analyze
from actionmap_teleop.study.stats import complete_cases, friedman, min_friedman_p
from actionmap_teleop.study.synthetic import generate_study

INTERFACES = ["ms", "a", "b", "c"]


def test_friedman_equals_scipy_and_drops_incomplete_participants() -> None:
    rng = np.random.default_rng(4)
    matrix = rng.integers(0, 21, size=(9, 4)).astype(float) * 5  # ties, as TLX answers have
    scores = {name: {pid: matrix[pid - 1, j] for pid in range(1, 10)} for j, name in enumerate(INTERFACES)}
    scores["b"][10] = 40.0  # participant 10 answered for one interface only
    del scores["c"][3]  # participant 3 lacks one interface
    scores["a"][5] = math.nan  # participant 5 has a missing answer
    r = friedman(scores, INTERFACES)
    keep = [pid for pid in range(1, 10) if pid not in (3, 5)]
    expected = sps.friedmanchisquare(*(matrix[[p - 1 for p in keep], j] for j in range(4)))
    assert r.chi2 == pytest.approx(expected.statistic, rel=1e-12)
    assert r.p == pytest.approx(expected.pvalue, rel=1e-12)
    assert (r.n, r.dropped, r.df) == (7, 3, 3)
    assert complete_cases(scores, INTERFACES).dropped == [3, 5, 10]


def test_friedman_undefined_cases_and_smallest_p() -> None:
    alike = {name: {1: 3.0, 2: 5.0, 3: 4.0} for name in INTERFACES}
    assert math.isnan(friedman(alike, INTERFACES).p)
    assert "alike" in friedman(alike, INTERFACES).note
    assert "three or more" in friedman({"a": {1: 1.0}, "b": {1: 2.0}}, ["a", "b"]).note
    # Every participant ranks the k interfaces identically: chi2 = n (k - 1), the largest possible.
    for n in (2, 3, 6):
        assert min_friedman_p(n, 4) == pytest.approx(sps.chi2.sf(n * 3, 3))
    assert min_friedman_p(2, 4) > 0.05 > min_friedman_p(3, 4)


def test_analyze_runs_friedman_on_per_participant_scores(tmp_path: Path) -> None:
    study = generate_study(tmp_path / "s", 6, seed=2)
    result = analyze(study, tmp_path / "r")
    names = result.data.interfaces
    # Raw TLX straight from the questionnaire CSVs (one row per participant and interface).
    raw: dict[str, dict[int, float]] = {i: {} for i in names}
    rates: dict[str, dict[int, list[int]]] = {i: {} for i in names}
    for folder in sorted(study.glob("participant_*")):
        pid = int(folder.name.split("_")[1])
        with (folder / "questionnaire.csv").open() as f:
            for row in csv.DictReader(f):
                raw[row["interface"]][pid] = float(row["tlx_raw"])
        with (folder / "outcomes.csv").open() as f:
            for row in csv.DictReader(f):
                if row["phase"] == "testing":
                    rates[row["interface"]].setdefault(pid, []).append(int(row["outcome"] == "full"))
    pids = sorted(raw[names[0]])
    expected = sps.friedmanchisquare(*([raw[i][p] for p in pids] for i in names))
    assert result.friedman["tlx_raw"].chi2 == pytest.approx(expected.statistic)
    assert result.friedman["tlx_raw"].p == pytest.approx(expected.pvalue)
    expected = sps.friedmanchisquare(*([np.mean(rates[i][p]) for p in pids] for i in names))
    assert result.friedman["success_full"].p == pytest.approx(expected.pvalue)
    assert result.friedman["success_full"].n == 6 and result.friedman["success_full"].dropped == 0
