"""The post-interface questionnaire: NASA-TLX (six scales) and five 7-point Likert items.

NASA-TLX is used raw (RTLX: the unweighted mean of the six scales, no pairwise
weighting), each scale 0..100 where 0 = very low and 100 = very high; for
"performance" 0 = perfect and 100 = failure, as on the original form, so for every
scale lower is better. Likert items are 1 = strongly disagree .. 7 = strongly agree.

Answers come from a person at the terminal (`ask`) or from a scripted file
(`ScriptedInput`, for dry runs and tests) and are saved one row per interface in the
participant's questionnaire.csv.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import yaml

# key, title, question
TLX_SCALES: tuple[tuple[str, str, str], ...] = (
    ("mental", "Mental demand", "How mentally demanding was the task?"),
    ("physical", "Physical demand", "How physically demanding was the task?"),
    ("temporal", "Temporal demand", "How hurried or rushed was the pace of the task?"),
    (
        "performance",
        "Performance",
        "How successful were you in accomplishing what you were asked to do? (0 = perfect, 100 = failure)",
    ),
    ("effort", "Effort", "How hard did you have to work to accomplish your level of performance?"),
    ("frustration", "Frustration", "How insecure, discouraged, irritated, stressed and annoyed were you?"),
)
TLX_KEYS = tuple(k for k, _, _ in TLX_SCALES)
TLX_RANGE = (0, 100)

LIKERT_ITEMS: tuple[tuple[str, str], ...] = (
    ("intuitive", "The interface was intuitive to use."),
    ("precise", "I could move the robot precisely where I wanted."),
    ("smooth", "The robot moved smoothly."),
    ("undo", "I could easily undo a motion I did not want."),
    ("control", "I felt in control of the robot."),
)
LIKERT_KEYS = tuple(k for k, _ in LIKERT_ITEMS)
LIKERT_RANGE = (1, 7)

CSV_FIELDS = (
    "participant",
    "block",
    "label",
    "interface",
    *(f"tlx_{k}" for k in TLX_KEYS),
    "tlx_raw",
    *(f"likert_{k}" for k in LIKERT_KEYS),
    "timestamp",
)


@dataclass(frozen=True)
class Response:
    participant: int
    block: int  # position of the interface in the session
    label: str  # what the participant saw
    interface: str  # the true interface (experimenter's record)
    tlx: dict[str, int]
    likert: dict[str, int]
    timestamp: str = ""

    @property
    def tlx_raw(self) -> float:
        return sum(self.tlx[k] for k in TLX_KEYS) / len(TLX_KEYS)

    def row(self) -> dict[str, Any]:
        return {
            "participant": self.participant,
            "block": self.block,
            "label": self.label,
            "interface": self.interface,
            **{f"tlx_{k}": self.tlx[k] for k in TLX_KEYS},
            "tlx_raw": f"{self.tlx_raw:.2f}",
            **{f"likert_{k}": self.likert[k] for k in LIKERT_KEYS},
            "timestamp": self.timestamp,
        }


TYPED_ANSWER = re.compile(r"[0-9]{1,3}")  # ASCII digits only: str.isdigit() and float() take others


def _score(value: Any, lo: int, hi: int, what: str) -> int:
    if isinstance(value, bool):
        raise ValueError(f"{what}: expected an integer {lo}..{hi}, got {value!r}")
    try:
        f = float(str(value).strip())
    except ValueError:
        raise ValueError(f"{what}: expected an integer {lo}..{hi}, got {value!r}") from None
    if not f.is_integer() or not lo <= f <= hi:
        raise ValueError(f"{what}: expected an integer {lo}..{hi}, got {value!r}")
    return int(f)


def validate_answers(
    answers: dict[str, Any], where: str = "answers"
) -> tuple[dict[str, int], dict[str, int]]:
    """(tlx, likert) from {"tlx": {scale: 0..100}, "likert": {item: 1..7}}; ValueError says what is wrong."""
    if not isinstance(answers, dict):
        raise ValueError(f"{where}: expected a mapping with 'tlx' and 'likert', got {type(answers).__name__}")
    tlx_in, likert_in = answers.get("tlx"), answers.get("likert")
    if not isinstance(tlx_in, dict) or not isinstance(likert_in, dict):
        raise ValueError(f"{where}: needs mappings 'tlx' and 'likert'")
    out = []
    for given, keys, (lo, hi), kind in (
        (tlx_in, TLX_KEYS, TLX_RANGE, "tlx"),
        (likert_in, LIKERT_KEYS, LIKERT_RANGE, "likert"),
    ):
        missing = [k for k in keys if k not in given]
        unknown = sorted(set(given) - set(keys))
        if missing or unknown:
            raise ValueError(
                f"{where}: {kind} "
                + "; ".join(
                    s for s in (missing and f"missing {missing}", unknown and f"unknown {unknown}") if s
                )
                + f" (expected {list(keys)})"
            )
        out.append({k: _score(given[k], lo, hi, f"{where}: {kind}.{k}") for k in keys})
    return out[0], out[1]


def make_response(
    participant: int, block: int, label: str, interface: str, answers: dict[str, Any]
) -> Response:
    tlx, likert = validate_answers(answers, f"questionnaire for {label}")
    stamp = datetime.now(UTC).isoformat(timespec="seconds")
    return Response(participant, block, label, interface, tlx, likert, stamp)


def ask(
    display_name: str,
    input_fn: Callable[[str], str] = input,
    print_fn: Callable[[str], None] = print,
) -> dict[str, dict[str, int]]:
    """Ask every scale and item on the terminal; re-ask until the answer is valid.

    An answer is ASCII digits only (no '1e2', no other scripts' digits), in range; `b` goes
    back to the previous question to correct its answer.
    """
    questions = [("tlx", k, f"{title}. {q}", *TLX_RANGE) for k, title, q in TLX_SCALES]
    questions += [("likert", k, statement, *LIKERT_RANGE) for k, statement in LIKERT_ITEMS]
    answers: dict[str, dict[str, int]] = {"tlx": {}, "likert": {}}
    i = 0
    while i < len(questions):
        kind, key, question, lo, hi = questions[i]
        if i == 0 and not answers["tlx"]:
            print_fn(f"\nQuestionnaire for {display_name}: NASA-TLX (0 = very low, 100 = very high); "
                     "b + Enter goes back to the previous question")
        if i == len(TLX_SCALES) and not answers["likert"]:
            print_fn("How much do you agree? (1 = strongly disagree, 7 = strongly agree)")
        text = input_fn(f"  {question} [{lo}-{hi}]: ").strip()
        if text.lower() == "b":
            if i > 0:
                i -= 1
                prev_kind, prev_key = questions[i][:2]
                print_fn(f"  back: the previous answer was {answers[prev_kind][prev_key]}; type it again")
            continue
        if not TYPED_ANSWER.fullmatch(text) or not lo <= int(text) <= hi:
            print_fn(f"  please type a whole number from {lo} to {hi} (b + Enter: back to the last question)")
            continue
        answers[kind][key] = int(text)
        i += 1
    return answers


class ScriptedInput:
    """A participant's answers (and optional resets) from a YAML/JSON file, for dry runs and tests.

    questionnaires:            # by the label the participant sees
      mode switching: {tlx: {mental: 40, ...}, likert: {intuitive: 5, ...}}
      A: {...}
    default: {...}             # optional: for any label not listed
    resets: {3: [0.5]}         # optional: trial number -> seconds into the trial
    """

    def __init__(self, doc: dict[str, Any], source: str = "participant input") -> None:
        if not isinstance(doc, dict):
            raise ValueError(f"{source}: expected a mapping")
        self.source = source
        self.questionnaires = {str(k): v for k, v in (doc.get("questionnaires") or {}).items()}
        self.default = doc.get("default")
        for label, answers in [
            *self.questionnaires.items(),
            *([("default", self.default)] if self.default else []),
        ]:
            validate_answers(answers, f"{source}: {label}")  # fail before the session, not after it
        try:
            self.resets = {int(k): sorted(float(t) for t in v) for k, v in (doc.get("resets") or {}).items()}
        except (TypeError, ValueError) as err:
            raise ValueError(f"{source}: resets must map trial numbers to lists of seconds: {err}") from None

    @classmethod
    def load(cls, path: str | Path) -> ScriptedInput:
        try:
            doc = yaml.safe_load(Path(path).read_text())
        except yaml.YAMLError as err:
            raise ValueError(f"{path}: not YAML/JSON: {err}") from None
        return cls(doc or {}, str(path))

    def answers(self, label: str) -> dict[str, Any]:
        if label in self.questionnaires:
            return self.questionnaires[label]
        if self.default is not None:
            return self.default
        raise KeyError(f"{self.source} has no answers for {label!r} and no 'default'")

    def resets_for(self, trial_number: int) -> list[float]:
        return list(self.resets.get(trial_number, []))


def append_response(path: str | Path, response: Response) -> None:
    path = Path(path)
    new = not path.exists() or path.stat().st_size == 0
    with path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        if new:
            writer.writeheader()
        writer.writerow(response.row())


def read_responses(path: str | Path) -> list[Response]:
    """All rows of a questionnaire.csv, validated; ValueError names the file and line."""
    path = Path(path)
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in CSV_FIELDS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{path}: missing column(s) {missing}")
        out = []
        for line, row in enumerate(reader, start=2):
            answers = {
                "tlx": {k: row[f"tlx_{k}"] for k in TLX_KEYS},
                "likert": {k: row[f"likert_{k}"] for k in LIKERT_KEYS},
            }
            tlx, likert = validate_answers(answers, f"{path}:{line}")
            try:
                participant, block = int(row["participant"]), int(row["block"])
            except ValueError:
                raise ValueError(f"{path}:{line}: participant and block must be integers") from None
            out.append(
                Response(participant, block, row["label"], row["interface"], tlx, likert, row["timestamp"])
            )
    return out

