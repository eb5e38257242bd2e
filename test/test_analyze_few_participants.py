"""Too few participants for the tests to find anything: a warning, in the report and on stderr."""

from __future__ import annotations

from pathlib import Path

import pytest
from scipy import stats as sps

from actionmap_teleop.cli.analyze import main
from actionmap_teleop.study.report import analyze, sample_size_warnings
from actionmap_teleop.study.stats import FriedmanResult
from actionmap_teleop.study.synthetic import generate_study


def test_two_participants_warn(tmp_path: Path, capsys) -> None:
    study = generate_study(tmp_path / "s", 2, seed=1)
    result = analyze(study, tmp_path / "r")
    smallest = sps.chi2.sf(2 * 3, 3)  # two participants ranking 4 interfaces alike: chi2 = 6
    assert result.friedman["tlx_raw"].min_p == pytest.approx(smallest)
    assert not result.friedman["tlx_raw"].significant()
    text = result.report.read_text()
    warnings = text.split("## Warnings", 1)[1].split("\n## ", 1)[0]
    assert "only 2 participant(s) with data for every interface (fewer than 5)" in warnings
    assert f"Friedman's test cannot reach p < 0.05 at all (smallest possible p = {smallest:.3g})" in warnings
    assert "no pairwise Wilcoxon test can reach adjusted p < 0.05" in warnings
    assert "at least 8 complete participants are needed" in warnings
    assert text.index("## Warnings") < text.index("## Success rates")  # up front, not at the end
    assert not result.data.warnings and len(result.warnings) == 3
    assert main([str(study), "--out", str(tmp_path / "cli")]) == 0
    err = capsys.readouterr().err
    assert "warning: only 2 participant(s)" in err and "cannot reach p < 0.05" in err


def test_enough_participants_do_not_warn() -> None:
    def fr(n: int) -> dict[str, FriedmanResult]:
        return {"m": FriedmanResult(1.0, 0.5, 3, n, 0, 0.0)}

    assert sample_size_warnings(fr(12), 4, adjust="holm", alpha=0.05) == []
    five = sample_size_warnings(fr(5), 4, adjust="holm", alpha=0.05)  # Friedman can, Holm-ed Wilcoxon cannot
    assert len(five) == 1 and "at least 8" in five[0]
    # Unadjusted, six participants suffice (2 / 2^6 = 0.031); five do not (0.0625).
    assert sample_size_warnings(fr(6), 4, adjust="none", alpha=0.05) == []
    (none5,) = sample_size_warnings(fr(5), 4, adjust="none", alpha=0.05)
    assert "smallest possible = 0.0625" in none5 and "at least 6" in none5


def test_dropped_participants_are_named(tmp_path: Path) -> None:
    study = generate_study(tmp_path / "s", 6, seed=4)
    q = study / "participant_03" / "questionnaire.csv"
    lines = q.read_text().splitlines()
    q.write_text("\n".join(lines[:-1]) + "\n")  # participant 3 never answered for the last interface
    result = analyze(study, tmp_path / "r")
    assert result.friedman["tlx_raw"].n == 5 and result.friedman["tlx_raw"].dropped == 1
    assert result.friedman["success_full"].dropped == 0
    assert any("lost up to 1 participant(s)" in w for w in result.warnings)
    assert "| Raw TLX (mean of the 6 scales) | 5 | 1 |" in result.report.read_text()
