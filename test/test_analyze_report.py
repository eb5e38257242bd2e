"""`analyze` on a small generated study folder writes the tables, tests and plots."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import matplotlib.image as mpimg
import pytest

from actionmap_teleop.cli.analyze import main
from actionmap_teleop.study.layout import participant_dir
from actionmap_teleop.study.protocol import load_schedule
from actionmap_teleop.study.report import analyze
from actionmap_teleop.study.synthetic import generate_study


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("study")
    return generate_study(root / "study", 12, seed=5, missing_rate=0.2)


def _count_from_csvs(study: Path, interface: str) -> tuple[int, int, int]:
    """(full, scored, picked-known) over testing trials, read straight from the CSVs."""
    full = scored = picked_known = 0
    for folder in sorted(study.glob("participant_*")):
        with (folder / "outcomes.csv").open() as f:
            for row in csv.DictReader(f):
                if row["interface"] == interface and row["phase"] == "testing":
                    scored += 1
                    full += row["outcome"] == "full"
                    picked_known += row["picked"] != ""
    return full, scored, picked_known


def test_report_tables_and_tests(study: Path, tmp_path: Path) -> None:
    result = analyze(study, tmp_path / "report")
    text = result.report.read_text()
    for heading in (
        "## Success rates (per participant)",
        "### Pooled trials (Wilson intervals)",
        "## NASA-TLX",
        "## Likert items",
        "## Friedman test (within subjects, the default analysis)",
        "## Wilcoxon signed-rank post-hoc (within subjects)",
        "## Kruskal–Wallis (the paper's analysis)",
        "## Dunn post-hoc (the paper's analysis)",
    ):
        assert heading in text
    assert result.data.interfaces == ["mode_switching", "scn", "scl", "ae"]
    for interface in result.data.interfaces:
        full, scored, picked_known = _count_from_csvs(study, interface)
        assert scored == 24  # 12 participants x 2 testing trials
        assert result.success[interface]["full"] == (full, scored)
        assert result.success[interface]["picked"][1] == picked_known < scored  # some subtasks missing
    scn_full, n, _ = _count_from_csvs(study, "scn")
    assert f"| SCN | 24 | 0 | {scn_full}/24 (" in text  # the pooled table, now labelled pooled
    # The generator makes SCN much easier than AE: the raw TLX must show it, in the right direction.
    assert result.kruskal["tlx_raw"].significant()
    pair = next(p for p in result.dunn["tlx_raw"] if {p.a, p.b} == {"scn", "ae"})
    assert pair.significant and (pair.z < 0) == (pair.a == "scn")
    # Dunn runs only after a significant Kruskal–Wallis test (it used to run for every measure).
    assert result.kruskal["likert_control"].significant() and len(result.dunn["likert_control"]) == 6
    assert set(result.dunn) == {k for k, r in result.kruskal.items() if r.significant()}
    # The default analysis: Friedman on the same per-participant scores, Wilcoxon after it.
    assert result.friedman["tlx_raw"].significant() and len(result.wilcoxon["tlx_raw"]) == 6
    stats = json.loads((tmp_path / "report" / "stats.json").read_text())
    assert stats["adjust"] == "holm" and stats["kruskal"]["tlx_raw"]["p"] < 0.05
    assert not result.data.warnings


def test_pngs_are_real_images(study: Path, tmp_path: Path) -> None:
    result = analyze(study, tmp_path / "r", phase="all", adjust="bonferroni")
    assert [f.name for f in result.figures] == ["nasa_tlx_violins.png", "likert.png", "success_rates.png"]
    for fig in result.figures:
        assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and fig.stat().st_size > 20_000
        height, width = mpimg.imread(fig).shape[:2]
        assert height > 300 and width > 600
        assert f"({fig.name})" in result.report.read_text()
    assert result.success["scn"]["full"][1] == 48  # all four trials of 12 participants


def test_blind_labels_resolved_through_the_schedule(tmp_path: Path) -> None:
    study = generate_study(tmp_path / "s", 3, seed=1)
    folder = participant_dir(study, 2)
    schedule = load_schedule(folder.schedule)
    text = folder.questionnaire.read_text()
    wrong = text.replace(f",A,{schedule.blind['A']},", ",A,nonsense,")
    assert wrong != text
    folder.questionnaire.write_text(wrong)
    result = analyze(study, tmp_path / "r")
    assert any("label A: questionnaire.csv says 'nonsense'" in w for w in result.data.warnings)
    assert "nonsense" not in result.data.answers
    assert len(result.data.answers[schedule.blind["A"]]["tlx_raw"]) == 3
    assert "## Warnings" in result.report.read_text()


def test_cli(tmp_path: Path, capsys) -> None:
    assert (
        main(["--demo-data", str(tmp_path / "demo"), "--participants", "4", "--out", str(tmp_path / "o")])
        == 0
    )
    out = capsys.readouterr().out
    assert "synthetic study" in out and (tmp_path / "o" / "report.md").is_file()
    assert main([str(tmp_path / "nowhere")]) == 1
    assert "no study folder" in capsys.readouterr().err
    assert main(["--demo-data", str(tmp_path / "demo")]) == 1  # refuses to overwrite
