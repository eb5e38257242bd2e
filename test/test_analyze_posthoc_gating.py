"""Post-hoc tests (Wilcoxon and Dunn) only follow a significant omnibus test."""

from __future__ import annotations

from pathlib import Path

import pytest

from actionmap_teleop.study.report import analyze
from actionmap_teleop.study.synthetic import generate_study

EQUAL = {"mode_switching": 0.5, "scn": 0.5, "scl": 0.5, "ae": 0.5}


def _section(text: str, heading: str) -> str:
    return text.split(heading, 1)[1].split("\n## ", 1)[0]


@pytest.mark.parametrize("quality", [None, EQUAL], ids=["default", "no_differences"])
def test_posthoc_only_after_a_significant_omnibus(tmp_path: Path, quality) -> None:
    study = generate_study(tmp_path / "s", 8, seed=3, quality=quality)
    result = analyze(study, tmp_path / "r")
    assert set(result.wilcoxon) == {k for k, r in result.friedman.items() if r.significant()}
    assert set(result.dunn) == {k for k, r in result.kruskal.items() if r.significant()}
    assert all(len(v) == 6 for v in (*result.wilcoxon.values(), *result.dunn.values()))
    text = result.report.read_text()
    wilcoxon = _section(text, "## Wilcoxon signed-rank post-hoc")
    dunn = _section(text, "## Dunn post-hoc")
    if quality is None:  # SCN much better than AE: some measures differ, not necessarily all
        assert result.wilcoxon and result.dunn
        assert len(result.wilcoxon) < len(result.friedman)  # with seed 3, some Friedman tests miss: gated out
    else:  # every interface alike: nothing significant, so no post-hoc table at all
        assert not result.wilcoxon and not result.dunn
        assert "No measure's Friedman test has p < 0.05: no post-hoc tests." in wilcoxon
        assert "No measure's Kruskal–Wallis test has p < 0.05: no post-hoc tests." in dunn
    # Every row of either post-hoc table belongs to a measure whose omnibus test was significant.
    friedman_rows = [
        line for line in _section(text, "## Friedman test").splitlines() if line.startswith("| ")
    ]
    titles = {
        key: line.split(" | ")[0].lstrip("| ")
        for key, line in zip(result.friedman, friedman_rows[1:], strict=True)
    }
    for section, kept in ((wilcoxon, result.wilcoxon), (dunn, result.dunn)):
        rows = [line for line in section.splitlines() if line.startswith("| ") and " vs " in line]
        assert {line.split(" | ")[0].lstrip("| ") for line in rows} == {titles[k] for k in kept}
