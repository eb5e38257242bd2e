"""TrainSettings (train.settings) is the one place a training run's settings are checked, and
the layering holds: maps/ (what a map is) never imports train/ (all of training)."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

from actionmap_teleop.cli.train import build_parser
from actionmap_teleop.train.settings import LOOPS, PRECISIONS, REQUEST_FIELDS, TrainSettings

PACKAGE = Path(__file__).resolve().parents[1] / "actionmap_teleop"


@pytest.mark.parametrize(("changes", "message"), [
    ({"kind": "mlp"}, "unknown map kind"),
    ({"loop": "turbo"}, "unknown training loop"),
    ({"precision": "bf16"}, "unknown matmul precision"),  # removed: README, "Which path trains"
    ({"processes": 0}, "processes must be an integer >= 1"),
    ({"processes": 2, "loop": "reference"}, "need the fast loop"),
    ({"native": True, "loop": "reference"}, "need the fast loop"),
    ({"native": True, "kind": "ae"}, "--native covers SCN maps, in fp32"),
    ({"epochs": 0}, "epochs and batch size must be at least 1"),
    ({"batch_size": 0}, "epochs and batch size must be at least 1"),
    ({"lr": 0.0}, "learning rate must be a positive number"),
    ({"lr": float("nan")}, "learning rate must be a positive number"),
    ({"lipschitz": -1.0}, "--lipschitz must be a positive number"),
    ({"lipschitz": float("inf")}, "--lipschitz must be a positive number"),
])
def test_every_bad_setting_is_refused_when_the_settings_are_made(changes, message):
    good = TrainSettings("scn", native=True, processes=1)
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(good, **changes)


def test_one_spelling_of_the_choices_and_the_report_fields():
    assert PRECISIONS == ("fp32",) and LOOPS == ("fast", "reference")
    processes = next(a for a in build_parser()._actions if a.dest == "processes")
    assert processes.default == "auto"  # train.autotune chooses
    s = TrainSettings("ae", data="scripted-cup", out=Path("m.pt"), command="train ...")
    request = s.request()
    assert tuple(request) == REQUEST_FIELDS and request["out"] == "m.pt" and request["precision"] == "fp32"
    assert s.label == "ae" and dataclasses.replace(s, odd_loss=True).label == "ae (Loss)"


def test_maps_never_imports_train_or_anything_built_on_maps():
    above = {"train", "control", "nodes", "eval", "cli", "study", "sim_user", "ros"}
    for path in sorted((PACKAGE / "maps").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level >= 2:
                top = (node.module or "").split(".")[0]
                assert top not in above, f"{path.name} imports ..{node.module}"
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("actionmap_teleop."):
                assert node.module.split(".")[1] not in above, f"{path.name} imports {node.module}"
