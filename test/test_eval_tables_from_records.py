"""`evaluate` makes the regression table again from the maps' records and figures alone (the
Lipschitz table's figures are kept the same way, runs.FIGURES): with the weights of the seeds that
table only reads deleted (what a clone of the committed
results has, docs/results/README.md), a second run trains nothing and writes the same tables; the
experiments that run the maps (linearisation here) still find the first seed's weights; a map whose
weights another experiment needs and are gone is trained again, and one line says how many of the
run's maps are done."""

import json
from pathlib import Path

import torch

from actionmap_teleop.cli.evaluate import main

torch.set_num_threads(1)
ARGS = ["--quick", "--data", "none", "--generated", "planar", "--maps", "scn", "ae", "--seeds", "0", "1",
        "--threads", "1", "--no-progress"]


def evaluate(capsys, *args: str) -> str:
    """`evaluate ARGS` (the executable's main, in this process); what it wrote to stderr."""
    assert main([*args, *ARGS]) == 0
    return capsys.readouterr().err


def done_line(stderr: str) -> str:
    (line,) = [ln for ln in stderr.splitlines() if " done, " in ln and ln.startswith("evaluate: maps of")]
    return line


def test_tables_come_back_from_records_without_the_weights(tmp_path: Path, capsys) -> None:
    first = evaluate(capsys, "regression", "--out", str(tmp_path))
    assert done_line(first) == "evaluate: maps of regression: 0 of 4 done, 4 to train"
    table = (tmp_path / "regression.csv").read_text()
    runs = tmp_path / "runs" / "planar"
    seed1 = sorted(runs.glob("*-s1-*.pt"))
    assert len(seed1) == 2 and len(list((runs / "figures").glob("*.regression.json"))) == 4
    for path in seed1:
        path.unlink()

    again = evaluate(capsys, "regression", "--out", str(tmp_path))
    assert done_line(again) == "evaluate: maps of regression: 4 of 4 done, 0 to train"
    invocation = json.loads((tmp_path / "settings.json").read_text())["invocation"]
    assert invocation["maps_trained"] == 0 and invocation["maps_cached"] == 4, invocation
    assert (tmp_path / "regression.csv").read_text() == table
    assert not list(runs.glob("*-s1-*.pt")), "a map was trained again for a table its record holds"

    # The linearisation runs the first seed's maps: present, so nothing trains; without one, it does.
    lin = evaluate(capsys, "linearization", "--out", str(tmp_path))
    assert done_line(lin) == "evaluate: maps of linearization: 2 of 2 done, 0 to train"
    next(runs.glob("scn-*-s0-*.pt")).unlink()
    lin = evaluate(capsys, "linearization", "--out", str(tmp_path))
    assert done_line(lin) == "evaluate: maps of linearization: 1 of 2 done, 1 to train"
    assert len(list(runs.glob("scn-*-s0-*.pt"))) == 1
