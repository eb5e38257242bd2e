"""The report's sections, in order, with the paper's tests labelled as the paper's."""

from __future__ import annotations

from pathlib import Path

from actionmap_teleop.study.report import analyze
from actionmap_teleop.study.synthetic import generate_study

HEADINGS = [
    "# User study report",
    "## Success rates (per participant)",
    "### Pooled trials (Wilson intervals)",
    "## Completion time (full successes)",
    "## Trials not scored",
    "## NASA-TLX",
    "## Likert items",
    "## Friedman test (within subjects, the default analysis)",
    "## Wilcoxon signed-rank post-hoc (within subjects)",
    "## Kruskal–Wallis (the paper's analysis)",
    "## Dunn post-hoc (the paper's analysis)",
]


def test_report_headings(tmp_path: Path) -> None:
    text = analyze(generate_study(tmp_path / "s", 8, seed=1), tmp_path / "r").report.read_text()
    found = [line for line in text.splitlines() if line.startswith("#")]
    assert found == HEADINGS  # no warnings with 8 complete participants: no Warnings section
    kw = text.split("## Kruskal–Wallis (the paper's analysis)", 1)[1]
    assert (
        "As in the paper; treats interfaces as independent groups, which this within-subjects design is not"
        in kw
    )
    assert "within-subjects design" in text.split("## Success rates", 1)[0]
