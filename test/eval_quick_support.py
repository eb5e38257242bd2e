"""Shared checks of the `evaluate all --quick` smoke tests (one on RoboTasks9, one on generated data)."""

import csv
import json
from pathlib import Path

from actionmap_teleop.cli.evaluate import main
from actionmap_teleop.eval.experiments.runs import VARIANTS

FILES = ("regression.md", "regression.csv", "linearization.md", "linearization.csv", "linearization.png",
         "teleop_sim.md", "teleop_sim.csv", "teleop_sim_models.png", "teleop_sim_norms.png",
         "reversibility.md", "reversibility.csv", "reversibility.png", "lipschitz.md", "lipschitz.csv",
         "settings.json")


def rows(out: Path, name: str) -> list[dict]:
    with (out / name).open() as f:
        return list(csv.DictReader(f))


def run_quick(out: Path, data: str) -> dict:
    assert main(["all", "--quick", "--out", str(out), "--data", data, "--threads", "1", "--no-progress"]) == 0
    for name in FILES:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    return json.loads((out / "settings.json").read_text())


def check_tables(out: Path, datasets: list[str]) -> None:
    labels = {v.label for v in VARIANTS.values()}
    reg = rows(out, "regression.csv")
    assert {r["dataset"] for r in reg} == set(datasets)
    assert {r["map"] for r in reg} == labels and all(float(r["mse"]) > 0 for r in reg)
    md = (out / "regression.md").read_text()
    assert md.count("**") >= 2 * len(datasets)  # one bold best per task
    rev = rows(out, "reversibility.csv")
    assert len(rev) == 2 * 2 * 2 * 2  # planar + cup, SCN + AE (Loss), two λ, two durations
    for r in rev:
        if r["map"] == "SCN":  # exactly odd: E = 0 and the gap is under the bound with the product L
            assert float(r["E"]) == 0.0 and r["under_L"] == "True", r
        else:
            assert float(r["E"]) > 0
    lip = rows(out, "lipschitz.csv")
    assert {r["dataset"] for r in lip} >= set(datasets)
    assert all(float(r["L_bound"]) >= 0 and float(r["M"]) > 0 for r in lip)
    tele = rows(out, "teleop_sim.csv")
    assert {r["model"] for r in tele} == {"map", "linearised"}
    assert {r["dataset"] for r in tele} == {"planar", "cup"}
    # A frame strip per map of the cup set (the Panda's joints), linked from the report.
    md = (out / "teleop_sim.md").read_text()
    for key, variant in VARIANTS.items():
        strip = out / "strips" / f"teleop_sim_cup_{key}.png"
        assert strip.is_file() and strip.stat().st_size > 5000, strip
        assert f"![{variant.label}](strips/teleop_sim_cup_{key}.png)" in md
    lin = rows(out, "linearization.csv")
    scl = [float(r["error"]) for r in lin if r["map"] == "SCL"]
    assert scl and max(scl) < 1e-10  # SCL is linear in the action
