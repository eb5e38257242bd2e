"""`analyze`: tables, tests and plots over a study folder (layout.py).

Units of analysis:
- questionnaires: one answer per participant and interface;
- success: the task monitor's outcome per trial, testing trials by default. Rates in the
  tables and plots pool the trials (with 95 % Wilson intervals); the Kruskal–Wallis and
  Dunn tests use each participant's rate per interface, so the observations compared
  are independent participants, not trials of the same person.
Interfaces are resolved through each participant's schedule.json (the blind labels'
ground truth), not through the names written in the CSVs; disagreements are reported.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from actionmap_teleop.study import plots
from actionmap_teleop.study.layout import MISSING, SUBTASKS, participants, read_outcomes
from actionmap_teleop.study.protocol import TESTING, Schedule, load_schedule
from actionmap_teleop.study.questionnaire import (
    LIKERT_ITEMS,
    LIKERT_KEYS,
    TLX_KEYS,
    TLX_SCALES,
    read_responses,
)
from actionmap_teleop.study.stats import ALPHA, DunnPair, KruskalResult, dunn, kruskal, wilson_interval

SUCCESS_MEASURES = (
    ("full", "full success"),
    ("partial", "full or partial"),
    ("picked", "picked"),
    ("poured", "poured"),
    ("in_bin", "in bin"),
)
TLX_MEASURES = tuple((f"tlx_{k}", title) for k, title, _ in TLX_SCALES) + (("tlx_raw", "Raw TLX (mean)"),)
LIKERT_MEASURES = tuple((f"likert_{k}", k) for k in LIKERT_KEYS)


@dataclass
class StudyData:
    interfaces: list[str]  # baseline first, then the maps in the protocol's order
    # trial-level success indicators: interface -> measure -> [(participant, 0/1)]
    trials: dict[str, dict[str, list[tuple[int, int]]]]
    # questionnaire answers: interface -> measure -> {participant: value}
    answers: dict[str, dict[str, dict[int, float]]]
    participants: list[int]
    missing_outcomes: dict[str, int]
    warnings: list[str] = field(default_factory=list)


@dataclass
class Analysis:
    report: Path
    figures: list[Path]
    success: dict[str, dict[str, tuple[int, int]]]  # interface -> measure -> (successes, trials)
    kruskal: dict[str, KruskalResult]
    dunn: dict[str, list[DunnPair]]
    data: StudyData


def _indicators(row: dict[str, str]) -> dict[str, int]:
    """0/1 per success measure from an outcomes.csv row; measures without data are absent."""
    out: dict[str, int] = {}
    outcome = row.get("outcome", "")
    if outcome in ("full", "partial", "failure"):
        out["full"] = int(outcome == "full")
        out["partial"] = int(outcome in ("full", "partial"))
    for key in SUBTASKS:
        if row.get(key, "") in ("0", "1"):
            out[key] = int(row[key])
    return out


def load_study(study_dir: str | Path, phase: str = TESTING) -> StudyData:
    """Everything `analyze` needs; `phase` = "testing", "training" or "all" for the success data."""
    found = participants(study_dir)
    if not found:
        raise FileNotFoundError(f"{study_dir} has no participant_<id> folders")
    interfaces: list[str] = []
    trials: dict[str, dict[str, list[tuple[int, int]]]] = {}
    answers: dict[str, dict[str, dict[int, float]]] = {}
    missing: dict[str, int] = {}
    warnings: list[str] = []
    ids = []
    for pid, folder in found:
        if not folder.schedule.is_file():
            warnings.append(f"participant {pid}: no schedule.json, skipped")
            continue
        schedule: Schedule = load_schedule(folder.schedule)
        ids.append(pid)
        for name in ([schedule.config.baseline] if schedule.config.baseline else []) + list(
            schedule.config.maps
        ):
            if name not in interfaces:
                interfaces.append(name)
        by_number = {t.number: t for t in schedule.trials}
        if folder.outcomes.is_file():
            for row in read_outcomes(folder.outcomes):
                try:
                    trial = by_number[int(row["trial"])]
                except (KeyError, ValueError):
                    warnings.append(f"participant {pid}: outcome row for unknown trial {row.get('trial')!r}")
                    continue
                if row["interface"] != trial.interface:
                    warnings.append(
                        f"participant {pid}, trial {trial.number}: outcomes.csv says "
                        f"{row['interface']!r}, schedule says {trial.interface!r}"
                    )
                if phase != "all" and trial.phase != phase:
                    continue
                if row.get("outcome", MISSING) not in ("full", "partial", "failure"):
                    missing[trial.interface] = missing.get(trial.interface, 0) + 1
                for key, value in _indicators(row).items():
                    trials.setdefault(trial.interface, {}).setdefault(key, []).append((pid, value))
        else:
            warnings.append(f"participant {pid}: no outcomes.csv")
        if folder.questionnaire.is_file():
            for r in read_responses(folder.questionnaire):
                try:
                    interface = schedule.interface_of(r.label)
                except KeyError as err:
                    warnings.append(f"participant {pid}: {err}")
                    continue
                if r.interface and r.interface != interface:
                    warnings.append(
                        f"participant {pid}, label {r.label}: questionnaire.csv says "
                        f"{r.interface!r}, schedule says {interface!r}"
                    )
                values = {f"tlx_{k}": r.tlx[k] for k in TLX_KEYS} | {"tlx_raw": r.tlx_raw}
                values |= {f"likert_{k}": r.likert[k] for k in LIKERT_KEYS}
                for key, value in values.items():
                    answers.setdefault(interface, {}).setdefault(key, {})[pid] = float(value)
        else:
            warnings.append(f"participant {pid}: no questionnaire.csv")
    return StudyData(interfaces, trials, answers, ids, missing, warnings)


def _per_participant_rate(pairs: Sequence[tuple[int, int]]) -> list[float]:
    by: dict[int, list[int]] = {}
    for pid, v in pairs:
        by.setdefault(pid, []).append(v)
    return [float(np.mean(v)) for _, v in sorted(by.items())]


def _median_iqr(v: Sequence[float]) -> str:
    v = np.asarray(list(v), dtype=float)
    if not v.size:
        return "–"
    q1, med, q3 = (round(float(x), 1) for x in np.percentile(v, [25, 50, 75]))
    return f"{med:g} [{q1:g}–{q3:g}]"


def _p(p: float) -> str:
    if not math.isfinite(p):
        return "–"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def _json_safe(value: Any) -> Any:
    """NaN/inf -> None (strict JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return [
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(r) + " |" for r in rows),
        "",
    ]


def analyze(
    study_dir: str | Path,
    out_dir: str | Path,
    *,
    phase: str = TESTING,
    adjust: str = "holm",
    alpha: float = ALPHA,
) -> Analysis:
    """Write report.md, stats.json and the PNGs to `out_dir`; return what they contain."""
    data = load_study(study_dir, phase)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = data.interfaces
    show = {i: plots.display_name(i) for i in names}

    success = {
        i: {
            key: (
                sum(v for _, v in data.trials.get(i, {}).get(key, [])),
                len(data.trials.get(i, {}).get(key, [])),
            )
            for key, _ in SUCCESS_MEASURES
        }
        for i in names
    }
    measures: list[tuple[str, str, dict[str, list[float]]]] = []
    for key, title in SUCCESS_MEASURES:
        measures.append(
            (
                f"success_{key}",
                f"success: {title} (per-participant rate)",
                {i: _per_participant_rate(data.trials.get(i, {}).get(key, [])) for i in names},
            )
        )
    for key, title in (*TLX_MEASURES, *LIKERT_MEASURES):
        measures.append((key, title, {i: list(data.answers.get(i, {}).get(key, {}).values()) for i in names}))
    kw = {key: kruskal(groups) for key, _, groups in measures}
    posthoc = {key: dunn(groups, adjust=adjust, alpha=alpha) for key, _, groups in measures}

    tlx_values = {
        i: {k: list(data.answers.get(i, {}).get(f"tlx_{k}", {}).values()) for k in TLX_KEYS}
        | {"raw": list(data.answers.get(i, {}).get("tlx_raw", {}).values())}
        for i in names
    }
    likert_values = {
        i: {k: list(data.answers.get(i, {}).get(f"likert_{k}", {}).values()) for k in LIKERT_KEYS}
        for i in names
    }
    figures = [
        plots.tlx_violins(
            tlx_values,
            [(k, t) for k, t, _ in TLX_SCALES] + [("raw", "Raw TLX (mean)")],
            out / "nasa_tlx_violins.png",
        ),
        plots.likert_bars(likert_values, LIKERT_ITEMS, out / "likert.png"),
        plots.success_bars(
            success,
            SUCCESS_MEASURES,
            out / "success_rates.png",
            title=f"success per interface ({phase} trials)",
        ),
    ]

    lines = [
        "# User study report",
        "",
        f"Study folder: `{Path(study_dir)}`; {len(data.participants)} participant(s); "
        f"success over **{phase}** trials; tests at p < {alpha:g}; Dunn p-values adjusted with "
        f"**{adjust}** over the {len(names) * (len(names) - 1) // 2} pairs of each measure.",
        "",
        "Interfaces: "
        + ", ".join(show[i] for i in names)
        + " (blind labels resolved through each participant's schedule.json).",
        "",
        "## Success rates",
        "",
        "k/n trials, rate and 95 % Wilson interval.",
        "",
    ]
    rows = []
    for i in names:
        cells = [show[i], str(success[i]["full"][1]), str(data.missing_outcomes.get(i, 0))]
        for key, _ in SUCCESS_MEASURES:
            s, n = success[i][key]
            lo, hi = wilson_interval(s, n)
            cells.append(f"{s}/{n} ({s / n:.0%}, {lo:.0%}–{hi:.0%})" if n else "–")
        rows.append(cells)
    lines += _table(["interface", "scored trials", "no outcome", *(t for _, t in SUCCESS_MEASURES)], rows)
    lines += [
        "![success rates](success_rates.png)",
        "",
        "## NASA-TLX",
        "",
        "Median [IQR], 0 = very low .. 100 = very high (performance: 0 = perfect); lower is better.",
        "",
    ]
    lines += _table(
        ["interface", *(t for _, t in TLX_MEASURES)],
        [
            [show[i], *(_median_iqr(data.answers.get(i, {}).get(k, {}).values()) for k, _ in TLX_MEASURES)]
            for i in names
        ],
    )
    lines += [
        "![NASA-TLX](nasa_tlx_violins.png)",
        "",
        "## Likert items",
        "",
        "Median [IQR], 1 = strongly disagree .. 7 = strongly agree.",
        "",
    ]
    lines += _table(
        ["interface", *(k for k in LIKERT_KEYS)],
        [
            [show[i], *(_median_iqr(data.answers.get(i, {}).get(k, {}).values()) for k, _ in LIKERT_MEASURES)]
            for i in names
        ],
    )
    lines += [
        *(f"- **{k}**: {s}" for k, s in LIKERT_ITEMS),
        "",
        "![Likert](likert.png)",
        "",
        "## Kruskal–Wallis",
        "",
    ]
    lines += _table(
        ["measure", "N", "H", "df", "p", f"p < {alpha:g}"],
        [
            [
                title,
                str(kw[key].n),
                "–" if math.isnan(kw[key].h) else f"{kw[key].h:.2f}",
                str(kw[key].df),
                _p(kw[key].p) + (f" ({kw[key].note})" if kw[key].note else ""),
                "**yes**" if kw[key].significant(alpha) else "no",
            ]
            for key, title, _ in measures
        ],
    )
    lines += ["## Dunn post-hoc", "", f"z > 0: the first interface ranks higher. Adjustment: {adjust}.", ""]
    dunn_rows = []
    for key, title, _ in measures:
        for pair in posthoc[key]:
            dunn_rows.append(
                [
                    title,
                    f"{show[pair.a]} vs {show[pair.b]}",
                    f"{pair.z:+.2f}",
                    _p(pair.p),
                    _p(pair.p_adj),
                    "**yes**" if pair.significant else "no",
                ]
            )
    lines += _table(["measure", "pair", "z", "p", "p adj", f"p adj < {alpha:g}"], dunn_rows)
    significant = [
        f"{title}: {show[p.a]} vs {show[p.b]} (p adj {_p(p.p_adj)})"
        for key, title, _ in measures
        for p in posthoc[key]
        if p.significant
    ]
    lines += ["Significant pairs: " + ("; ".join(significant) if significant else "none"), ""]
    if data.warnings:
        lines += ["## Warnings", "", *(f"- {w}" for w in data.warnings), ""]
    report = out / "report.md"
    report.write_text("\n".join(lines))

    stats_doc: dict[str, Any] = {
        "phase": phase,
        "adjust": adjust,
        "alpha": alpha,
        "interfaces": names,
        "participants": data.participants,
        "success": {i: {k: list(v) for k, v in success[i].items()} for i in names},
        "kruskal": {k: {"h": r.h, "p": r.p, "df": r.df, "n": r.n, "note": r.note} for k, r in kw.items()},
        "dunn": {k: [p.__dict__ for p in v] for k, v in posthoc.items()},
        "warnings": data.warnings,
    }
    (out / "stats.json").write_text(json.dumps(_json_safe(stats_doc), indent=2) + "\n")
    return Analysis(report, figures, success, kw, posthoc, data)
