"""The one-process `teleop` graph: bag -> interface -> sim, summary and plot (the README's main job)."""

from __future__ import annotations

from pathlib import Path

import pytest

from actionmap_teleop.cli.teleop import format_summary, parse_args, run


@pytest.mark.parametrize("interface", ["scn", "mode_switching"])
def test_teleop_moves_the_hand_and_plots(tmp_path: Path, interface: str) -> None:
    plot = tmp_path / "path.png"
    summary = run(parse_args(["--map", interface, "--duration", "6", "--plot", str(plot)]))
    assert summary["samples"] > 100
    assert summary["distance_m"] > 0.02, "the bundled recording did not move the hand"
    assert plot.stat().st_size > 10_000
    text = format_summary(summary)
    assert "hand travelled" in text and "final hand position" in text
    if interface == "mode_switching":
        assert summary["modes"][:1] == ["xy"]


def test_unknown_model_is_a_clear_error(tmp_path: Path) -> None:
    from actionmap_teleop.cli.teleop import main

    assert main(["--model", str(tmp_path / "nope.pt"), "--duration", "1"]) == 1
