"""Labels say what they show: TLX/Likert columns, the TLX violins' y axes, the success plot."""

from __future__ import annotations

from pathlib import Path

import pytest

from actionmap_teleop.study import plots
from actionmap_teleop.study.report import analyze
from actionmap_teleop.study.synthetic import generate_study


@pytest.fixture(scope="module")
def labelled(tmp_path_factory):
    """(report text, {png name: [(title, ylabel)] per axis}) of one analysis."""
    root = tmp_path_factory.mktemp("labels")
    study = generate_study(root / "s", 4, seed=2)
    seen: dict[str, list[tuple[str, str]]] = {}
    original = plots._save

    def spy(fig, path):
        seen[Path(path).name] = [(ax.get_title(), ax.get_ylabel()) for ax in fig.axes if ax.axison]
        return original(fig, path)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plots, "_save", spy)
        result = analyze(study, root / "r")
    return result.report.read_text(), seen


def test_tlx_table_says_median_iqr(labelled) -> None:
    text, _ = labelled
    tlx = text.split("## NASA-TLX", 1)[1].split("\n## ", 1)[0]
    header = next(line for line in tlx.splitlines() if line.startswith("| interface"))
    assert "Raw TLX (mean)" not in text  # the old header, over a median
    assert "| Raw TLX (mean of the 6 scales): median [IQR] |" in header
    assert "| Performance: median [IQR] |" in header
    assert "Performance: 0 = perfect .. 100 = failure" in tlx
    likert = text.split("## Likert items", 1)[1].split("\n## ", 1)[0]
    assert "| intuitive: median [IQR] |" in likert


def test_tlx_violin_y_label_per_scale(labelled) -> None:
    _, seen = labelled
    axes = dict(seen["nasa_tlx_violins.png"])
    assert axes["Performance"] == "score (0 = perfect, 100 = failure)"
    for title in ("Mental demand", "Physical demand", "Temporal demand", "Effort", "Frustration"):
        assert axes[title] == "score (0 = very low, 100 = very high)"
    assert axes["Raw TLX (mean of the 6 scales)"] == "mean of the 6 scales (lower is better)"
    assert len(axes) == 7


def test_success_plot_is_per_participant(labelled) -> None:
    _, seen = labelled
    ((title, ylabel),) = seen["success_rates.png"]
    assert "per-participant" in ylabel and "t-interval over participants" in ylabel
    assert "Wilson" not in ylabel and "mean of per-participant rates" in title
