"""NASA-TLX and Likert answers: validated, asked again when invalid, saved to and read from CSV."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from actionmap_teleop.study.questionnaire import (
    CSV_FIELDS,
    LIKERT_KEYS,
    TLX_KEYS,
    ScriptedInput,
    append_response,
    ask,
    make_response,
    read_responses,
    validate_answers,
)

GOOD = {
    "tlx": {"mental": 40, "physical": 30, "temporal": 25, "performance": 20, "effort": 35, "frustration": 15},
    "likert": {"intuitive": 5, "precise": 4, "smooth": 6, "undo": 5, "control": 7},
}


def test_six_scales_and_five_items() -> None:
    assert TLX_KEYS == ("mental", "physical", "temporal", "performance", "effort", "frustration")
    assert LIKERT_KEYS == ("intuitive", "precise", "smooth", "undo", "control")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("tlx", "mental", 101), r"tlx.mental: expected an integer 0..100"),
        (("tlx", "effort", -5), r"tlx.effort"),
        (("likert", "undo", 0), r"likert.undo: expected an integer 1..7"),
        (("likert", "smooth", 8), r"likert.smooth"),
        (("likert", "control", 4.5), r"likert.control"),
        (("likert", "precise", "lots"), r"likert.precise"),
        (("likert", "precise", True), r"likert.precise"),
    ],
)
def test_out_of_range_or_non_integer_is_refused(change, message) -> None:
    kind, key, value = change
    answers = {"tlx": dict(GOOD["tlx"]), "likert": dict(GOOD["likert"])}
    answers[kind][key] = value
    with pytest.raises(ValueError, match=message):
        validate_answers(answers)


def test_missing_and_unknown_keys_are_named() -> None:
    tlx = dict(GOOD["tlx"])
    del tlx["temporal"]
    with pytest.raises(ValueError, match=r"missing \['temporal'\]"):
        validate_answers({"tlx": tlx, "likert": GOOD["likert"]})
    with pytest.raises(ValueError, match=r"unknown \['fun'\]"):
        validate_answers({"tlx": GOOD["tlx"], "likert": {**GOOD["likert"], "fun": 3}})
    with pytest.raises(ValueError, match="needs mappings"):
        validate_answers({"tlx": GOOD["tlx"]})


def test_ask_repeats_until_valid() -> None:
    typed = iter(["abc", "120", "40", "30", "25", "20", "35", "15", "9", "5", "4", "6", "5", "7"])
    shown: list[str] = []
    prompts: list[str] = []

    def input_fn(prompt: str) -> str:
        prompts.append(prompt)
        return next(typed)

    answers = ask("interface B", input_fn, shown.append)
    assert answers == GOOD
    assert sum("whole number from 0 to 100" in s for s in shown) == 2
    assert sum("whole number from 1 to 7" in s for s in shown) == 1
    assert any("interface B" in s for s in shown)
    assert len(prompts) == 14  # 11 questions + 3 repeats


def test_csv_roundtrip(tmp_path: Path) -> None:
    path = tmp_path / "questionnaire.csv"
    r1 = make_response(3, 1, "mode switching", "mode_switching", GOOD)
    r2 = make_response(
        3, 2, "A", "scl", {"tlx": {k: 100 for k in TLX_KEYS}, "likert": {k: 1 for k in LIKERT_KEYS}}
    )
    append_response(path, r1)
    append_response(path, r2)
    with path.open() as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == CSV_FIELDS and len(rows) == 2
    assert rows[0]["tlx_raw"] == "27.50"
    back = read_responses(path)
    assert [(r.label, r.interface, r.tlx, r.likert) for r in back] == [
        ("mode switching", "mode_switching", r1.tlx, r1.likert),
        ("A", "scl", r2.tlx, r2.likert),
    ]
    path.write_text(path.read_text().replace(",100,100,100,100,100,100,", ",100,100,100,100,100,555,"))
    with pytest.raises(ValueError, match=r"questionnaire.csv:3: tlx.frustration"):
        read_responses(path)


def test_scripted_input(tmp_path: Path) -> None:
    f = tmp_path / "answers.yaml"
    f.write_text(
        "questionnaires:\n  A: {tlx: {mental: 10, physical: 10, temporal: 10, performance: 10, effort: 10,"
        " frustration: 10}, likert: {intuitive: 7, precise: 7, smooth: 7, undo: 7, control: 7}}\n"
        "resets: {3: [1.5, 0.5]}\n"
    )
    scripted = ScriptedInput.load(f)
    assert scripted.answers("A")["likert"]["undo"] == 7
    assert scripted.resets_for(3) == [0.5, 1.5] and scripted.resets_for(1) == []
    with pytest.raises(KeyError, match="no answers for 'B'"):
        scripted.answers("B")
    f.write_text("questionnaires:\n  A: {tlx: {mental: 10}, likert: {}}\n")
    with pytest.raises(ValueError, match="answers.yaml: A: tlx missing"):
        ScriptedInput.load(f)


def test_typed_answers_are_ascii_integers_and_can_be_corrected() -> None:
    # '1e2', '４０' (full-width), '٤' (Arabic-Indic), '4.0' and ' 40x' are refused; 'b' goes back.
    typed = iter(["1e2", "\uff14\uff10", "40", "31", "b", "30", "25", "20", "35", "15",
                  "\u0664", "4.0", "5", "4", "6", "5", "7"])
    shown: list[str] = []
    answers = ask("interface B", lambda prompt: next(typed), shown.append)
    assert answers == GOOD  # the 31 was corrected to 30
    assert sum("whole number from 0 to 100" in s for s in shown) == 2
    assert sum("whole number from 1 to 7" in s for s in shown) == 2
    assert any("previous answer was 31" in s for s in shown)
