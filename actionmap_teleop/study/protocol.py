"""The study schedule: which interface each trial uses, for how long, under which blind label.

The paper's protocol (docs/METHOD.md §6): the mode-switching baseline first, then each
data-driven map in a randomised, single-blind order; per interface two training trials
(2 min) and two testing trials (3 min).

Balance: the order of the maps over participants follows a Williams design (a Latin
square balanced for first-order carry-over: every map appears equally often in every
position, and directly after every other map equally often) — for an odd number of maps
that needs 2n sequences, for an even number n. Participants 1..R (R = number of
sequences) use the R sequences once each, so every complete block of R participants is
balanced. The seed randomises which map plays which role in the square and the order of
the sequences, separately for each block, so the assignment is unpredictable yet
reproducible from (seed, participant).

Blinding: the participant sees "interface A/B/C", lettered in the order of presentation
(A = the first map they use). As the order is balanced, a letter says nothing about the
map; the true mapping is kept in the schedule (schedule.json), never shown.
"""

from __future__ import annotations

import json
import string
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

BASELINE = "mode_switching"
BASELINE_LABEL = "mode switching"  # the baseline is not blind: the participant learns its buttons
TRAINING, TESTING = "training", "testing"
SCHEDULE_VERSION = 1


@dataclass(frozen=True)
class ProtocolConfig:
    maps: tuple[str, ...] = ("scn", "scl", "ae")  # the data-driven maps, in randomised order
    baseline: str = BASELINE  # always first; "" for none
    training_trials: int = 2
    training_s: float = 120.0
    testing_trials: int = 2
    testing_s: float = 180.0
    seed: int = 0

    def __post_init__(self) -> None:
        if len(set(self.maps)) != len(self.maps) or not self.maps:
            raise ValueError(f"maps must be distinct and at least one, got {list(self.maps)}")
        if self.baseline in self.maps:
            raise ValueError(f"the baseline {self.baseline!r} cannot also be a randomised map")
        if len(self.maps) > len(string.ascii_uppercase):
            raise ValueError("at most 26 blinded maps")
        if (
            self.training_trials < 0
            or self.testing_trials < 0
            or self.training_trials + self.testing_trials < 1
        ):
            raise ValueError("need at least one trial per interface")
        if not (self.training_s > 0 and self.testing_s > 0):
            raise ValueError("trial durations must be positive")

    @classmethod
    def from_params(cls, p: dict[str, Any]) -> ProtocolConfig:
        """From the `study` node's parameters (config/study.yaml)."""
        return cls(
            maps=tuple(p["maps"]),
            baseline=p["baseline"],
            training_trials=int(p["training_trials"]),
            training_s=float(p["training_s"]),
            testing_trials=int(p["testing_trials"]),
            testing_s=float(p["testing_s"]),
            seed=int(p["seed"]),
        )

    @property
    def trials_per_interface(self) -> int:
        return self.training_trials + self.testing_trials


@dataclass(frozen=True)
class Trial:
    number: int  # 1-based over the whole session
    interface: str  # the true interface (never shown to the participant)
    label: str  # what the participant sees: "A", "B", ... or BASELINE_LABEL
    block: int  # 1-based position of the interface in the session
    phase: str  # TRAINING or TESTING
    index_in_block: int  # 1-based trial number within the interface (1..4)
    duration_s: float

    @property
    def display_name(self) -> str:
        return self.label if self.label == BASELINE_LABEL else f"interface {self.label}"

    @property
    def folder_name(self) -> str:
        """Named by the blind label (01_A, 02_mode_switching): the participant may see it."""
        return f"{self.number:02d}_{self.label.replace(' ', '_')}"


@dataclass(frozen=True)
class Schedule:
    participant: int
    seed: int
    order: tuple[str, ...]  # interfaces in session order (baseline first)
    blind: dict[str, str]  # label -> true interface, for the blinded maps
    trials: tuple[Trial, ...]
    config: ProtocolConfig = field(default_factory=ProtocolConfig)

    def label_of(self, interface: str) -> str:
        for label, name in self.blind.items():
            if name == interface:
                return label
        if interface == self.config.baseline:
            return BASELINE_LABEL
        raise KeyError(f"interface {interface!r} is not in this schedule")

    def interface_of(self, label: str) -> str:
        if label == BASELINE_LABEL and self.config.baseline:
            return self.config.baseline
        if label not in self.blind:
            raise KeyError(f"label {label!r} is not in this schedule (labels: {', '.join(self.labels)})")
        return self.blind[label]

    @property
    def labels(self) -> list[str]:
        """Labels in session order."""
        return [self.label_of(i) for i in self.order]

    def blocks(self) -> list[list[Trial]]:
        """The trials grouped by interface, in session order."""
        out: dict[int, list[Trial]] = {}
        for t in self.trials:
            out.setdefault(t.block, []).append(t)
        return [out[k] for k in sorted(out)]

    def to_json(self) -> dict[str, Any]:
        cfg = asdict(self.config)
        cfg["maps"] = list(cfg["maps"])
        return {
            "version": SCHEDULE_VERSION,
            "participant": self.participant,
            "seed": self.seed,
            "order": list(self.order),
            "blind": dict(self.blind),
            "protocol": cfg,
            "trials": [asdict(t) for t in self.trials],
        }

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> Schedule:
        if doc.get("version") != SCHEDULE_VERSION:
            raise ValueError(f"schedule version {doc.get('version')!r}, expected {SCHEDULE_VERSION}")
        try:
            cfg = dict(doc["protocol"])
            cfg["maps"] = tuple(cfg["maps"])
            return cls(
                participant=int(doc["participant"]),
                seed=int(doc["seed"]),
                order=tuple(doc["order"]),
                blind={str(k): str(v) for k, v in doc["blind"].items()},
                trials=tuple(Trial(**t) for t in doc["trials"]),
                config=ProtocolConfig(**cfg),
            )
        except (KeyError, TypeError) as err:
            raise ValueError(f"malformed schedule: {err}") from None


def williams_design(n: int) -> list[list[int]]:
    """Sequences of 0..n-1 balanced for position and first-order carry-over.

    First row 0, 1, n-1, 2, n-2, ...; row r adds r (mod n). For odd n the mirrored rows
    are appended, since a single square cannot balance carry-over then (Williams 1949).
    """
    if n < 1:
        raise ValueError("need at least one treatment")
    first, lo, hi = [0], 1, n - 1
    while len(first) < n:
        first.append(lo)
        lo += 1
        if len(first) < n:
            first.append(hi)
            hi -= 1
    rows = [[(v + r) % n for v in first] for r in range(n)]
    if n % 2 == 1 and n > 1:
        rows += [row[::-1] for row in rows]
    return rows


def map_order(participant: int, maps: Sequence[str], seed: int) -> list[str]:
    """The data-driven maps in the order participant `participant` (1-based) uses them."""
    if participant < 1:
        raise ValueError(f"participant ids start at 1, got {participant}")
    rows = williams_design(len(maps))
    block, pos = divmod(participant - 1, len(rows))
    # Fresh randomisation per block of len(rows) participants; each block stays balanced.
    rng = np.random.default_rng([int(seed), block])
    roles = rng.permutation(len(maps))  # which map plays treatment k of the square
    row_order = rng.permutation(len(rows))
    return [maps[roles[k]] for k in rows[row_order[pos]]]


def make_schedule(participant: int, config: ProtocolConfig | None = None) -> Schedule:
    """The full session of `participant`: baseline block, then the blinded maps."""
    cfg = config or ProtocolConfig()
    maps_in_order = map_order(participant, cfg.maps, cfg.seed)
    order = ([cfg.baseline] if cfg.baseline else []) + maps_in_order
    blind = {string.ascii_uppercase[k]: m for k, m in enumerate(maps_in_order)}
    label = {m: k for k, m in blind.items()}
    phases = [(TRAINING, cfg.training_s)] * cfg.training_trials + [
        (TESTING, cfg.testing_s)
    ] * cfg.testing_trials
    trials, number = [], 0
    for block, interface in enumerate(order, start=1):
        for k, (phase, duration) in enumerate(phases, start=1):
            number += 1
            trials.append(
                Trial(number, interface, label.get(interface, BASELINE_LABEL), block, phase, k, duration)
            )
    return Schedule(participant, cfg.seed, tuple(order), blind, tuple(trials), cfg)


def with_trial_seconds(schedule: Schedule, seconds: float) -> Schedule:
    """The same schedule with every trial `seconds` long (short dry runs, tests)."""
    if not seconds > 0:
        raise ValueError(f"trial seconds must be positive, got {seconds}")
    trials = tuple(Trial(**{**asdict(t), "duration_s": float(seconds)}) for t in schedule.trials)
    return Schedule(
        schedule.participant, schedule.seed, schedule.order, schedule.blind, trials, schedule.config
    )


def save_schedule(schedule: Schedule, path: str | Path) -> None:
    Path(path).write_text(json.dumps(schedule.to_json(), indent=2) + "\n")


def load_schedule(path: str | Path) -> Schedule:
    try:
        doc = json.loads(Path(path).read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not JSON: {err}") from None
    return Schedule.from_json(doc)
